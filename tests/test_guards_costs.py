"""Cost terms whose bugs no other test would see: joint limits, control effort and the roll/pitch frame."""

import numpy as np
import pytest
import warp as wp
from guard_arm import write_arm_task

from wmppi.objective import WeightedSumObjective
from wmppi.simulator import Simulator
from wmppi.task import TermConfig, load_task


def _costs(sim, terms, state, controls=None, step=0, steps=1):
    """The running cost of every world of ``sim`` reset to ``state``, column ``step`` of ``steps``."""
    objective = WeightedSumObjective(terms)
    sim.set_world_state(state)
    sim.reset()
    objective.bind(sim)
    costs = wp.zeros((sim.world_count, steps), dtype=float, device=sim.device)
    objective.running(sim, controls, step, costs)
    return costs.numpy()[:, step]


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    return Simulator(load_task(write_arm_task(tmp_path_factory.mktemp("arm"))), 1, device="cpu")


@pytest.mark.parametrize("shoulder, elbow", [(2.4, -2.6), (-2.45, 0.0), (0.0, 2.32), (1.0, -1.0)])
def test_joint_limits_cost_the_squared_violation_of_limits_shrunk_by_the_margin(arm, shoulder, elbow):
    # URDF limits [-2.5, 2.5] rad; a margin of 0.2 rad shrinks them to [-2.3, 2.3]
    s = arm.initial_state.copy()
    s.joint_q[:2] = (shoulder, elbow)
    cost = _costs(arm, [TermConfig(type="joint_limits", weight=3.0, margin=0.2)], s)[0]
    expected = 3.0 * sum(max(0.0, -2.3 - q) ** 2 + max(0.0, q - 2.3) ** 2 for q in (shoulder, elbow))
    assert cost == pytest.approx(expected, rel=1e-3, abs=1e-6)
    if abs(shoulder) > 2.3 or abs(elbow) > 2.3:
        assert cost > 1e-4  # inside the URDF's limits, outside the shrunk ones: a cost


def test_control_effort_reads_the_controls_of_its_own_step(arm):
    s = arm.initial_state.copy()
    u = np.array([[[0.1, -0.2], [0.5, 0.3], [-1.0, 0.7]]], dtype=np.float32)  # (K=1, T=3, nu=2)
    controls = wp.array(u, device="cpu")
    for step in range(3):
        cost = _costs(arm, [TermConfig(type="control_effort", weight=0.5)], s, controls, step, steps=3)[0]
        assert cost == pytest.approx(0.5 * float(np.sum(u[0, step] ** 2)), rel=1e-5), step


def _q(axis, angle):
    q = np.zeros(4)
    q["xyz".index(axis)] = np.sin(angle / 2)
    q[3] = np.cos(angle / 2)
    return q


def _mul(a, b):  # xyzw
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz])


@pytest.fixture(scope="module")
def push_box():
    return Simulator(load_task("push_box"), 1, device="cpu")


REFERENCE = (0.3, 0.4, 0.7)  # a generic orientation: world-frame and body-frame errors differ


@pytest.mark.parametrize("error, expected", [
    (_q("z", 0.9), 0.0),  # a turn about world Z is no roll or pitch
    (_q("x", 0.2), 0.2),  # roll about world X
    (_q("y", -0.15), 0.15),  # pitch about world Y
    (_mul(_q("z", 0.5), _q("x", 0.25)), None),  # roll and yaw: compared with the definition below
])
def test_roll_pitch_is_the_error_of_the_body_against_the_reference_in_the_world_frame(push_box, error, expected):
    sim = push_box
    ref = _mul(_q("z", REFERENCE[2]), _mul(_q("y", REFERENCE[1]), _q("x", REFERENCE[0])))  # rpy: Rz Ry Rx
    body = _mul(error, ref)  # the body is the reference turned by ``error`` in the world frame
    s = sim.initial_state.copy()
    b = sim.coord_index("box")
    s.joint_q[b + 3:b + 7] = body
    cost = _costs(sim, [TermConfig(type="roll_pitch", actor="box", weight=2.0, reference_rpy=REFERENCE)], s)[0]
    x, y, z, w = error
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1, 1))
    if expected is None:
        expected = float(np.hypot(roll, pitch))
        assert 0.2 < expected < 0.3
    assert cost == pytest.approx(2.0 * expected, abs=2e-4)
