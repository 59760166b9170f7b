"""The weights-and-beta kernel against the NumPy reference."""

import numpy as np
import pytest
import warp as wp

from wmppi import reference as ref
from wmppi.kernels import weighting
from wmppi.mppi import REDUCTION_BLOCK


def _run(device, step_costs, terminal, *, gamma=0.95, rule=weighting.BETA_BISECTION, eta=(5.0, 10.0), beta=1.0,
         beta_step=0.1, beta_step_up=None, beta_range=(1e-6, 1e6), steps=60, lanes=1):
    K = step_costs.shape[0]
    block = REDUCTION_BLOCK if wp.get_device(device).is_cuda else 1
    out = dict(beta_state=wp.array(np.array([beta], dtype=np.float32), device=device),
               costs=wp.zeros(K, dtype=float, device=device), weights=wp.zeros(K, dtype=float, device=device),
               stats=wp.zeros(4, dtype=float, device=device), counts=wp.zeros(4, dtype=int, device=device))
    wp.launch_tiled(weighting.compute_weights, dim=[1],
                    inputs=[wp.array(step_costs.astype(np.float32), device=device),
                            wp.array(terminal.astype(np.float32), device=device),
                            wp.array(np.array(weighting.weighting_params(
                                gamma, eta[0], eta[1], beta_step, beta_step if beta_step_up is None else beta_step_up,
                                beta_range[0], beta_range[1]), dtype=np.float32), device=device),
                            rule, steps, out["beta_state"], out["costs"],
                            out["weights"], out["stats"], out["counts"], lanes], block_dim=block, device=device)
    return {k: v.numpy().copy() for k, v in out.items()}


@pytest.mark.parametrize("K, T", [(1, 1), (2, 8), (255, 8), (257, 3), (1000, 64), (5000, 5)])
def test_weights_and_exact_beta_match_reference(device, rng, K, T):
    step_costs = rng.uniform(0.0, 5.0, (K, T))
    terminal = rng.uniform(0.0, 10.0, K)
    eta = (min(5.0, 0.5 * K), max(10.0, 0.6 * K)) if K < 20 else (5.0, 10.0)
    out = _run(device, step_costs, terminal, eta=eta)
    costs = ref.discounted_costs(step_costs, terminal, 0.95)
    np.testing.assert_allclose(out["costs"], costs, rtol=1e-5)
    beta = ref.solve_beta(costs, 1.0, eta[0], eta[1], 1e-6, 1e6, 60)
    w, e = ref.weights_fixed_beta(costs, beta)
    eta_got, beta_got, min_cost, mean_cost = out["stats"]
    assert beta_got == pytest.approx(beta, rel=1e-4)
    assert eta_got == pytest.approx(e, rel=1e-3)
    assert eta[0] <= eta_got <= eta[1] and out["counts"][3] == 0  # landed in the band
    np.testing.assert_allclose(out["weights"], w, atol=1e-5, rtol=1e-3)
    assert out["weights"].sum() == pytest.approx(1.0, abs=1e-5)
    assert min_cost == pytest.approx(costs.min(), rel=1e-6)
    assert mean_cost == pytest.approx(costs.mean(), rel=1e-5)
    assert out["counts"][0] == int(np.argmin(costs)) and out["counts"][1] == 0 and out["counts"][2] == 0
    assert out["beta_state"][0] == pytest.approx(beta, rel=1e-4)  # the warm start of the next iteration


def test_beta_kept_when_eta_already_in_band(device, rng):
    costs = rng.uniform(0.0, 3.0, (300, 1))
    beta0 = 0.4
    eta0 = ref.weights_fixed_beta(costs[:, 0], beta0)[1]
    out = _run(device, costs, np.zeros(300), gamma=1.0, eta=(0.5 * eta0, 2.0 * eta0), beta=beta0)
    assert out["stats"][1] == pytest.approx(beta0, rel=1e-7)


@pytest.mark.parametrize("eta_now, expected_factor", [("above", 0.9), ("below", 1.1), ("inside", 1.0)])
def test_multiplicative_rule(device, rng, eta_now, expected_factor):
    costs = rng.uniform(0.0, 3.0, (200, 1))
    beta = 0.5
    eta0 = ref.weights_fixed_beta(costs[:, 0], beta)[1]
    band = {"above": (1.0, 0.5 * eta0), "below": (2.0 * eta0, 3.0 * eta0), "inside": (0.5 * eta0, 2 * eta0)}[eta_now]
    out = _run(device, costs, np.zeros(200), gamma=1.0, rule=weighting.BETA_MULTIPLICATIVE, eta=band, beta=beta)
    assert out["stats"][1] == pytest.approx(beta, rel=1e-7)  # this iteration used the previous beta
    assert out["stats"][0] == pytest.approx(eta0, rel=1e-4)
    assert out["beta_state"][0] == pytest.approx(beta * expected_factor, rel=1e-6)
    expected = ref.multiplicative_beta(eta0, beta, band[0], band[1], 0.1, 1e-6, 1e6)
    assert out["beta_state"][0] == pytest.approx(expected, rel=1e-6)


def test_non_finite_costs_get_zero_weight_and_are_counted(device, rng):
    K = 300
    step_costs = rng.uniform(0.0, 1.0, (K, 4))
    step_costs[5, 2] = np.nan
    step_costs[17, 0] = np.inf
    terminal = np.zeros(K)
    terminal[40] = -np.inf
    out = _run(device, step_costs, terminal)
    assert out["counts"][1] == 3 and out["counts"][2] == 0
    assert np.all(out["weights"][[5, 17, 40]] == 0.0)
    assert np.all(np.isfinite(out["weights"])) and out["weights"].sum() == pytest.approx(1.0, abs=1e-5)
    assert np.all(np.isfinite(out["stats"]))


def test_all_bad_keeps_beta_and_flags(device):
    out = _run(device, np.full((10, 3), np.nan), np.zeros(10), beta=2.0)
    assert out["counts"][2] == 1 and out["counts"][1] == 10 and out["counts"][0] == -1
    assert np.all(out["weights"] == 0.0) and out["beta_state"][0] == 2.0


def test_infeasible_band_ends_at_the_bound(device, rng):
    # eta can never exceed the number of samples: the solve ends at beta_max and says it missed
    out = _run(device, rng.uniform(0, 1, (20, 2)), np.zeros(20), eta=(50.0, 60.0), beta_range=(1e-3, 1e3))
    assert out["counts"][3] == 1
    assert out["stats"][1] == pytest.approx(1e3, rel=1e-3)
    assert np.all(np.isfinite(out["weights"]))
