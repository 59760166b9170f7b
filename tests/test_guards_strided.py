"""The strided loops of the weighting and update kernels, run on the CPU through their ``lanes`` argument.

On a GPU a block of 256 threads strides over the K samples; a CPU block has one thread, so there the loops
ran with stride 1 only. With ``lanes = L`` each thread runs L lanes of stride ``block_dim * L``: the CPU runs the
same strided path (a lane skipping or repeating samples, a best index found per lane, a reduction that
misses a lane all show here), and a GPU runs it with ``lanes = 1`` as the planner does.
"""

import numpy as np
import pytest
import warp as wp

from wmppi import reference as ref
from wmppi.kernels import update, weighting
from wmppi.mppi import REDUCTION_BLOCK


def _block(device):
    return REDUCTION_BLOCK if wp.get_device(device).is_cuda else 1


def _weights(device, costs, lanes, *, beta=1.0, eta=(5.0, 10.0)):
    K = costs.shape[0]
    out = dict(beta_state=wp.array(np.array([beta], dtype=np.float32), device=device),
               costs=wp.zeros(K, dtype=float, device=device), weights=wp.zeros(K, dtype=float, device=device),
               stats=wp.zeros(4, dtype=float, device=device), counts=wp.zeros(4, dtype=int, device=device))
    wp.launch_tiled(weighting.compute_weights, dim=[1],
                    inputs=[wp.array(costs.reshape(K, 1).astype(np.float32), device=device),
                            wp.zeros(K, dtype=float, device=device),
                            wp.array(np.array(weighting.weighting_params(1.0, eta[0], eta[1], 0.1, 0.1, 1e-6, 1e6),
                                              dtype=np.float32), device=device),
                            weighting.BETA_BISECTION, 60, out["beta_state"], out["costs"], out["weights"], out["stats"],
                            out["counts"], lanes], block_dim=_block(device), device=device)
    return {k: v.numpy().copy() for k, v in out.items()}


@pytest.mark.parametrize("lanes", [1, 2, 7, 64])
@pytest.mark.parametrize("K", [1, 5, 64, 257, 1000])
def test_weights_over_strided_lanes_match_the_reference(device, rng, lanes, K):
    costs = np.round(rng.uniform(0.0, 4.0, K), 1)  # rounded: ties of the minimum in several lanes
    costs[costs == costs.min()] = costs.min()
    bad = rng.choice(K, size=K // 10, replace=False) if K > 10 else []
    costs[bad] = np.nan
    out = _weights(device, costs, lanes)
    good = np.isfinite(costs)
    eta = (5.0, 10.0) if good.sum() > 5 else (1.0, 10.0)
    if eta[0] == 1.0:
        out = _weights(device, costs, lanes, eta=eta)
    beta = ref.solve_beta(np.where(good, costs, np.inf), 1.0, eta[0], eta[1], 1e-6, 1e6, 60)
    w, e = ref.weights_fixed_beta(np.where(good, costs, np.inf), beta)
    np.testing.assert_allclose(out["weights"], w, atol=2e-6)
    assert out["stats"][weighting.STAT_ETA] == pytest.approx(e, rel=1e-3)
    assert out["stats"][weighting.STAT_MIN_COST] == pytest.approx(costs[good].min(), rel=1e-6)
    assert out["stats"][weighting.STAT_MEAN_COST] == pytest.approx(costs[good].mean(), rel=1e-5)
    assert out["counts"][weighting.COUNT_BEST] == int(np.flatnonzero(costs == costs[good].min())[0])  # the first
    assert out["counts"][weighting.COUNT_BAD] == len(bad)
    np.testing.assert_array_equal(np.isinf(out["costs"]), ~good)


@pytest.mark.parametrize("lanes", [1, 3, 64])
@pytest.mark.parametrize("K, T, nu", [(1, 2, 1), (7, 5, 3), (300, 4, 2)])
def test_weighted_mean_over_strided_lanes_matches_the_reference(device, rng, lanes, K, T, nu):
    controls = rng.normal(size=(K, T, nu))
    weights = rng.uniform(size=K)
    weights /= weights.sum()
    star = wp.zeros((T, nu), dtype=float, device=device)
    var = wp.zeros((T, nu), dtype=float, device=device)
    wp.launch_tiled(update.weighted_mean, dim=[T * nu],
                    inputs=[wp.array(controls.astype(np.float32), device=device),
                            wp.array(weights.astype(np.float32), device=device),
                            wp.zeros(4, dtype=int, device=device), wp.zeros((T, nu), dtype=float, device=device), 1,
                            star, var, lanes], block_dim=_block(device), device=device)
    expected = ref.weighted_mean(controls, weights)
    np.testing.assert_allclose(star.numpy(), expected, atol=1e-5)
    spread = np.einsum("k,kti->ti", weights, (controls - expected[None]) ** 2)
    np.testing.assert_allclose(var.numpy(), spread, atol=1e-5)
