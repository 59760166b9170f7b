"""The planner on CPU worker processes: the plan of the in-process sharded MPPI over as many CPU shards."""

import numpy as np
import pytest

from wmppi.cpu_workers import WorkerPlanner, worker_seed
from wmppi.sharded import ShardedMPPI, shard_sizes
from wmppi.sim_rollout import task_rollout
from wmppi.task import load_task
from wmppi.world import SimulatedWorld

SAMPLES = 12


def test_workers_plan_the_sharded_plan_and_repeat_it_bit_for_bit():
    task = load_task("push_box")
    world = SimulatedWorld(task, device="cpu")
    with WorkerPlanner(task, workers=2, samples=SAMPLES, seed=3) as planner, \
            WorkerPlanner(task, workers=2, samples=SAMPLES, seed=3) as again:
        config = planner.config
        reference = ShardedMPPI(config, [task_rollout(task, n, horizon=config.horizon, device="cpu",
                                                      randomize_seed=worker_seed(3, g))
                                         for g, n in enumerate(shard_sizes(SAMPLES, 2))], ["cpu", "cpu"])
        assert planner.mppi.shard_sizes == [6, 6]
        for _ in range(3):
            state = world.observe()
            u = planner.compute_action(state)
            np.testing.assert_array_equal(again.compute_action(state), u)  # the same seed and workers: same bits
            np.testing.assert_array_equal(again.mppi.plan_star, planner.mppi.plan_star)
            for s in reference.shards:
                s.rollout.sim.set_world_state(state)
            expected = reference.step()  # the same samples and costs; its sums are float32 on the device
            np.testing.assert_allclose(u, expected, atol=1e-5)
            np.testing.assert_allclose(planner.mppi.plan_star, reference.plan_star, atol=1e-5)
            a, b = planner.diagnostics(), reference.diagnostics()
            assert a.best_index == b.best_index and a.min_cost == b.min_cost and a.bad_samples == b.bad_samples
            assert a.eta == pytest.approx(b.eta, rel=1e-5) and a.beta == pytest.approx(b.beta, rel=1e-5)
            np.testing.assert_allclose(planner.mppi.weights(), reference.weights(), atol=1e-6)
            assert len(planner.mppi.worker_seconds) == 2
            reference.plan = planner.mppi.plan.copy()  # on the same plan: float32 rounding does not accumulate
            reference._broadcast_plan()
            world.apply(u)
            world.advance()


def test_workers_check_their_arguments():
    task = load_task("push_box")
    with pytest.raises(ValueError, match="workers"):
        WorkerPlanner(task, workers=0, samples=SAMPLES)
    with pytest.raises(ValueError, match="workers"):
        WorkerPlanner(task, workers=SAMPLES + 1, samples=SAMPLES)


def test_a_bad_state_is_refused_before_the_workers_see_it():
    task = load_task("push_box")
    world = SimulatedWorld(task, device="cpu")
    with WorkerPlanner(task, workers=1, samples=8) as planner:
        state = world.observe()
        state.joint_q[0] = np.nan
        with pytest.raises(ValueError, match="NaN"):
            planner.compute_action(state)
        state = world.observe()
        state.joint_q = state.joint_q[:-1]
        with pytest.raises(RuntimeError, match="worker"):  # the worker's simulator names the size
            planner.compute_action(state)


def test_run_names_a_bad_workers_argument(capsys):
    from wmppi.cli import main

    assert main(["run", "push_box", "--device", "cpu", "--workers", "0"]) == 2
    assert "--workers: must be >= 1" in capsys.readouterr().err
