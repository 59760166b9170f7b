"""push_box in closed loop, and what the planner does with bad input (CPU)."""

import dataclasses
import warnings

import numpy as np
import pytest

from wmppi.episode import goal_errors, is_success, run_episode
from wmppi.planner import Planner
from wmppi.task import load_task
from wmppi.world import SimulatedWorld


@pytest.fixture(scope="module")
def task():
    return load_task("push_box")


def test_closed_loop_pose_1_succeeds_on_cpu(task):
    result = run_episode(task, pose="1", samples=64, seed=0, device="cpu", max_time=30.0)
    assert result.success, (result.final_distance, result.final_yaw_error, result.touched_forbidden)
    assert result.time_to_goal <= 30.0 and not result.touched_forbidden
    assert np.all(np.isfinite(result.costs)) and np.all(result.etas > 0)


def test_planner_rejects_a_nan_state_and_never_returns_nan(task):
    planner = Planner(task, samples=16, device="cpu")
    world = SimulatedWorld(task, device="cpu")
    state = world.observe()
    u = planner.compute_action(state)
    assert u.shape == (3,) and np.all(np.isfinite(u))
    lower = [c.lower for c in task.robot.controls]
    upper = [c.upper for c in task.robot.controls]
    assert np.all(u >= lower) and np.all(u <= upper)
    state.joint_qd[1] = np.nan
    with pytest.raises(ValueError, match=r"NaN or infinite values at joint_qd\[1\]"):
        planner.compute_action(state)


def test_the_plan_pushes_the_box_towards_the_goal(task):
    planner = Planner(task, samples=32, device="cpu", seed=1)
    world = SimulatedWorld(task, device="cpu", seed=1)
    start = goal_errors(task, "1", world.pose_of("box"))[0]
    for _ in range(60):
        world.apply(planner.compute_action(world.observe()))
        world.advance()
    assert goal_errors(task, "1", world.pose_of("box"))[0] < start - 0.2
    assert world.real_time_factor > 0.0


def test_success_check_on_hand_made_states(task):
    gx, gy, gyaw = task.pose("1").goal
    at_goal = np.array([gx + 0.03, gy - 0.02, 0.15, 0.0, 0.0, 0.0, 1.0])
    assert is_success(task, "1", at_goal)
    assert not is_success(task, "1", at_goal, touched_forbidden=True)
    far = at_goal.copy()
    far[0] += 0.05
    assert not is_success(task, "1", far)
    turned = at_goal.copy()
    turned[3:] = [0.0, 0.0, np.sin(0.1), np.cos(0.1)]  # 0.2 rad
    assert not is_success(task, "1", turned)
    quarter = at_goal.copy()
    quarter[3:] = [0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]  # a square box turned by 90 degrees
    assert is_success(task, "1", quarter)


def test_a_full_contact_buffer_is_reported_once_and_the_world_keeps_every_contact(task):
    tight = dataclasses.replace(task, simulation=dataclasses.replace(task.simulation, contacts_per_world=1))
    planner = Planner(tight, samples=16, device="cpu")
    world = SimulatedWorld(tight, device="cpu")
    assert world.sim.contacts.rigid_contact_max > 1  # the plant keeps Newton's buffer and collides every substep
    assert world.sim.task.simulation.collide == "substep"
    with pytest.warns(RuntimeWarning, match=r"contact buffer is full .*'simulation.contacts_per_world'"):
        planner.compute_action(world.observe())  # the box alone rests on 4 contact points
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        planner.compute_action(world.observe())  # once only
    roomy = Planner(task, samples=16, device="cpu")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        roomy.compute_action(world.observe())
