"""The joint solve split into rows (``FusedXPBD.joint_threads``): Newton's deltas, in more threads a joint."""

import dataclasses

import newton
import numpy as np
import pytest
import warp as wp
from newton._src.solvers.xpbd.kernels import solve_body_joints

from wmppi.fused_xpbd import FusedXPBD
from wmppi.kernels.joint_rows import PARTS, solve_body_joint_rows
from wmppi.simulator import Simulator
from wmppi.task import load_task

Dof = newton.ModelBuilder.JointDofConfig


def _every_joint_type():
    """A model with each joint type and branch of the solve: limited and driven revolute and prismatic joints,
    fixed, ball, distance (limited, and without limits), D6 joints with one and with two angular axes, a free
    body; some joints to the world."""
    b = newton.ModelBuilder()
    links = [b.add_link(mass=1.0 + 0.3 * i, com=wp.vec3(0.01 * i, 0.0, -0.02),
                        inertia=wp.mat33(np.diag([0.02, 0.03, 0.04]) * (1 + 0.1 * i)),
                        xform=wp.transform(wp.vec3(0.3 * i, 0.1, 0.5), wp.quat_identity())) for i in range(9)]
    frame = wp.transform(wp.vec3(0.1, 0.0, 0.05), wp.quat_from_axis_angle(wp.vec3(0.0, 0.0, 1.0), 0.3))
    joints = [
        b.add_joint_revolute(-1, links[0], parent_xform=frame, axis=(0.0, 0.0, 1.0), target_kd=50.0,
                             target_qd=0.4),
        b.add_joint_revolute(links[0], links[1], axis=(0.0, 1.0, 0.0), limit_lower=-0.2, limit_upper=0.2,
                             target_ke=200.0, target_kd=5.0, target_q=0.1),
        b.add_joint_prismatic(links[1], links[2], child_xform=frame, axis=(1.0, 0.0, 0.0), limit_lower=-0.1,
                              limit_upper=0.3, target_ke=300.0, target_q=0.05),
        b.add_joint_fixed(links[2], links[3], parent_xform=frame),
        b.add_joint_ball(links[3], links[4]),
        b.add_joint_d6(links[4], links[5], linear_axes=[Dof(axis=(1.0, 0.0, 0.0), limit_lower=-0.05,
                                                             limit_upper=0.05)],
                       angular_axes=[Dof(axis=(1.0, 0.0, 0.0), target_kd=20.0, target_qd=-0.3),
                                     Dof(axis=(0.0, 1.0, 0.0), limit_lower=-0.4, limit_upper=0.4)]),
        b.add_joint_d6(links[5], links[6], linear_axes=[Dof(axis=(1.0, 0.0, 0.0), target_kd=100.0),
                                                        Dof(axis=(0.0, 1.0, 0.0), target_ke=50.0, target_q=0.02)],
                       angular_axes=[Dof(axis=(0.0, 0.0, 1.0), target_ke=80.0, target_q=0.2)]),
        b.add_joint_distance(links[6], links[7], min_distance=0.1, max_distance=0.2),
        b.add_joint_distance(links[7], links[8], min_distance=-1.0, max_distance=-1.0),  # no limits: no delta
    ]
    b.add_articulation(joints)
    b.add_body(mass=2.0, inertia=wp.mat33(np.eye(3) * 0.01), xform=wp.transform(wp.vec3(0.0, 1.0, 0.3), wp.quat_identity()))  # a free joint
    return b.finalize(device="cpu")


def _perturbed_state(model, seed):
    """Poses off the joints' constraints and random velocities, so that every row has an error."""
    rng = np.random.default_rng(seed)
    q = model.body_q.numpy().copy()
    q[:, :3] += rng.normal(scale=0.05, size=(len(q), 3))
    quat = q[:, 3:] + rng.normal(scale=0.2, size=(len(q), 4))
    q[:, 3:] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    qd = rng.normal(scale=0.5, size=(len(q), 6))
    return (wp.array(q.astype(np.float32), dtype=wp.transform, device=model.device),
            wp.array(qd.astype(np.float32), dtype=wp.spatial_vector, device=model.device))


def _deltas(model, solver, body_q, body_qd, control, parts, launched=None):
    """The joint solve's deltas: Newton's kernel (``parts`` None) or the rows in ``parts`` threads a joint, of
    which the first ``launched`` (default: all) are launched."""
    deltas = wp.zeros(model.body_count, dtype=wp.spatial_vector, device=model.device)
    inputs = [body_q, body_qd, model.body_com, solver.body_inv_mass_effective, solver.body_inv_inertia_effective,
              model.joint_type, model.joint_enabled, model.joint_parent, model.joint_child, model.joint_X_p,
              model.joint_X_c, model.joint_limit_lower, model.joint_limit_upper, model.joint_qd_start,
              model.joint_target_q_start, model.joint_dof_dim, model.joint_axis, control.joint_target_q,
              control.joint_target_qd, model.joint_target_ke, model.joint_target_kd, solver.joint_linear_compliance,
              solver.joint_angular_compliance, 0.7, 0.9, 0.01]  # relaxations apart, so a swap would show
    if parts is None:
        wp.launch(solve_body_joints, dim=model.joint_count, inputs=inputs, outputs=[deltas, None],
                  device=model.device)
    else:
        wp.launch(solve_body_joint_rows, dim=(launched or parts, model.joint_count), inputs=[*inputs, parts],
                  outputs=[deltas], device=model.device)
    return deltas.numpy()


def _scenes():
    yield "every joint type", _every_joint_type()
    for name in ("pick", "push_box_diffdrive"):
        yield name, Simulator(load_task(name), 3, device="cpu").model


@pytest.mark.parametrize("seed", [0, 1])
def test_the_rows_add_up_to_newtons_joint_solve(seed):
    # one thread a joint solves the rows in Newton's order: Newton's deltas bit for bit (the CPU adds in thread
    # order); more threads a joint add the same rows' deltas in another order: equal to float rounding
    for name, model in _scenes():
        solver = FusedXPBD(model, iterations=1)
        control = model.control()
        body_q, body_qd = _perturbed_state(model, seed)
        newton_deltas = _deltas(model, solver, body_q, body_qd, control, None)
        moved = np.abs(newton_deltas).max(axis=1) > 1e-6
        assert moved.sum() >= model.body_count // 2, name  # the test sees most bodies' rows
        np.testing.assert_array_equal(_deltas(model, solver, body_q, body_qd, control, 1), newton_deltas,
                                      err_msg=name)
        for parts in PARTS[1:]:
            rows = _deltas(model, solver, body_q, body_qd, control, parts)
            np.testing.assert_allclose(rows, newton_deltas, rtol=1e-5, atol=1e-6 * np.abs(newton_deltas).max(),
                                       err_msg=f"{name}, {parts} threads a joint")


def test_every_row_counts():
    # a row left out (a thread that solves nothing) shows: with one of the six rows' threads not launched, the
    # deltas differ from Newton's
    model = _every_joint_type()
    solver, control = FusedXPBD(model, iterations=1), model.control()
    body_q, body_qd = _perturbed_state(model, 2)
    full = _deltas(model, solver, body_q, body_qd, control, None)
    assert np.abs(_deltas(model, solver, body_q, body_qd, control, 6, launched=5) - full).max() > 1e-4


def _with(task, **fields):
    return dataclasses.replace(task, simulation=dataclasses.replace(task.simulation, **fields))


@pytest.mark.parametrize("jacobi", [True, False])
def test_pick_steps_alike_with_the_rows_split(monkeypatch, jacobi, device):
    # the solver with six threads a joint against Newton's joint kernel, pick's rollouts over 8 control steps on
    # every device (a GPU adds atomically in any order): the poses agree to float rounding grown over 384
    # iterations, and the switch reaches the launches
    task = _with(load_task("pick"), jacobi_xpbd=jacobi)
    rng = np.random.default_rng(5)
    lo = np.array([c.lower for c in task.robot.controls])
    hi = np.array([c.upper for c in task.robot.controls])
    commands = wp.array(rng.uniform(lo, hi, size=(2, 8, len(lo))).astype(np.float32), dtype=float, device=device)
    launched = []
    launch = wp.launch

    def spy(kernel, *args, **kwargs):
        launched.append(kernel.key)
        return launch(kernel, *args, **kwargs)

    poses = {}
    for threads in (None, 6):
        monkeypatch.setattr(FusedXPBD, "joint_threads", threads)
        sim = Simulator(task, 2, device=device)
        sim.reset()
        launched.clear()
        monkeypatch.setattr(wp, "launch", spy)
        for step in range(8):
            sim.apply_controls(commands, step)
            sim.launch_steps(step)
        monkeypatch.setattr(wp, "launch", launch)
        assert ("solve_body_joint_rows" in launched) == (threads is not None)
        assert ("solve_body_joints" in launched) == (threads is None)
        poses[threads] = sim.state.body_q.numpy()
    moved = np.abs(poses[6][:, :3] - Simulator(task, 2, device=device).state.body_q.numpy()[:, :3]).max()
    assert moved > 0.01
    np.testing.assert_allclose(poses[6], poses[None], atol=1e-3)


def test_bad_joint_threads_name_the_switch(monkeypatch):
    sim = Simulator(load_task("push_box"), 1, device="cpu")
    for bad in (4, 2.0, True, 0):
        monkeypatch.setattr(FusedXPBD, "joint_threads", bad)
        with pytest.raises(ValueError, match=r"FusedXPBD.joint_threads: must be None or one of 1, 2, 3, 6"):
            sim.launch_steps(0)
