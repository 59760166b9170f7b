"""Live parameters: a task value changed in a running planner between two iterations, without rebuilding its captured
graph. The kernels read every live value from a device array (the objective's ``term_weights`` and pose-term
weights, the MPPI core's ``weighting_params`` and ``sigma``); this module writes them and reads them back.

Keys are the task document's paths (see :mod:`wmppi.gui.controls`): ``objective.I.weight``, ``terminal.I.weight``,
``robots.0.controls.J.noise_sigma``, ``discount`` and ``mppi.F`` for the live MPPI fields.
"""

from __future__ import annotations

import re

import numpy as np

from wmppi.config import ConfigError, MPPIConfig, live_fields
from wmppi.kernels import weighting

__all__ = ["is_live", "apply_live", "read_live"]

_WEIGHT = re.compile(r"^(objective|terminal)\.(\d+)\.weight$")
_SIGMA = re.compile(r"^robots\.0\.controls\.(\d+)\.noise_sigma$")
_PARAM_INDEX = {"gamma": weighting.PARAM_GAMMA, "eta_lower": weighting.PARAM_ETA_LOWER,
                "eta_upper": weighting.PARAM_ETA_UPPER, "beta_step": weighting.PARAM_BETA_STEP,
                "beta_min": weighting.PARAM_BETA_MIN, "beta_max": weighting.PARAM_BETA_MAX}


def _mppi_field(key: str) -> str | None:
    if key == "discount":
        return "gamma"
    if key.startswith("mppi.") and key[5:] in live_fields(MPPIConfig) and key[5:] != "noise_sigma":
        return key[5:]
    return None


def is_live(key: str) -> bool:
    """Whether the value at ``key`` changes in a running planner (else it needs a new one)."""
    return bool(_WEIGHT.match(key) or _SIGMA.match(key) or _mppi_field(key))


def apply_live(planner, key: str, value: float) -> float:
    """Write ``value`` at ``key`` into ``planner``'s device arrays (call it between iterations); returns the value
    read back from the device.

    Raises:
        ConfigError: ``key`` is not live, or the value is refused (the planner is unchanged then).
    """
    m = _WEIGHT.match(key)
    if m:
        section, index = m.group(1), int(m.group(2))
        try:
            planner.objective.set_weight(section, index, value)
        except ValueError as e:
            raise ConfigError(str(e)) from None
        if planner.refiner is not None:
            planner.refiner.objective.set_weight(section, index, value)
        return read_live(planner, key)
    m = _SIGMA.match(key)
    if m:
        sigma = list(planner.mppi.config.noise_sigma)
        j = int(m.group(1))
        if not 0 <= j < len(sigma):
            raise ConfigError(f"{key}: no control {j} (the robot has {len(sigma)})")
        sigma[j] = value
        planner.mppi.set_live(noise_sigma=tuple(sigma))
        planner.config = planner.mppi.config
        return read_live(planner, key)
    name = _mppi_field(key)
    if name is None:
        raise ConfigError(f"{key}: not a live value (it needs a new planner: apply)")
    if name == "gamma" and planner.refiner is not None:
        raise ConfigError(f"{key}: the gradient refinement discounts with it too; it needs a new planner (apply)")
    planner.mppi.set_live(**{name: value})
    planner.config = planner.mppi.config
    return read_live(planner, key)


def read_live(planner, key: str) -> float:
    """The value at ``key`` as the planner's kernels read it, copied back from the device."""
    m = _WEIGHT.match(key)
    if m:
        return float(planner.objective.weights(m.group(1))[int(m.group(2))])
    m = _SIGMA.match(key)
    if m:
        return float(planner.mppi.sigma.numpy()[int(m.group(1))])
    name = _mppi_field(key)
    if name is None:
        raise ConfigError(f"{key}: not a live value")
    return float(np.asarray(planner.mppi.weighting_params.numpy())[_PARAM_INDEX[name]])
