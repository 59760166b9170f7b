"""The update and shift kernels against the NumPy reference."""

import numpy as np
import pytest
import warp as wp

from wmppi import reference as ref
from wmppi.kernels import update
from wmppi.mppi import REDUCTION_BLOCK


def _weighted_mean(device, controls, weights, plan, *, all_bad=0, covariance=0, lanes=1):
    K, T, nu = controls.shape
    block = REDUCTION_BLOCK if wp.get_device(device).is_cuda else 1
    star = wp.zeros((T, nu), dtype=float, device=device)
    var = wp.zeros((T, nu), dtype=float, device=device)
    counts = wp.array(np.array([0, 0, all_bad, 0], dtype=np.int32), device=device)
    wp.launch_tiled(update.weighted_mean, dim=[T * nu],
                    inputs=[wp.array(controls.astype(np.float32), device=device),
                            wp.array(weights.astype(np.float32), device=device), counts,
                            wp.array(plan.astype(np.float32), device=device), covariance, star, var, lanes],
                    block_dim=block, device=device)
    return star.numpy().copy(), var.numpy().copy()


@pytest.mark.parametrize("K, T, nu", [(1, 1, 1), (7, 5, 12), (257, 64, 3), (4100, 8, 2)])
def test_weighted_mean_matches_reference(device, rng, K, T, nu):
    controls = rng.normal(size=(K, T, nu))
    weights = rng.uniform(size=K)
    weights /= weights.sum()
    star, var = _weighted_mean(device, controls, weights, np.zeros((T, nu)), covariance=1)
    expected = ref.weighted_mean(controls, weights)
    np.testing.assert_allclose(star, expected, atol=2e-6 * max(1, np.sqrt(K) / 10))
    np.testing.assert_allclose(var, np.einsum("k,kti->ti", weights, (controls - expected) ** 2), rtol=1e-3,
                               atol=1e-5)


def test_all_bad_keeps_the_previous_plan(device, rng):
    plan = rng.normal(size=(6, 2))
    star, _ = _weighted_mean(device, rng.normal(size=(5, 6, 2)), np.zeros(5), plan, all_bad=1)
    np.testing.assert_allclose(star, plan, rtol=1e-7)


@pytest.mark.parametrize("T, nu", [(1, 1), (2, 3), (64, 12)])
def test_shift_semantics(device, rng, T, nu):
    star = rng.normal(size=(T, nu)).astype(np.float32)
    plan = wp.zeros((T, nu), dtype=float, device=device)
    command = wp.zeros(nu, dtype=float, device=device)
    iteration = wp.array(np.array([4], dtype=np.int32), device=device)
    sigma = wp.array(np.ones(nu, dtype=np.float32), device=device)
    counts = wp.zeros(4, dtype=int, device=device)
    wp.launch(update.shift_plan, dim=(T, nu),
              inputs=[wp.array(star, device=device), counts, 0, wp.zeros((T, nu), dtype=float, device=device),
                      0.5, 0.0, sigma, plan, command, iteration], device=device)
    np.testing.assert_array_equal(plan.numpy(), ref.shift(star))
    np.testing.assert_array_equal(plan.numpy()[-1], star[-1])  # the last step repeated
    np.testing.assert_array_equal(command.numpy(), star[0])
    assert iteration.numpy()[0] == 5 and np.all(sigma.numpy() == 1.0)


def test_covariance_update_of_sigma(device, rng):
    T, nu = 4, 3
    variance = rng.uniform(0.0, 2.0, (T, nu)).astype(np.float32)
    sigma0 = np.array([1.0, 0.5, 2.0], dtype=np.float32)
    sigma = wp.array(sigma0, device=device)
    wp.launch(update.shift_plan, dim=(T, nu),
              inputs=[wp.zeros((T, nu), dtype=float, device=device), wp.zeros(4, dtype=int, device=device), 1,
                      wp.array(variance, device=device), 0.25, 0.9, sigma, wp.zeros((T, nu), dtype=float,
                                                                                       device=device),
                      wp.zeros(nu, dtype=float, device=device), wp.zeros(1, dtype=int, device=device)],
              device=device)
    expected = 0.75 * sigma0 + 0.25 * np.maximum(np.sqrt(variance.mean(axis=0)), 0.9)
    np.testing.assert_allclose(sigma.numpy(), expected, rtol=1e-6)
