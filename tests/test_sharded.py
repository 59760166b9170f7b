"""Samples sharded over several devices give the single-device plan (here: CPU shards)."""

import numpy as np
import pytest

from wmppi import MPPI, MPPIConfig
from wmppi import reference as ref
from wmppi.analytic import PointMassRollout
from wmppi.sharded import ShardedMPPI, bisect_beta, shard_sizes

PM = dict(start=[0.0, 0.0, 0.2, -0.1], goal=[1.0, -0.5], dt=0.05, weights=[1.0, 0.1, 0.01, 5.0])


def test_shard_sizes():
    assert shard_sizes(10, 3) == [4, 3, 3] and sum(shard_sizes(64, 5)) == 64
    with pytest.raises(ValueError):
        shard_sizes(3, 4)


@pytest.mark.parametrize("band", [(5.0, 10.0), (1.5, 2.0), (30.0, 40.0)])
def test_host_bisection_matches_the_reference(band):
    costs = np.random.default_rng(3).exponential(4.0, size=50)

    def eta_of(beta):
        return float(np.exp(-(costs - costs.min()) / beta).sum())

    for beta_prev in (1.0e-3, 1.0, 500.0):
        beta, eta = bisect_beta(eta_of, beta_prev, *band, 1.0e-6, 1.0e6, 60)
        assert beta == pytest.approx(ref.solve_beta(costs, beta_prev, *band, 1.0e-6, 1.0e6, 60), rel=1e-12)
        assert band[0] <= eta <= band[1] and eta == pytest.approx(eta_of(beta))


@pytest.mark.parametrize("shards", [1, 2, 3])
@pytest.mark.parametrize("changes", [dict(), dict(noise="gaussian"), dict(beta_rule="multiplicative",
                                                                          sample_zero=True)])
def test_sharded_plan_equals_single_device_plan(shards, changes):
    config = MPPIConfig(samples=65, horizon=10, nu=2, noise_sigma=(2.0, 2.0), u_min=(-3.0, -3.0), u_max=(3.0, 3.0),
                        n_knots=4, gamma=0.98, eta_lower=3.0, eta_upper=8.0, seed=4, **changes)
    single = MPPI(config, PointMassRollout(device="cpu", **PM), device="cpu")
    sizes = shard_sizes(config.samples, shards)
    sharded = ShardedMPPI(config, [PointMassRollout(device="cpu", **PM) for _ in sizes], ["cpu"] * shards)
    assert sharded.shard_sizes == sizes
    if shards == 2:
        sharded.capture()  # the shards' graphs replay the same work
    for _ in range(4):
        single.step()
        u = sharded.step()
        a, b = single.diagnostics(), sharded.diagnostics()
        np.testing.assert_allclose(sharded.plan_star, single.plan_star_numpy(), atol=1e-4)
        np.testing.assert_allclose(u, single.command_numpy(), atol=1e-4)
        np.testing.assert_allclose(sharded.weights(), single.weights.numpy(), atol=1e-5)
        assert b.best_index == a.best_index and b.iteration == a.iteration
        assert b.beta == pytest.approx(a.beta, rel=1e-4) and b.eta == pytest.approx(a.eta, rel=1e-3)
        # keep both on the same plan so float32 rounding does not accumulate over iterations
        single.set_plan(sharded.plan)


def test_sharded_newton_rollouts_match_single_device():
    from wmppi.sim_rollout import task_rollout
    from wmppi.task import load_task

    task = load_task("push_box")
    config = task.mppi_config(samples=24)

    def rollout(k):  # not randomized: world k is the same model in both set-ups
        return task_rollout(task, k, horizon=config.horizon, device="cpu")

    single = MPPI(config, rollout(24), device="cpu")
    sharded = ShardedMPPI(config, [rollout(n) for n in shard_sizes(24, 2)], ["cpu", "cpu"])
    sharded.capture()
    for _ in range(2):
        single.step()
        sharded.step()
        np.testing.assert_allclose(sharded.plan_star, single.plan_star_numpy(), atol=1e-3)
        assert sharded.diagnostics().best_index == single.diagnostics().best_index
        single.set_plan(sharded.plan)


def test_covariance_update_is_refused():
    config = MPPIConfig(samples=8, horizon=4, nu=2, covariance_update=True, eta_lower=2.0, eta_upper=4.0)
    with pytest.raises(ValueError, match="covariance_update"):
        ShardedMPPI(config, [PointMassRollout(device="cpu", **PM)], ["cpu"])
