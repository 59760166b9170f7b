"""The scrambled Halton sequence, the two-sided multiplicative beta step and the eta band the samples can reach."""

import numpy as np
import pytest
import warp as wp

from wmppi import MPPI, MPPIConfig
from wmppi import reference as ref
from wmppi.analytic import PointMassRollout
from wmppi.config import ConfigError
from wmppi.halton import digit_permutations, first_primes
from wmppi.kernels import sampling, weighting
from wmppi.mppi import REDUCTION_BLOCK

PM = dict(start=[0.0, 0.0, 0.0, 0.0], goal=[1.0, -0.5], dt=0.05, weights=[1.0, 0.1, 0.01, 5.0])


def _knots(device, K, primes, table, reserved=0):
    knots = wp.zeros((K, len(primes)), dtype=float, device=device)
    wp.launch(sampling.sample_halton_knots, dim=knots.shape,
              inputs=[0, wp.zeros(1, dtype=int, device=device), 0, wp.array(primes, device=device),
                      wp.array(table, device=device), reserved, 0, wp.zeros(len(primes), dtype=float, device=device),
                      knots], device=device)
    return knots.numpy()


def test_digit_tables_are_permutations_fixing_zero_and_drawn_from_the_seed():
    bases = first_primes(36)
    a = digit_permutations(bases, seed=3, scramble=True)
    assert a.shape == (36, 151)
    for d, b in enumerate(bases):
        assert a[d, 0] == 0 and sorted(a[d, :b]) == list(range(b)) and np.all(a[d, b:] == 0)
    np.testing.assert_array_equal(a, digit_permutations(bases, seed=3, scramble=True))
    assert not np.array_equal(a, digit_permutations(bases, seed=4, scramble=True))
    assert not np.array_equal(a, digit_permutations(bases, seed=-3, scramble=True))
    identity = digit_permutations(bases, seed=3, scramble=False)
    assert all(np.array_equal(identity[d, :b], np.arange(b)) for d, b in enumerate(bases))
    # the reference draws the same tables, written out independently
    for d, digits in enumerate(ref.scrambled_digits(bases, 3)):
        np.testing.assert_array_equal(digits, a[d, :bases[d]])


def test_scrambled_knots_match_the_reference(device):
    K, primes = 700, first_primes(36)
    table = digit_permutations(primes, seed=11, scramble=True)
    got = _knots(device, K, primes, table, reserved=1)
    u = ref.halton_points(np.maximum(np.arange(K), 0), primes, ref.scrambled_digits(primes, 11))
    np.testing.assert_allclose(got[1:], ref.normal_quantile(u[1:]), rtol=1e-4, atol=1e-4)
    # and the textbook table gives the textbook points
    plain = _knots(device, K, primes, digit_permutations(primes, seed=11, scramble=False), reserved=1)
    np.testing.assert_allclose(plain[1:], ref.normal_quantile(ref.halton_points(np.arange(K), primes)[1:]),
                               rtol=1e-4, atol=1e-4)


def test_scrambling_removes_the_correlation_of_high_dimensions():
    # pick's size: 36 dimensions, K = 500; bases 149 and 151 are dimensions 34 and 35
    primes = first_primes(36)
    plain = ref.halton_points(np.arange(1, 500), primes)
    assert np.corrcoef(plain[:, 34], plain[:, 35])[0, 1] > 0.8
    for seed in range(5):
        u = ref.halton_points(np.arange(1, 500), primes, ref.scrambled_digits(primes, seed))
        corr = np.corrcoef(u, rowvar=False)
        off = np.abs(corr[np.triu_indices(36, 1)])
        assert off.max() < 0.3, (seed, off.max())
        # still a low-discrepancy set: every coordinate equidistributed as the textbook one
        for d in (0, 34, 35):
            assert np.histogram(u[:, d], bins=10, range=(0, 1))[0].min() >= 40


@pytest.mark.parametrize("changes", [dict(), dict(noise="halton_fixed"), dict(beta_rule="multiplicative")])
def test_scrambled_iterations_match_reference(device, changes):
    options = dict(samples=200, horizon=12, nu=2, noise_sigma=(2.0, 2.0), u_min=(-3.0, -3.0), u_max=(3.0, 3.0),
                   n_knots=4, spline_degree=2, gamma=0.98, eta_lower=5.0, eta_upper=12.0, seed=5,
                   halton_scramble=True)
    config = MPPIConfig(**dict(options, **changes))
    mppi = MPPI(config, PointMassRollout(device=device, **PM), device=device)
    reference = ref.ReferenceMPPI(config, lambda u: ref.point_mass_rollout(u, PM["start"], PM["goal"],
                                                                            PM["weights"], PM["dt"]))
    plan, beta = np.zeros((config.horizon, config.nu)), config.beta
    for _ in range(2):
        mppi.step()
        r = reference.iterate(plan, beta, shift_values=mppi.shift.numpy().astype(np.float64))
        np.testing.assert_allclose(mppi.controls.numpy(), r.controls, atol=2e-4)
        np.testing.assert_allclose(mppi.plan_star_numpy(), r.plan_star, atol=2e-4)
        plan = mppi.plan_numpy().astype(np.float64)
        beta = float(mppi.beta_state.numpy()[0])
    # scrambling changes the samples (the same seed without it gives the textbook ones)
    first = [MPPI(config.replace(halton_scramble=s), PointMassRollout(device=device, **PM), device=device)
             for s in (True, False)]
    for m in first:
        m.step()
    assert not np.allclose(first[0].controls.numpy()[1:], first[1].controls.numpy()[1:], atol=1e-2)


@pytest.mark.parametrize("eta_now, factor", [("above", 0.9), ("below", 1.2), ("inside", 1.0)])
def test_multiplicative_steps_down_and_up_apart(device, rng, eta_now, factor):
    K = 200
    costs = rng.uniform(0.0, 3.0, K)
    beta = 0.5
    eta0 = ref.weights_fixed_beta(costs, beta)[1]
    band = {"above": (1.0, 0.5 * eta0), "below": (2.0 * eta0, 3.0 * eta0), "inside": (0.5 * eta0, 2 * eta0)}[eta_now]
    state = wp.array(np.array([beta], dtype=np.float32), device=device)
    outs = [wp.zeros(K, dtype=float, device=device) for _ in range(2)]
    wp.launch_tiled(weighting.compute_weights, dim=[1],
                    inputs=[wp.array(costs.reshape(K, 1).astype(np.float32), device=device),
                            wp.zeros(K, dtype=float, device=device),
                            wp.array(np.array(weighting.weighting_params(1.0, band[0], band[1], 0.1, 0.2, 1e-6, 1e6),
                                              dtype=np.float32), device=device),
                            weighting.BETA_MULTIPLICATIVE, 60, state, outs[0], outs[1],
                            wp.zeros(4, dtype=float, device=device), wp.zeros(4, dtype=int, device=device), 1],
                    block_dim=REDUCTION_BLOCK if wp.get_device(device).is_cuda else 1, device=device)
    assert state.numpy()[0] == pytest.approx(beta * factor, rel=1e-6)
    assert ref.multiplicative_beta(eta0, beta, band[0], band[1], 0.1, 1e-6, 1e6, 0.2) == pytest.approx(beta * factor)


def test_beta_step_up_config():
    c = MPPIConfig(beta_rule="multiplicative")
    assert c.beta_step_up is None and c.beta_step_increase == c.beta_step == 0.1  # today's symmetric step
    assert MPPIConfig(beta_rule="multiplicative", beta_step_up=0.2).beta_step_increase == 0.2
    for bad in (0.0, -0.1, float("nan"), "0.2", True):
        with pytest.raises(ConfigError, match="beta_step_up"):
            MPPIConfig(beta_rule="multiplicative", beta_step_up=bad)
    with pytest.raises(ConfigError, match="beta_step_up.*multiplicative"):
        MPPIConfig(beta_step_up=0.2)  # the bisection has no step: the field would be ignored


def test_scramble_config():
    assert MPPIConfig().halton_scramble is False
    with pytest.raises(ConfigError, match="halton_scramble"):
        MPPIConfig(halton_scramble="yes")
    with pytest.raises(ConfigError, match="halton_scramble"):
        MPPIConfig(halton_scramble=True, noise="gaussian")


@pytest.mark.parametrize("samples, reserved, eta_lower, ok", [
    (1, dict(sample_mean=False), 5.0, False),  # one sample: eta is always 1
    (1, dict(sample_mean=False), 1.0, True),
    (5, {}, 5.0, False),  # eta < 5 for 5 samples
    (6, {}, 5.0, True),
])
def test_eta_band_must_be_reachable(samples, reserved, eta_lower, ok):
    kw = dict(samples=samples, eta_lower=eta_lower, eta_upper=10.0, **reserved)
    if ok:
        MPPIConfig(**kw)
    else:
        with pytest.raises(ConfigError, match="eta_lower.*cannot be reached"):
            MPPIConfig.from_dict(kw, source="tasks/x.yaml: mppi")
        with pytest.raises(ConfigError, match=r"^tasks/x\.yaml: mppi: field 'eta_lower'"):
            MPPIConfig.from_dict(kw, source="tasks/x.yaml: mppi")
