"""What Planner.compute_action accepts as an observed state: a WorldState of numbers, with unit quaternions."""

import warnings

import numpy as np
import pytest

from wmppi.observation import checked_state


@pytest.fixture(scope="module")
def planner():
    from wmppi.planner import Planner
    from wmppi.task import load_task

    return Planner(load_task("push_box"), samples=8, device="cpu", capture=False)


def _state(planner):
    return planner.sim.initial_state.copy()


def _box_quaternion(planner):
    [(start, label)] = [s for s in planner._quaternions if "box" in s[1]]
    return start, label


@pytest.mark.parametrize("value", [None, np.zeros(10), (np.zeros(10), np.zeros(9)),
                                   {"joint_q": np.zeros(10), "joint_qd": np.zeros(9)}, "state"])
def test_not_a_world_state_is_a_value_error_naming_the_argument(planner, value):
    with pytest.raises(ValueError, match=r"Planner\.compute_action: world_state must be a WorldState"):
        planner.compute_action(value)


@pytest.mark.parametrize("entry", ["x", "1.0", None, [1.0, 2.0]])
def test_entries_that_are_not_numbers_are_refused(planner, entry):
    s = _state(planner)
    q = s.joint_q.astype(object)
    q[0] = entry
    s.joint_q = q
    with pytest.raises(ValueError, match=r"world_state\.joint_q"):
        planner.compute_action(s)


def test_a_wrong_size_or_a_nan_names_the_entry(planner):
    s = _state(planner)
    s.joint_qd = np.zeros(len(s.joint_qd) + 1)
    with pytest.raises(ValueError, match=r"world_state\.joint_qd must be a flat array of 9 entries"):
        planner.compute_action(s)
    s = _state(planner)
    s.joint_qd[4] = np.nan
    with pytest.raises(ValueError, match=r"world_state holds NaN or infinite values at joint_qd\[4\]"):
        planner.compute_action(s)


def test_the_box_and_base_quaternions_are_found(planner):
    start, label = _box_quaternion(planner)
    assert label.endswith("box_free_joint")
    np.testing.assert_allclose(_state(planner).joint_q[start:start + 4], [0, 0, 0, 1], atol=1e-6)
    assert len(planner._quaternions) == 1  # the omnidirectional base is planar (x, y, yaw): no quaternion


def test_a_zero_quaternion_is_refused(planner):
    s = _state(planner)
    start, _ = _box_quaternion(planner)
    s.joint_q[start:start + 4] = 0.0
    with pytest.raises(ValueError, match=r"joint_q\[6:10\] \(the quaternion xyzw of 'box_free_joint'\) is all zeros"):
        planner.compute_action(s)


def test_a_quaternion_far_from_unit_length_is_refused(planner):
    s = _state(planner)
    start, _ = _box_quaternion(planner)
    s.joint_q[start:start + 4] = [0.0, 0.0, 0.0, 1.5]
    with pytest.raises(ValueError, match="has length 1.5, not 1"):
        planner.compute_action(s)


def test_a_nearly_unit_quaternion_is_normalised_with_a_warning(planner):
    s = _state(planner)
    start, _ = _box_quaternion(planner)
    q = np.array([0.0, 0.0, np.sin(0.2), np.cos(0.2)]) * 1.02
    s.joint_q[start:start + 4] = q
    with pytest.warns(RuntimeWarning, match="has length 1.02, not 1: normalised"):
        u = planner.compute_action(s)
    assert np.all(np.isfinite(u))
    np.testing.assert_allclose(planner.sim.observed_q.numpy()[start:start + 4], q / 1.02, atol=1e-6)
    np.testing.assert_allclose(s.joint_q[start:start + 4], q)  # the caller's state is left as it was
    s.joint_q[start:start + 4] = q / 1.02 * (1.0 + 1e-6)  # float32 rounding: normalised without a word
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        planner.compute_action(s)


def test_checked_state_directly():
    class S:
        joint_q = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0]
        joint_qd = [0.0] * 6

    with pytest.raises(ValueError, match=r"^W: s\.joint_q\[3:7\] \(the quaternion xyzw of 'free'\) has length 2"):
        checked_state(S(), coords=7, dofs=6, quaternions=[(3, "free")], caller="W", argument="s")
    S.joint_q = [1, 2, 3, 0, 0, 0, 1]  # integers are numbers
    q, qd = checked_state(S(), coords=7, dofs=6, quaternions=[(3, "free")])
    assert q.dtype == np.float64 and q.tolist() == [1, 2, 3, 0, 0, 0, 1]
    S.joint_q = [True] * 7
    with pytest.raises(ValueError, match="must hold numbers"):
        checked_state(S(), coords=7, dofs=6)


@pytest.mark.parametrize("position, yaw", [(None, 0.0), ((1.0, 2.0), 0.0), ((1.0, "2", 0.0), 0.0),
                                           ((0.0, float("nan"), 0.0), 0.0), ((1.0, 2.0, 0.0), float("inf")),
                                           ((1.0, 2.0, 0.0), None), ((1.0, 2.0, 0.0), "0.5")])
def test_set_goal_refuses_what_is_not_a_finite_goal(planner, position, yaw):
    with pytest.raises(ValueError, match="Planner.set_goal: (position|yaw)"):
        planner.set_goal(position, yaw)


def test_set_goal_accepts_a_finite_goal(planner):
    planner.set_goal(np.array([1.0, 2, 0.0]), 0.5)
    planner.set_goal([1, 2, 0], np.float32(0.5))
