import math

import pytest

from wmppi import ConfigError, MPPIConfig


def test_defaults_are_valid():
    c = MPPIConfig()
    assert c.reserved_slots == 1 and c.mean_slot == 0 and c.zero_slot == -1


def test_scalar_limits_broadcast_to_nu():
    c = MPPIConfig(nu=3, noise_sigma=0.5, u_min=-2.0, u_max=2.0)
    assert c.noise_sigma == (0.5, 0.5, 0.5) and c.u_min == (-2.0,) * 3


def test_reserved_slots_do_not_overlap():
    c = MPPIConfig(sample_mean=True, sample_zero=True)
    assert (c.mean_slot, c.zero_slot) == (0, 1)
    c = MPPIConfig(sample_mean=False, sample_zero=True)
    assert (c.mean_slot, c.zero_slot) == (-1, 0)


@pytest.mark.parametrize(
    "changes, field",
    [
        (dict(samples=0), "samples"),
        (dict(horizon=0), "horizon"),
        (dict(samples=1, sample_mean=True), "samples"),
        (dict(nu=2, noise_sigma=(1.0,)), "noise_sigma"),
        (dict(nu=2, noise_sigma=(1.0, math.nan)), "noise_sigma"),
        (dict(nu=2, noise_sigma=(1.0, -1.0)), "noise_sigma"),
        (dict(nu=2, u_min=(0.0, 2.0), u_max=(1.0, 1.0)), "u_min"),
        (dict(eta_lower=10.0, eta_upper=5.0), "eta_lower"),
        (dict(eta_lower=-1.0), "eta_lower"),
        (dict(eta_lower=0.5), "eta_lower"),
        (dict(samples=8, eta_lower=8.0, eta_upper=10.0), "eta_lower"),
        (dict(nu=2, u_max=(1e39, 1.0)), "u_max"),
        (dict(beta_max=1e40), "beta_max"),
        (dict(eta_lower=1.0, eta_upper=0.0), "eta_upper"),
        (dict(horizon=8, n_knots=9), "n_knots"),
        (dict(n_knots=1, spline_degree=1), "n_knots"),
        (dict(n_knots=3, spline_degree=3), "spline_degree"),
        (dict(noise="sobol"), "noise"),
        (dict(beta_rule="magic"), "beta_rule"),
        (dict(gamma=0.0), "gamma"),
        (dict(beta=0.0), "beta"),
        (dict(samples=2.5), "samples"),
        (dict(sample_mean=1), "sample_mean"),
    ],
)
def test_bad_values_name_the_field(changes, field):
    with pytest.raises(ValueError, match=f"'{field}'"):
        MPPIConfig(**changes)


def test_unknown_key_is_named_with_its_source():
    with pytest.raises(ConfigError, match=r"task.yaml: mppi: unknown field 'samplez'"):
        MPPIConfig.from_dict({"samplez": 10}, source="task.yaml: mppi")


def test_from_dict_error_names_source_and_field():
    with pytest.raises(ConfigError, match=r"^task.yaml: mppi: field 'horizon'"):
        MPPIConfig.from_dict({"horizon": -3}, source="task.yaml: mppi")
    with pytest.raises(ConfigError, match=r"field 'u_max'"):
        MPPIConfig.from_dict({"nu": 2, "u_max": "big"}, source="x")


def test_gaussian_noise_needs_no_knots():
    c = MPPIConfig(horizon=1, noise="gaussian", n_knots=4)
    assert not c.uses_spline


def test_strings_and_bools_are_not_numbers():
    with pytest.raises(ConfigError, match="'u_min'"):
        MPPIConfig.from_dict({"nu": 2, "u_min": "01"})
    with pytest.raises(ConfigError, match="'noise_sigma'"):
        MPPIConfig.from_dict({"nu": 2, "noise_sigma": [True, 1.0]})
