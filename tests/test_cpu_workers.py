"""The planner on CPU worker processes: the plan of the in-process sharded MPPI over as many CPU shards."""

import numpy as np
import pytest

from wmppi.cpu_workers import WorkerPlanner, worker_seed
from wmppi.sharded import ShardedMPPI, shard_sizes
from wmppi.sim_rollout import task_rollout
from wmppi.task import load_task
from wmppi.world import SimulatedWorld

SAMPLES = 12


def test_workers_plan_bit_for_bit_the_sharded_plan():
    task = load_task("push_box")
    world = SimulatedWorld(task, device="cpu")
    with WorkerPlanner(task, workers=2, samples=SAMPLES, seed=3) as planner:
        config = planner.config
        reference = ShardedMPPI(config, [task_rollout(task, n, horizon=config.horizon, device="cpu",
                                                      randomize_seed=worker_seed(3, g))
                                         for g, n in enumerate(shard_sizes(SAMPLES, 2))], ["cpu", "cpu"])
        assert planner.mppi.shard_sizes == [6, 6]
        for _ in range(3):
            state = world.observe()
            u = planner.compute_action(state)
            for s in reference.shards:
                s.rollout.sim.set_world_state(state)
            expected = reference.step()
            np.testing.assert_array_equal(u, expected.astype(np.float32))
            np.testing.assert_array_equal(planner.mppi.plan_star, reference.plan_star)
            assert planner.diagnostics() == reference.diagnostics()
            np.testing.assert_array_equal(planner.mppi.weights(), reference.weights())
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
