"""wmppi.kinematics: the forward-only FK and IK give Newton's results, and keep Newton's on a gradient tape."""

import newton
import numpy as np
import warp as wp

from wmppi.kinematics import eval_fk, eval_ik
from wmppi.simulator import Simulator
from wmppi.task import load_task


def _sim(task="pick", requires_grad=False):
    return Simulator(load_task(task), 3, device="cpu", requires_grad=requires_grad)


def _random_joints(sim, seed):
    rng = np.random.default_rng(seed)
    s = sim.state
    q = s.joint_q.numpy() + rng.uniform(-0.3, 0.3, s.joint_q.shape).astype(np.float32)
    qd = rng.uniform(-1.0, 1.0, s.joint_qd.shape).astype(np.float32)
    return q, qd


def test_forward_kinematics_equals_newtons_bit_for_bit():
    sim = _sim()
    m, s = sim.model, sim.state
    q, qd = _random_joints(sim, 0)
    ours, newtons = m.state(), m.state()
    eval_fk(m, wp.array(q, device="cpu"), wp.array(qd, device="cpu"), ours)
    newton.eval_fk(m, wp.array(q, device="cpu"), wp.array(qd, device="cpu"), newtons)
    assert np.array_equal(ours.body_q.numpy(), newtons.body_q.numpy())
    assert np.array_equal(ours.body_qd.numpy(), newtons.body_qd.numpy())
    assert not np.array_equal(ours.body_q.numpy(), s.body_q.numpy())  # the joints moved the bodies


def test_inverse_kinematics_equals_newtons_and_inverts_fk():
    sim = _sim()
    m = sim.model
    q, qd = _random_joints(sim, 1)
    state = m.state()
    newton.eval_fk(m, wp.array(q, device="cpu"), wp.array(qd, device="cpu"), state)
    ours_q, ours_qd = wp.zeros_like(state.joint_q), wp.zeros_like(state.joint_qd)
    new_q, new_qd = wp.zeros_like(state.joint_q), wp.zeros_like(state.joint_qd)
    eval_ik(m, state, ours_q, ours_qd)
    newton.eval_ik(m, state, new_q, new_qd)
    assert np.array_equal(ours_q.numpy(), new_q.numpy()) and np.array_equal(ours_qd.numpy(), new_qd.numpy())
    np.testing.assert_allclose(ours_q.numpy(), q, atol=1e-4)
    np.testing.assert_allclose(ours_qd.numpy(), qd, atol=1e-3)


def _launched(sim) -> list:
    launched = []
    original = wp.launch

    def recording(kernel, *a, **k):
        launched.append(kernel)
        return original(kernel, *a, **k)

    wp.launch = recording
    try:
        eval_fk(sim.model, sim.state.joint_q, sim.state.joint_qd, sim.state)
        eval_ik(sim.model, sim.state, sim.state.joint_q, sim.state.joint_qd)
    finally:
        wp.launch = original
    return launched


def test_the_copies_are_forward_only_and_outside_newtons_module_and_a_tape_keeps_newtons():
    from newton._src.sim import articulation

    newtons = articulation.eval_articulation_fk.module
    launched = _launched(_sim())
    assert [k.key for k in launched] == ["eval_articulation_fk", "eval_articulation_ik"]
    assert all(k.module is not newtons and k.options["enable_backward"] is False for k in launched)
    taped = _launched(_sim(requires_grad=True))  # the gradient refiner differentiates through Newton's
    assert [k.module for k in taped] == [newtons, newtons]
