"""Gaussian samples are independent across samples, steps, controls and iterations; the mean cost diagnostic
averages the good samples only."""

import numpy as np
import pytest
import warp as wp

from wmppi import MPPI, MPPIConfig
from wmppi.analytic import IntegratorRollout
from wmppi.kernels import sampling, weighting
from wmppi.mppi import REDUCTION_BLOCK


def _gaussian(device, K, T, nu, iteration=0, seed=3):
    out = wp.zeros((K, T, nu), dtype=float, device=device)
    big = np.full(nu, 1e6, dtype=np.float32)
    wp.launch(sampling.sample_gaussian, dim=(K, T, nu),
              inputs=[wp.zeros((T, nu), dtype=float, device=device), wp.ones(nu, dtype=float, device=device), seed,
                      wp.array([iteration], dtype=int, device=device), wp.array(-big, device=device),
                      wp.array(big, device=device), -1, -1, 0, out], device=device)
    return out.numpy().astype(np.float64)


def test_gaussian_noise_is_independent(device):
    K, T, nu = 4000, 4, 3
    z = _gaussian(device, K, T, nu)
    bound = 5.0 / np.sqrt(K)  # five standard errors of a correlation of K independent pairs
    flat = z.reshape(K, T * nu)
    c = np.corrcoef(flat, rowvar=False)
    assert np.max(np.abs(c[np.triu_indices(T * nu, 1)])) < bound  # across steps and controls
    for lag in (1, 2, 7):  # across samples: no two samples share noise
        assert abs(np.corrcoef(flat[:-lag].ravel(), flat[lag:].ravel())[0, 1]) < 5.0 / np.sqrt(flat[lag:].size)
    other = _gaussian(device, K, T, nu, iteration=1)  # across iterations
    assert abs(np.corrcoef(z.ravel(), other.ravel())[0, 1]) < 5.0 / np.sqrt(z.size)
    assert np.all(np.std(flat, axis=0) == pytest.approx(1.0, abs=0.06))
    assert np.max(np.abs(flat.mean(axis=0))) < 5.0 / np.sqrt(K)


def test_mean_cost_averages_the_good_samples_only(device, rng):
    K = 300
    costs = rng.uniform(1.0, 3.0, K)
    costs[[4, 50, 199]] = [np.nan, np.inf, -np.inf]
    stats = wp.zeros(4, dtype=float, device=device)
    counts = wp.zeros(4, dtype=int, device=device)
    wp.launch_tiled(weighting.compute_weights, dim=[1],
                    inputs=[wp.array(costs.reshape(K, 1).astype(np.float32), device=device),
                            wp.zeros(K, dtype=float, device=device),
                            wp.array(np.array(weighting.weighting_params(1.0, 5.0, 10.0, 0.1, 0.1, 1e-6, 1e6),
                                              dtype=np.float32), device=device),
                            weighting.BETA_BISECTION, 60, wp.array([1.0], dtype=float, device=device),
                            wp.zeros(K, dtype=float, device=device), wp.zeros(K, dtype=float, device=device), stats,
                            counts, 1],
                    block_dim=REDUCTION_BLOCK if wp.get_device(device).is_cuda else 1, device=device)
    good = costs[np.isfinite(costs)]
    assert stats.numpy()[weighting.STAT_MEAN_COST] == pytest.approx(good.mean(), rel=1e-5)
    assert stats.numpy()[weighting.STAT_MIN_COST] == pytest.approx(good.min(), rel=1e-6)
    assert counts.numpy()[weighting.COUNT_BAD] == 3


def test_mppi_diagnostics_mean_cost(device):
    config = MPPIConfig(samples=64, horizon=6, nu=1, noise_sigma=(1.0,), u_min=(-2.0,), u_max=(2.0,), n_knots=3)
    rollout = IntegratorRollout(start=[0.0], goal=[1.0], dt=0.1, weights=[1.0, 0.0, 0.1, 1.0], device=device)
    mppi = MPPI(config, rollout, device=device)
    mppi.step()
    d = mppi.diagnostics()
    costs = mppi.costs.numpy()
    assert d.mean_cost == pytest.approx(float(np.mean(costs)), rel=1e-5) and d.mean_cost > d.min_cost
