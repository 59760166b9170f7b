"""MPPI configuration: the single source of every option's name, default, unit and bounds."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["MPPIConfig", "ConfigError", "LIVE", "live_fields", "NOISE_KINDS", "BETA_RULES", "FLOAT32_MAX", "finite32",
           "is_block_dim"]

INT32_MAX = 2**31 - 1
"""Integers are passed to the device as int32."""

FLOAT32_MAX = 3.4028234663852886e38
"""Values are stored in float32 on the device: larger magnitudes would become infinite there."""

NOISE_KINDS = ("halton_shifted", "halton_fixed", "gaussian")
"""``halton_shifted``: Halton-spline noise with a new random Cranley-Patterson shift every iteration
(default); ``halton_fixed``: the same Halton-spline noise set every iteration, as the paper's code;
``gaussian``: independent normal noise per step, no spline."""

BETA_RULES = ("bisection", "multiplicative")
"""``bisection``: an exact solve of beta on the device so that eta lands inside the band (default);
``multiplicative``: the paper's rule, one multiplicative step per iteration."""


LIVE = {"live": True}
"""Field metadata of an option a running planner takes between iterations, without rebuilding (the kernels read
it from a device array); every other option needs a new planner."""


def live_fields(cls) -> tuple[str, ...]:
    """The names of the fields of dataclass ``cls`` marked :data:`LIVE`."""
    return tuple(f.name for f in dataclasses.fields(cls) if f.metadata.get("live"))


class ConfigError(ValueError):
    """A configuration value is invalid; the message names the source and the field."""


def is_block_dim(value) -> bool:
    """Whether ``value`` is a CUDA block size the solver's launches take: an integer multiple of 32 from 32 to
    1024 [threads] (not a bool)."""
    return type(value) is int and 32 <= value <= 1024 and value % 32 == 0


@dataclasses.dataclass(frozen=True, kw_only=True)
class MPPIConfig:
    """Options of the MPPI core.

    The fields marked :data:`LIVE` (noise_sigma, gamma, the eta band, beta_step and the beta limits) change in a
    running planner (:meth:`wmppi.mppi.MPPI.set_live`); the others need a new one.

    Attributes:
        samples: K, number of sampled control sequences per iteration.
        horizon: T, number of control steps per sample.
        nu: number of control dimensions.
        noise_sigma: per control dimension standard deviation of the noise [control units].
        u_min: per control dimension lower limit [control units].
        u_max: per control dimension upper limit [control units].
        noise: one of :data:`NOISE_KINDS`.
        halton_scramble: pass every digit of the Halton sequence through a random permutation per dimension, drawn
            once from ``seed`` (Halton noise only); the textbook sequence's high dimensions correlate (bases 149
            and 151 at 0.865 over 500 points), the scrambled ones do not (benchmarks/bench_halton.py).
        n_knots: number of spline knots over the horizon (Halton noise only), 2 <= n_knots <= T.
        spline_degree: degree of the interpolating spline through the knots, 1 to 3.
        gamma: discount factor of the running cost, in (0, 1].
        beta: initial inverse temperature (a temperature: weights are exp(-C / beta)) [cost units].
        beta_rule: one of :data:`BETA_RULES`.
        eta_lower: lower end of the band for the normaliser eta, >= 1.
        eta_upper: upper end of the band for eta, > eta_lower.
        beta_step: relative change of beta per iteration of the multiplicative rule, in (0, 1): beta becomes
            ``beta * (1 - beta_step)`` when eta is above the band, and (unless ``beta_step_up`` is set)
            ``beta * (1 + beta_step)`` when eta is below it.
        beta_step_up: relative increase of beta when eta is below the band, > 0; None: ``beta_step`` (a
            symmetric step). mppi-isaac's planner uses ``beta_step: 0.1`` with ``beta_step_up: 0.2``.
        beta_min: lower bound of beta for both rules [cost units].
        beta_max: upper bound of beta for both rules [cost units].
        bisection_steps: number of bisection steps on log beta of the exact solve.
        sample_mean: reserve sample slot 0 for the unperturbed mean.
        sample_zero: reserve a slot (1, or 0 without the mean) for the all-zero action.
        covariance_update: adapt noise_sigma from the weighted spread of the samples.
        covariance_rate: blend of the new standard deviation per iteration, in (0, 1].
        sigma_min: floor of the adapted standard deviation [control units].
        seed: seed of the noise, from 0 to 2**31 - 1 (a device int32; the worlds' randomization seeds NumPy with
            it, which takes no negative seed).
    """

    samples: int = 256
    horizon: int = 16
    nu: int = 2
    noise_sigma: tuple[float, ...] = dataclasses.field(default=(1.0, 1.0), metadata=LIVE)
    u_min: tuple[float, ...] = (-1.0, -1.0)
    u_max: tuple[float, ...] = (1.0, 1.0)
    noise: str = "halton_shifted"
    halton_scramble: bool = False
    n_knots: int = 4
    spline_degree: int = 2
    gamma: float = dataclasses.field(default=1.0, metadata=LIVE)
    beta: float = 1.0
    beta_rule: str = "bisection"
    eta_lower: float = dataclasses.field(default=5.0, metadata=LIVE)
    eta_upper: float = dataclasses.field(default=10.0, metadata=LIVE)
    beta_step: float = dataclasses.field(default=0.1, metadata=LIVE)
    beta_step_up: float | None = None
    beta_min: float = dataclasses.field(default=1.0e-6, metadata=LIVE)
    beta_max: float = dataclasses.field(default=1.0e6, metadata=LIVE)
    bisection_steps: int = 60
    sample_mean: bool = True
    sample_zero: bool = False
    covariance_update: bool = False
    covariance_rate: float = 0.5
    sigma_min: float = 1.0e-3
    seed: int = 0

    def __post_init__(self):
        for name in ("noise_sigma", "u_min", "u_max"):
            value = getattr(self, name)
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                value = (float(value),) * (self.nu if isinstance(self.nu, int) and self.nu > 0 else 1)
            try:
                value = tuple(_sequence(value, name))
            except ConfigError as e:
                raise ConfigError(f"MPPIConfig: {e}") from None
            object.__setattr__(self, name, value)
        self.validate()

    @property
    def uses_spline(self) -> bool:
        """Whether the noise is interpolated from knots by a spline."""
        return self.noise != "gaussian"

    @property
    def beta_step_increase(self) -> float:
        """The relative increase of beta of the multiplicative rule: ``beta_step_up``, or ``beta_step``."""
        return self.beta_step if self.beta_step_up is None else float(self.beta_step_up)

    @property
    def reserved_slots(self) -> int:
        """Number of sample slots reserved for the mean and the zero action."""
        return int(self.sample_mean) + int(self.sample_zero)

    @property
    def mean_slot(self) -> int:
        """Slot of the unperturbed mean, or -1 when not reserved."""
        return 0 if self.sample_mean else -1

    @property
    def zero_slot(self) -> int:
        """Slot of the all-zero action (after the mean), or -1 when not reserved."""
        return int(self.sample_mean) if self.sample_zero else -1

    def validate(self, source: str = "MPPIConfig") -> None:
        """Raise :class:`ConfigError` naming ``source`` and the field of the first invalid value."""

        def fail(field, why):
            raise ConfigError(f"{source}: field '{field}': {why}")

        for name in ("samples", "horizon", "nu", "n_knots", "spline_degree", "bisection_steps", "seed"):
            if not isinstance(getattr(self, name), int) or isinstance(getattr(self, name), bool):
                fail(name, f"must be an integer, got {getattr(self, name)!r}")
        for name in ("sample_mean", "sample_zero", "covariance_update", "halton_scramble"):
            if not isinstance(getattr(self, name), bool):
                fail(name, f"must be true or false, got {getattr(self, name)!r}")
        for name in ("gamma", "beta", "eta_lower", "eta_upper", "beta_step", "beta_min", "beta_max",
                     "covariance_rate", "sigma_min", "beta_step_up"):
            value = getattr(self, name)
            if name == "beta_step_up" and value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                    or abs(value) > FLOAT32_MAX:
                fail(name, f"must be a finite float32 number, got {value!r}")
        for name in ("samples", "horizon", "nu", "n_knots", "bisection_steps"):
            if getattr(self, name) > INT32_MAX:
                fail(name, f"must be at most {INT32_MAX} (a device int32), got {getattr(self, name)}")
        if not 0 <= self.seed <= INT32_MAX:
            fail("seed", f"must be from 0 to {INT32_MAX}, got {self.seed}")
        if self.samples < 1:
            fail("samples", f"must be >= 1, got {self.samples}")
        if self.horizon < 1:
            fail("horizon", f"must be >= 1, got {self.horizon}")
        if self.nu < 1:
            fail("nu", f"must be >= 1, got {self.nu}")
        for name in ("noise_sigma", "u_min", "u_max"):
            value = getattr(self, name)
            if len(value) != self.nu:
                fail(name, f"must have nu={self.nu} entries, got {len(value)}")
            if not all(math.isfinite(v) and abs(v) <= FLOAT32_MAX for v in value):
                fail(name, f"must be finite float32 values, got {list(value)}")
        if any(s < 0.0 for s in self.noise_sigma):
            fail("noise_sigma", f"must be >= 0, got {list(self.noise_sigma)}")
        for i, (lo, hi) in enumerate(zip(self.u_min, self.u_max, strict=True)):
            if lo > hi:
                fail("u_min", f"u_min[{i}]={lo} is greater than u_max[{i}]={hi}")
        if self.noise not in NOISE_KINDS:
            fail("noise", f"must be one of {NOISE_KINDS}, got {self.noise!r}")
        if self.halton_scramble and not self.uses_spline:
            fail("halton_scramble", f"scrambles the Halton noise, got noise {self.noise!r}")
        if self.uses_spline:
            if self.n_knots < 2:
                fail("n_knots", f"must be >= 2, got {self.n_knots}")
            if self.n_knots > self.horizon:
                fail("n_knots", f"must be <= horizon={self.horizon}, got {self.n_knots}")
            if not 1 <= self.spline_degree <= 3:
                fail("spline_degree", f"must be 1, 2 or 3, got {self.spline_degree}")
            if self.spline_degree >= self.n_knots:
                fail("spline_degree", f"must be < n_knots={self.n_knots}, got {self.spline_degree}")
        if not 0.0 < self.gamma <= 1.0:
            fail("gamma", f"must be in (0, 1], got {self.gamma}")
        if self.beta_rule not in BETA_RULES:
            fail("beta_rule", f"must be one of {BETA_RULES}, got {self.beta_rule!r}")
        if self.eta_lower < 1.0:
            fail("eta_lower", f"must be >= 1 (eta is at least 1 by construction), got {self.eta_lower}")
        if self.eta_upper <= 0.0:
            fail("eta_upper", f"must be > 0, got {self.eta_upper}")
        if self.eta_lower >= self.eta_upper:
            fail("eta_lower", f"must be < eta_upper={self.eta_upper}, got {self.eta_lower}")
        if self.beta_min <= 0.0:
            fail("beta_min", f"must be > 0, got {self.beta_min}")
        if self.beta_max <= self.beta_min:
            fail("beta_max", f"must be > beta_min={self.beta_min}, got {self.beta_max}")
        if not self.beta_min <= self.beta <= self.beta_max:
            fail("beta", f"must be in [beta_min, beta_max]=[{self.beta_min}, {self.beta_max}], got {self.beta}")
        if not 0.0 < self.beta_step < 1.0:
            fail("beta_step", f"must be in (0, 1), got {self.beta_step}")
        if self.beta_step_up is not None and not self.beta_step_up > 0.0:
            fail("beta_step_up", f"must be > 0 (or null for beta_step), got {self.beta_step_up}")
        if self.beta_step_up is not None and self.beta_rule != "multiplicative":
            fail("beta_step_up", f"is a step of the multiplicative rule, got beta_rule {self.beta_rule!r}")
        if self.bisection_steps < 1:
            fail("bisection_steps", f"must be >= 1, got {self.bisection_steps}")
        if not 0.0 < self.covariance_rate <= 1.0:
            fail("covariance_rate", f"must be in (0, 1], got {self.covariance_rate}")
        if self.sigma_min < 0.0:
            fail("sigma_min", f"must be >= 0, got {self.sigma_min}")
        if self.reserved_slots >= self.samples:
            fail("samples", f"must be > the {self.reserved_slots} reserved slots (sample_mean, sample_zero), "
                            f"got {self.samples}")
        if self.eta_lower > 1.0 and self.eta_lower >= self.samples:
            # eta = sum_k exp(-(C_k - min C) / beta) lies in [1, samples), and is 1 for a single sample
            reach = "eta is always 1 with one sample: set eta_lower: 1" if self.samples == 1 else \
                f"eta lies in [1, {self.samples}): lower eta_lower below {self.samples}"
            fail("eta_lower", f"the band [{self.eta_lower}, {self.eta_upper}] cannot be reached with "
                              f"samples={self.samples}; {reach} or raise samples")

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str = "MPPIConfig") -> MPPIConfig:
        """Build a configuration from a mapping (a YAML section), rejecting unknown keys.

        Args:
            data: the options by field name.
            source: where ``data`` comes from (a file and section), named in errors.
        """
        if not isinstance(data, Mapping):
            raise ConfigError(f"{source}: must be a mapping of MPPI options, got {type(data).__name__}")
        fields = {f.name: f for f in dataclasses.fields(cls)}
        for key in data:
            if key not in fields:
                raise ConfigError(f"{source}: unknown field '{key}' (known: {', '.join(sorted(fields))})")
        try:
            config = cls(**dict(data))
        except ConfigError as e:
            raise ConfigError(str(e).replace("MPPIConfig:", f"{source}:", 1)) from None
        except (TypeError, ValueError) as e:
            raise ConfigError(f"{source}: {e}") from None
        return config

    def replace(self, **changes) -> MPPIConfig:
        """A copy with ``changes`` applied and validated."""
        return dataclasses.replace(self, **changes)


def finite32(values):
    """Elementwise (a NumPy bool array): finite and within float32's range (what survives the copy to the device)."""
    import numpy as np

    v = np.asarray(values, dtype=np.float64)
    return np.isfinite(v) & (np.abs(v) <= FLOAT32_MAX)


def _sequence(value, name) -> Sequence[float]:
    if isinstance(value, (str, bytes, bool)):
        raise ConfigError(f"field '{name}': must be a list of numbers, got {value!r}")
    try:
        items = list(value)
    except TypeError:
        raise ConfigError(f"field '{name}': must be a list of numbers, got {value!r}") from None
    out = []
    for v in items:
        if isinstance(v, (bool, str, bytes)):
            raise ConfigError(f"field '{name}': must be a list of numbers, got {items!r}")
        try:
            out.append(float(v))
        except (TypeError, ValueError):
            raise ConfigError(f"field '{name}': must be a list of numbers, got {items!r}") from None
    return out
