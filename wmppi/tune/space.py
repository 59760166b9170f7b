"""The search space of ``wmppi tune``: parameters taken from a task's configuration and its ``tune`` section.

Default space (every parameter log-uniform, and widened to hold the task's own value):

- each objective and terminal term's ``weight`` > 0: from weight / 10 to weight * 10;
- each term's ``radius`` > 0 and ``margin`` > 0 (fades, clearances, contact margins): value / 2 to value * 2;
- each control's ``noise_sigma`` > 0: sigma / 3 to min(sigma * 3, upper - lower);
- the eta band: ``mppi.eta_lower`` from max(1, eta_lower / 3) to eta_lower * 3 (below K / 2), and
  ``mppi.eta_ratio`` = eta_upper / eta_lower from 1.25 to 4.

A task's ``tune`` section changes it::

    tune:
      fix: ["objective[4].weight"]                     # keep the task's value (quoted inside [ ])
      bound:
        objective[1].weight: [1.0, 8.0]                # [low, high], log scale
        mppi.eta_lower: {low: 2.0, high: 20.0, log: false}
      add:
        mppi.horizon: {low: 6, high: 16}               # an integer field: integers
        objective[2].radius: {low: 0.1, high: 0.5}     # a term option the task leaves at 0

Names: ``objective[i].weight|radius|margin``, ``terminal[i].weight|radius|margin``,
``robots[0].controls[j].noise_sigma``, ``mppi.FIELD`` (a number of :class:`~wmppi.config.MPPIConfig` other
than nu, gamma, the noise and the limits, which come from the robot), ``mppi.eta_ratio`` and ``discount``.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import re
from collections.abc import Mapping
from typing import Any

from wmppi.config import ConfigError, MPPIConfig
from wmppi.schema import check

__all__ = ["Parameter", "search_space", "default_space", "apply_values", "start_values", "MPPI_TUNABLE"]

_TERM = re.compile(r"^(objective|terminal)\[(\d+)\]\.(weight|radius|margin)$")
_SIGMA = re.compile(r"^robots\[0\]\.controls\[(\d+)\]\.noise_sigma$")
_MPPI = re.compile(r"^mppi\.(\w+)$")
MPPI_TUNABLE = ("samples", "horizon", "n_knots", "spline_degree", "beta", "eta_lower", "eta_upper", "beta_step",
                "beta_min", "beta_max", "bisection_steps", "covariance_rate", "sigma_min", "eta_ratio")
"""The ``mppi.FIELD`` names a ``tune`` section may name (``eta_ratio``: eta_upper / eta_lower)."""
_MPPI_INTS = ("samples", "horizon", "n_knots", "spline_degree", "bisection_steps")


@dataclasses.dataclass(frozen=True)
class Parameter:
    """One dimension of the search.

    Attributes:
        name: the field it sets (``objective[1].weight``).
        low: lower bound.
        high: upper bound.
        log: sampled on a log scale.
        integer: an integer field.
        start: the task's own value.
    """

    name: str
    low: float
    high: float
    log: bool = True
    integer: bool = False
    start: float | None = None


def _value(task, name: str) -> float | None:
    """The task's value of parameter ``name``; None when ``name`` is no parameter name."""
    m = _TERM.match(name)
    if m:
        terms = task.objective if m.group(1) == "objective" else task.terminal
        i = int(m.group(2))
        return float(getattr(terms[i], m.group(3))) if i < len(terms) else None
    m = _SIGMA.match(name)
    if m:
        j = int(m.group(1))
        controls = task.robot.controls
        return float(controls[j].noise_sigma) if j < len(controls) else None
    m = _MPPI.match(name)
    if m and m.group(1) in MPPI_TUNABLE:
        cfg = task.mppi_config()
        if m.group(1) == "eta_ratio":
            return cfg.eta_upper / cfg.eta_lower
        return float(getattr(cfg, m.group(1)))
    if name == "discount":
        return float(task.discount)
    return None


def _integer(name: str) -> bool:
    m = _MPPI.match(name)
    return bool(m) and m.group(1) in _MPPI_INTS


def _widened(name, low, high, start, integer=False) -> Parameter:
    low, high = min(low, start), max(high, start)
    if integer:
        low, high = int(math.floor(low)), int(math.ceil(high))
    return Parameter(name, low, high, True, integer, start)


def default_space(task) -> list[Parameter]:
    """The default search space of ``task`` (the module docstring says which parameters and ranges)."""
    space = []
    for section, terms in (("objective", task.objective), ("terminal", task.terminal)):
        for i, term in enumerate(terms):
            if term.weight > 0.0:
                space.append(_widened(f"{section}[{i}].weight", term.weight / 10.0, term.weight * 10.0, term.weight))
            for option in ("radius", "margin"):
                v = getattr(term, option)
                if v > 0.0:
                    space.append(_widened(f"{section}[{i}].{option}", v / 2.0, v * 2.0, v))
    for j, c in enumerate(task.robot.controls):
        if c.noise_sigma > 0.0:
            top = c.upper - c.lower if c.upper > c.lower else c.noise_sigma * 3.0
            space.append(_widened(f"robots[0].controls[{j}].noise_sigma", c.noise_sigma / 3.0,
                                  max(min(c.noise_sigma * 3.0, top), c.noise_sigma), c.noise_sigma))
    cfg = task.mppi_config()
    top = max(min(cfg.eta_lower * 3.0, cfg.samples / 2.0), cfg.eta_lower)
    space.append(_widened("mppi.eta_lower", max(1.0, cfg.eta_lower / 3.0), top, cfg.eta_lower))
    space.append(_widened("mppi.eta_ratio", 1.25, 4.0, cfg.eta_upper / cfg.eta_lower))
    return space


def _bound(spec, source, where, integer) -> tuple[float, float, bool]:
    if isinstance(spec, (list, tuple)):
        spec = {"low": spec[0], "high": spec[1]} if len(spec) == 2 else None
    check(isinstance(spec, Mapping), source, where, f"must be [low, high] or {{low, high, log}}, got {spec!r}")
    unknown = set(spec) - {"low", "high", "log"}
    check(not unknown, source, where, f"unknown key {sorted(unknown)} (known: low, high, log)")
    check("low" in spec and "high" in spec, source, where, f"needs low and high, got {dict(spec)}")
    low, high, log = spec["low"], spec["high"], spec.get("log", True)
    for key, v in (("low", low), ("high", high)):
        ok = isinstance(v, int) if integer else isinstance(v, (int, float)) and math.isfinite(v)
        check(ok and not isinstance(v, bool), source, f"{where}.{key}",
              f"must be {'an integer' if integer else 'a finite number'}, got {v!r}")
    check(isinstance(log, bool), source, f"{where}.log", f"must be true or false, got {log!r}")
    check(low < high, source, where, f"low must be < high, got [{low}, {high}]")
    check(not log or low > 0, source, f"{where}.low", f"must be > 0 on a log scale (log: false for a linear one), "
                                                       f"got {low}")
    return low, high, log


def search_space(task) -> list[Parameter]:
    """The default space of ``task`` with its ``tune`` section applied (fix, then bound, then add).

    Raises:
        ConfigError: an unknown key or name, a name fixed or bounded that is not in the default space, one added
            that is, or a bad bound; the message names the task file and the field.
    """
    source, tune = task.source, task.tune
    check(isinstance(tune, Mapping), source, "tune", f"must be a mapping (fix, bound, add), got {tune!r}")
    unknown = set(tune) - {"fix", "bound", "add"}
    check(not unknown, source, f"tune.{sorted(unknown)[0] if unknown else ''}", "unknown key (known: fix, bound, add)")
    space = {p.name: p for p in default_space(task)}
    fix = tune.get("fix", [])
    check(isinstance(fix, (list, tuple)), source, "tune.fix", f"must be a list of parameter names, got {fix!r}")
    for i, name in enumerate(fix):
        check(isinstance(name, str) and name in space, source, f"tune.fix[{i}]",
              f"{name!r} is not in the default search space ({', '.join(space)})")
    for key in ("bound", "add"):
        check(isinstance(tune.get(key, {}), Mapping), source, f"tune.{key}",
              f"must be a mapping of parameter name to [low, high], got {tune.get(key)!r}")
    for name, spec in tune.get("bound", {}).items():
        where = f"tune.bound.{name}"
        check(name in space, source, where, f"not in the default search space ({', '.join(space)}); use add")
        check(name not in fix, source, where, "is also fixed")
        low, high, log = _bound(spec, source, where, space[name].integer)
        space[name] = Parameter(name, low, high, log, space[name].integer, space[name].start)
    for name, spec in tune.get("add", {}).items():
        where = f"tune.add.{name}"
        start = _value(task, str(name))
        check(start is not None, source, where, "unknown parameter (names: objective[i].weight|radius|margin, "
              "terminal[i]..., robots[0].controls[j].noise_sigma, mppi.FIELD with FIELD one of "
              f"{', '.join(MPPI_TUNABLE)}, discount)")
        check(name not in space, source, where, "already in the default search space; use bound")
        integer = _integer(name)
        low, high, log = _bound(spec, source, where, integer)
        space[name] = Parameter(name, low, high, log, integer, start)
    return [p for name, p in space.items() if name not in fix]


def start_values(task, space: list[Parameter]) -> dict[str, float]:
    """The task's own values of ``space``'s parameters, clipped into their bounds (the study's first trial)."""
    out = {}
    for p in space:
        v = min(max(p.start, p.low), p.high)
        out[p.name] = int(round(v)) if p.integer else float(v)
    return out


def _path(data: dict, name: str, source: str) -> tuple[Any, Any]:
    m = _TERM.match(name)
    if m:
        return data[m.group(1)][int(m.group(2))], m.group(3)
    m = _SIGMA.match(name)
    if m:
        return data["robots"][0]["controls"][int(m.group(1))], "noise_sigma"
    m = _MPPI.match(name)
    if m:
        return data.setdefault("mppi", {}), m.group(1)
    if name == "discount":
        return data, "discount"
    raise ConfigError(f"{source}: field 'tune': unknown parameter {name!r}")


def apply_values(data: Mapping, values: Mapping[str, float], *, source: str = "task") -> dict:
    """A deep copy of a task file's mapping ``data`` with ``values`` (parameter name to value) set.

    ``mppi.eta_ratio`` sets ``mppi.eta_upper`` to ``eta_lower * eta_ratio``, with the tuned or the file's
    ``eta_lower`` (MPPIConfig's default where the file has none); a tuned ``eta_lower`` without a tuned ratio
    keeps the file's ratio. A term option the ``tune`` section adds (one the task left at 0) that is now > 0 is
    in the default space of the new values: its entry moves from ``tune.add`` to ``tune.bound``, so that the
    search space stays the same and the file loads.
    """
    out = copy.deepcopy(dict(data))
    mppi = dict(out.get("mppi") or {})
    ratio = float(mppi.get("eta_upper", MPPIConfig.eta_upper)) / float(mppi.get("eta_lower", MPPIConfig.eta_lower))
    ratio = float(values.get("mppi.eta_ratio", ratio))
    for name, value in values.items():
        if name != "mppi.eta_ratio":
            holder, key = _path(out, name, source)
            holder[key] = int(value) if _integer(name) else float(value)
    if "mppi.eta_ratio" in values or "mppi.eta_lower" in values:  # the band keeps its ratio unless it is tuned
        mppi = out.setdefault("mppi", {})
        mppi["eta_upper"] = float(mppi.get("eta_lower", MPPIConfig.eta_lower)) * ratio
    tune = out.get("tune")
    if isinstance(tune, Mapping) and isinstance(tune.get("add"), Mapping):
        moved = {name: spec for name, spec in tune["add"].items()
                 if _TERM.match(str(name)) and name in values and float(values[name]) > 0.0}
        if moved:
            tune = out["tune"] = dict(tune)
            tune["add"] = {k: v for k, v in tune["add"].items() if k not in moved}
            tune["bound"] = {**dict(tune.get("bound") or {}), **moved}
            if not tune["add"]:
                del tune["add"]
    return out
