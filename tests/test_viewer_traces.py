"""Rollout traces for viewers: N chosen rollouts, the lowest-cost one and the weighted plan path."""

import numpy as np
import pytest

from wmppi.planner import Planner
from wmppi.task import load_task
from wmppi.traces import default_trace_bodies
from wmppi.world import SimulatedWorld


def test_default_trace_bodies_are_the_object_and_the_reaching_body():
    assert default_trace_bodies(load_task("push_box")) == ("box", "robot")
    assert default_trace_bodies(load_task("pick")) == ("cube", "robot/panda_grasp")


@pytest.mark.parametrize("capture", [True, False])
def test_trace_frame_holds_the_chosen_and_the_lowest_cost_rollouts(capture, device):
    """On a GPU through pinned host memory, read after the command's synchronisation."""
    task = load_task("push_box")
    K, N = 12, 5
    planner = Planner(task, samples=K, device=device, traces=N, capture=capture)
    world = SimulatedWorld(task, device=device)
    assert planner.trace_frame() is None
    T = planner.config.horizon
    for _ in range(3):
        u = planner.compute_action(world.observe())
        world.apply(u)
        world.advance()
        frame = planner.trace_frame()
        traces = planner.rollout.traces.numpy()  # (B, K, T) of this iteration
        costs = planner.mppi.costs.numpy()
        weights = planner.mppi.weights.numpy()
        assert frame.bodies == ("box", "robot")
        assert frame.paths.shape == (2, N, T, 3) and frame.costs.shape == (N,)
        assert frame.best.shape == (2, T, 3) and frame.plan.shape == (2, T, 3)
        best = int(np.argmin(costs))
        assert frame.best_index == best
        np.testing.assert_array_equal(frame.best, traces[:, best])
        np.testing.assert_array_equal(frame.paths, traces[:, frame.samples])
        np.testing.assert_array_equal(frame.costs, costs[frame.samples])
        np.testing.assert_allclose(frame.plan, np.einsum("k,bktc->btc", weights, traces), atol=1e-5)
        assert frame.min_cost == pytest.approx(costs[best])
        # the box path starts near the observed box, the robot path near the robot
        box, robot = world.pose_of("box")[:3], world.pose_of("robot")[:3]
        assert np.linalg.norm(frame.best[0, 0, :2] - box[:2]) < 0.2
        assert np.linalg.norm(frame.best[1, 0, :2] - robot[:2]) < 0.2
    # the frame is a copy: a later iteration does not change it
    kept = frame.paths.copy()
    planner.compute_action(world.observe())
    np.testing.assert_array_equal(frame.paths, kept)


def test_traces_is_validated():
    task = load_task("push_box")
    with pytest.raises(ValueError, match="traces"):
        Planner(task, samples=8, device="cpu", traces=-1, capture=False)


def test_a_reset_planner_has_no_traces_until_its_first_step():
    """A viewer reading right after :meth:`Planner.reset` must not draw the last episode's rollouts."""
    task = load_task("push_box")
    planner = Planner(task, samples=8, device="cpu", traces=3, capture=False)
    world = SimulatedWorld(task, device="cpu")
    planner.compute_action(world.observe())
    assert planner.trace_frame() is not None
    planner.reset(seed=5)
    assert planner.trace_frame() is None
    planner.compute_action(world.observe())
    assert planner.trace_frame() is not None
