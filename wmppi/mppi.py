"""MPPI on the device: Algorithm 1 of the paper (Pezzato et al.), every step a hand-written Warp kernel.

One iteration, all on the device and free of host synchronisation (so it can be captured in one graph):

1. sample ``U_k = clamp(U_prev + E_k, u_min, u_max)`` with Halton-spline or Gaussian noise ``E_k``;
2. roll the K samples out (the :class:`~wmppi.rollout.Rollout` given), giving ``c_t(k)`` and terminal costs;
3. ``C_k = sum_t gamma^t c_t(k) + terminal``; ``w_k = exp(-(C_k - min C) / beta) / eta`` with beta adapted
   so that ``eta = sum_k exp(-(C_k - min C) / beta)`` stays in ``[eta_lower, eta_upper]``;
4. ``U* = sum_k w_k U_k`` (and optionally a diagonal covariance update);
5. ``U_prev`` becomes ``U*`` shifted one step earlier, the last step repeated; ``u0*`` is the command.

This module does not import Newton: the dynamics stand behind the rollout seam.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import warp as wp

from wmppi.config import ConfigError, MPPIConfig, finite32, live_fields
from wmppi.halton import digit_permutations, first_primes
from wmppi.kernels import sampling, update, weighting
from wmppi.rollout import Rollout
from wmppi.spline import spline_basis

__all__ = ["MPPI", "MPPIDiagnostics", "launch_sampling"]

REDUCTION_BLOCK = 256
"""Threads of the block that reduces over the K samples on a GPU (the CPU runs one thread per block)."""


@dataclasses.dataclass(frozen=True)
class MPPIDiagnostics:
    """What the last iteration left on the device, read back on request.

    Attributes:
        eta: the normaliser ``sum_k exp(-(C_k - min C) / beta)`` of the weights used (0 if all samples were bad).
        beta: the inverse temperature the weights used [cost units].
        min_cost: the lowest finite discounted cost (inf if none).
        mean_cost: the mean of the finite discounted costs (inf if none).
        best_index: the sample with the lowest cost (-1 if none).
        bad_samples: samples whose cost was NaN or infinite, weighted zero.
        all_bad: every sample was bad, and the previous plan was kept (shifted).
        eta_in_band: whether eta ended inside ``[eta_lower, eta_upper]``.
        iteration: iterations run since construction or the last :meth:`MPPI.reset`.
    """

    eta: float
    beta: float
    min_cost: float
    mean_cost: float
    best_index: int
    bad_samples: int
    all_bad: bool
    eta_in_band: bool
    iteration: int


class MPPI:
    """Model predictive path integral control over a :class:`~wmppi.rollout.Rollout`.

    Args:
        config: the options.
        rollout: the dynamics and cost of the K samples.
        device: the Warp device of every array (default: Warp's current device).
        initial_plan: ``(T, nu)`` start of the mean plan [control units]; zeros by default.
        refiner: refines ``U*`` in place after the weighted update, before the shift: an object with
            ``refine(mppi)`` that only launches device work (e.g. :class:`wmppi.refine.TapeRefiner`).
    """

    def __init__(
        self,
        config: MPPIConfig,
        rollout: Rollout,
        *,
        device: wp.context.Device | str | None = None,
        initial_plan: np.ndarray | None = None,
        refiner=None,
    ):
        if not isinstance(config, MPPIConfig):
            raise TypeError(f"MPPI: config must be an MPPIConfig, got {type(config).__name__}")
        if not callable(getattr(rollout, "rollout", None)):
            raise TypeError(f"MPPI: rollout must have a rollout(controls, step_costs, terminal_costs) method, "
                            f"got {type(rollout).__name__}")
        if refiner is not None and not callable(getattr(refiner, "refine", None)):
            raise TypeError(f"MPPI: refiner must have a refine(mppi) method, got {type(refiner).__name__}")
        if refiner is not None and getattr(refiner, "horizon", config.horizon) != config.horizon:
            raise ValueError(f"MPPI: the refiner's horizon {refiner.horizon} is not the config's {config.horizon}")
        self.config = config
        self.rollout = rollout
        self.refiner = refiner
        self.first_sample = 0  # global index of sample 0 (a shard of a larger sample set sets it)
        self.device = wp.get_device(device)
        c = config
        K, T, nu = c.samples, c.horizon, c.nu
        with wp.ScopedDevice(self.device):
            self.controls = wp.zeros((K, T, nu), dtype=float)
            self.step_costs = wp.zeros((K, T), dtype=float)
            self.terminal_costs = wp.zeros(K, dtype=float)
            self.costs = wp.zeros(K, dtype=float)
            self.weights = wp.zeros(K, dtype=float)
            self.plan = wp.zeros((T, nu), dtype=float)
            self.plan_star = wp.zeros((T, nu), dtype=float)
            self.variance = wp.zeros((T, nu), dtype=float)
            self.command = wp.zeros(nu, dtype=float)
            self.sigma = wp.array(np.asarray(c.noise_sigma, dtype=np.float32))
            self.u_min = wp.array(np.asarray(c.u_min, dtype=np.float32))
            self.u_max = wp.array(np.asarray(c.u_max, dtype=np.float32))
            self.beta_state = wp.array(np.array([c.beta], dtype=np.float32))
            self.weighting_params = wp.zeros(weighting.PARAM_COUNT, dtype=float)
            self.stats = wp.zeros(4, dtype=float)
            self.counts = wp.zeros(4, dtype=int)
            self.iteration = wp.zeros(1, dtype=int)
            dims = c.n_knots * nu if c.uses_spline else 1
            self.shift = wp.zeros(dims, dtype=float)
            self.knots = wp.zeros((K, dims) if c.uses_spline else (1, 1), dtype=float)
            self.primes = wp.array(first_primes(dims))
            self.permutations = wp.array(self._digit_permutations())
            basis = spline_basis(T, c.n_knots, c.spline_degree) if c.uses_spline else np.ones((T, 1))
            self.basis = wp.array(basis.astype(np.float32))
        self._block = REDUCTION_BLOCK if self.device.is_cuda else 1
        self._graph = None
        self.reset(initial_plan)

    # ----------------------------------------------------------------------------------------------
    def reset(self, initial_plan: np.ndarray | None = None) -> None:
        """Restart from ``initial_plan`` (zeros if None) with the configured beta, sigma and iteration 0.

        Host-to-device copies into the existing arrays: a captured graph stays valid.
        """
        c = self.config
        plan = np.zeros((c.horizon, c.nu), dtype=np.float32)
        if initial_plan is not None:
            plan = self._checked_plan(initial_plan, "initial_plan")
        self.plan.assign(plan)
        wp.launch(sampling.clamp_plan, dim=(c.horizon, c.nu), inputs=[self.plan, self.u_min, self.u_max],
                  device=self.device)
        self._assign_live(c)
        self.beta_state.assign(np.array([c.beta], dtype=np.float32))
        self.iteration.zero_()
        self.stats.zero_()
        self.counts.zero_()

    def reseed(self, seed: int) -> None:
        """Draw the noise from ``seed`` from now on (the digit permutations too). The seed is a launch argument:
        recapture a captured graph afterwards."""
        self.config = self.config.replace(seed=seed)
        self.permutations.assign(self._digit_permutations())

    def _digit_permutations(self) -> np.ndarray:
        """The Halton digit permutations of the configuration's seed and scramble, one row per base."""
        return digit_permutations(self.primes.numpy(), seed=self.config.seed, scramble=self.config.halton_scramble)

    def set_live(self, **changes) -> MPPIConfig:
        """Change options marked live (:func:`wmppi.config.live_fields`: noise_sigma, gamma, eta band, beta_step,
        beta limits) between iterations; returns the new configuration.

        Host-to-device copies into the arrays the kernels read: a captured graph uses the new values at its next
        replay, without a recapture. ``noise_sigma`` replaces the (possibly adapted) standard deviation.

        Raises:
            ConfigError: a field that is not live, or a value the configuration refuses (nothing is changed then).
        """
        live = live_fields(MPPIConfig)
        for name in changes:
            if name not in live:
                raise ConfigError(f"MPPI.set_live: field '{name}' needs a new planner (live fields: {', '.join(live)})")
        config = self.config.replace(**changes)
        self.config = config
        self._assign_live(config, sigma="noise_sigma" in changes)
        return config

    def _assign_live(self, c: MPPIConfig, *, sigma: bool = True) -> None:
        params = weighting.weighting_params(c.gamma, c.eta_lower, c.eta_upper, c.beta_step, c.beta_step_increase,
                                            c.beta_min, c.beta_max)
        self.weighting_params.assign(np.asarray(params, dtype=np.float32))
        if sigma:
            self.sigma.assign(np.asarray(c.noise_sigma, dtype=np.float32))

    def set_plan(self, plan: np.ndarray) -> None:
        """Replace the mean plan (``(T, nu)``, clamped to the limits) and keep everything else."""
        c = self.config
        self.plan.assign(self._checked_plan(plan, "plan"))
        wp.launch(sampling.clamp_plan, dim=(c.horizon, c.nu), inputs=[self.plan, self.u_min, self.u_max],
                  device=self.device)

    def _checked_plan(self, plan, name) -> np.ndarray:
        c = self.config
        plan = np.asarray(plan, dtype=np.float64)
        if plan.shape != (c.horizon, c.nu):
            raise ValueError(f"MPPI: {name} must have shape (horizon, nu)=({c.horizon}, {c.nu}), got {plan.shape}")
        if not np.all(finite32(plan)):
            raise ValueError(f"MPPI: {name} holds NaN, infinite or out-of-float32-range values")
        return plan.astype(np.float32)

    # ----------------------------------------------------------------------------------------------
    def launch_iteration(self) -> None:
        """Launch one whole iteration eagerly (the body that :meth:`capture` records)."""
        c = self.config
        T, nu = c.horizon, c.nu
        d = self.device
        launch_sampling(c, self, d)
        self.rollout.rollout(self.controls, self.step_costs, self.terminal_costs)
        rule = weighting.BETA_BISECTION if c.beta_rule == "bisection" else weighting.BETA_MULTIPLICATIVE
        wp.launch_tiled(weighting.compute_weights, dim=[1],
                        inputs=[self.step_costs, self.terminal_costs, self.weighting_params, rule, c.bisection_steps,
                                self.beta_state, self.costs, self.weights, self.stats, self.counts, 1],
                        block_dim=self._block, device=d)
        cov = int(c.covariance_update)
        wp.launch_tiled(update.weighted_mean, dim=[T * nu],
                        inputs=[self.controls, self.weights, self.counts, self.plan, cov, self.plan_star,
                                self.variance, 1], block_dim=self._block, device=d)
        if self.refiner is not None:
            self.refiner.refine(self)
        wp.launch(update.shift_plan, dim=(T, nu),
                  inputs=[self.plan_star, self.counts, cov, self.variance, c.covariance_rate, c.sigma_min,
                          self.sigma, self.plan, self.command, self.iteration], device=d)

    def capture(self) -> None:
        """Record one whole iteration, rollout included, in a graph that :meth:`step` then replays.

        Runs one iteration eagerly first (so every module is loaded), then restores the plan, beta,
        sigma and iteration count, so capturing changes no result.
        """
        saved = [(a, wp.clone(a)) for a in (self.plan, self.sigma, self.beta_state, self.iteration)]
        self.launch_iteration()
        for array, copy in saved:
            wp.copy(array, copy)
        with wp.ScopedCapture(device=self.device) as capture:
            self.launch_iteration()
        self._graph = capture.graph

    @property
    def captured(self) -> bool:
        """Whether :meth:`step` replays a captured graph."""
        return self._graph is not None

    def release_graph(self) -> None:
        """Drop the captured graph; :meth:`step` launches eagerly again."""
        self._graph = None

    def step(self) -> wp.array:
        """Run one iteration (replaying the captured graph if there is one) and return ``u0*`` on the device.

        Nothing is read back to the host. Use :meth:`command_numpy` for a host copy.
        """
        if self._graph is not None:
            wp.capture_launch(self._graph)
        else:
            self.launch_iteration()
        return self.command

    def command_numpy(self) -> np.ndarray:
        """A host copy of ``u0*`` of the last iteration, shape ``(nu,)`` (synchronises)."""
        return self.command.numpy().copy()

    def plan_numpy(self) -> np.ndarray:
        """A host copy of the (already shifted) mean plan, shape ``(T, nu)``."""
        return self.plan.numpy().copy()

    def plan_star_numpy(self) -> np.ndarray:
        """A host copy of the last unshifted optimum ``U*``, shape ``(T, nu)``."""
        return self.plan_star.numpy().copy()

    def diagnostics(self) -> MPPIDiagnostics:
        """Read back the diagnostics of the last iteration (synchronises)."""
        s = self.stats.numpy()
        n = self.counts.numpy()
        return MPPIDiagnostics(
            eta=float(s[weighting.STAT_ETA]),
            beta=float(s[weighting.STAT_BETA]),
            min_cost=float(s[weighting.STAT_MIN_COST]),
            mean_cost=float(s[weighting.STAT_MEAN_COST]),
            best_index=int(n[weighting.COUNT_BEST]),
            bad_samples=int(n[weighting.COUNT_BAD]),
            all_bad=bool(n[weighting.COUNT_ALL_BAD]),
            eta_in_band=not bool(n[weighting.COUNT_BAND_MISSED]),
            iteration=int(self.iteration.numpy()[0]),
        )


def launch_sampling(c: MPPIConfig, arrays, device) -> None:
    """Launch the sampling of ``arrays.controls`` (``c.samples`` or a shard of them) around ``arrays.plan``.

    ``arrays`` holds ``plan, sigma, u_min, u_max, iteration, shift, knots, primes, permutations, basis, controls`` and
    ``first_sample``, the global index of its sample 0 (the reserved slots are global indices).
    """
    a = arrays
    K, T, nu = a.controls.shape
    if c.uses_spline:
        wp.launch(sampling.sample_halton_knots, dim=a.knots.shape,
                  inputs=[c.seed, a.iteration, int(c.noise == "halton_shifted"), a.primes, a.permutations,
                          c.reserved_slots,
                          a.first_sample, a.shift, a.knots], device=device)
        wp.launch(sampling.sample_spline, dim=(K, T, nu),
                  inputs=[a.plan, a.sigma, a.basis, a.knots, a.u_min, a.u_max, c.mean_slot, c.zero_slot,
                          a.first_sample, a.controls], device=device)
    else:
        wp.launch(sampling.sample_gaussian, dim=(K, T, nu),
                  inputs=[a.plan, a.sigma, c.seed, a.iteration, a.u_min, a.u_max, c.mean_slot, c.zero_slot,
                          a.first_sample, a.controls], device=device)
