"""FusedXPBD: Newton's XPBD states and contact forces from fewer launches; Newton's own step where it can't."""

import dataclasses
import sys
from pathlib import Path

import newton
import numpy as np
import pytest
import warp as wp

from wmppi.fused_xpbd import FusedXPBD
from wmppi.simulation_config import XPBDConfig
from wmppi.simulator import Simulator
from wmppi.task import load_task

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from profile_iteration import count_launches  # noqa: E402  (the node count the benchmark publishes)

_XPBD_FIELDS = {f.name for f in dataclasses.fields(XPBDConfig)}


def _with(task, **fields):
    """``task`` with ``simulation`` fields replaced; :class:`XPBDConfig`'s names (``jacobi``, ``block_dim``, ...)
    set the ``simulation.xpbd`` block."""
    sim = task.simulation
    xpbd = {key: fields.pop(key) for key in list(fields) if key in _XPBD_FIELDS}
    if xpbd:
        fields["xpbd"] = dataclasses.replace(sim.xpbd or XPBDConfig(), **xpbd)
    return dataclasses.replace(task, simulation=dataclasses.replace(sim, **fields))


def _rollout(task, fused, commands, worlds=2, device="cpu", streams=True):
    """Body poses and contact forces after each control step under ``commands`` (worlds, steps, nu);
    ``streams=False`` runs a Jacobi solver's three solves on one stream.

    The forces are per contact row on the CPU, ``(steps, rows, 6)``, and summed per pair of shapes on a GPU,
    ``(steps, shapes, shapes, 6)``: there the collision pipeline writes its rows in the order its atomic counters
    hand them out, which may differ from run to run.
    """
    sim = Simulator(_with(task, fused=fused), worlds, device=device)
    assert type(sim.solver) is (FusedXPBD if fused else newton.solvers.SolverXPBD)
    if not streams:
        sim.solver._jacobi_streams = (None, None)
    controls = wp.array(commands.astype(np.float32), dtype=float, device=device)
    sim.reset()
    poses, forces = [], []
    for step in range(commands.shape[1]):
        sim.apply_controls(controls, step)
        sim.launch_steps(step)
        poses.append(sim.state.body_q.numpy().copy())
        f = sim.observables.contact_f.numpy().copy()
        if sim.device.is_cuda:
            c, n = sim.contacts, sim.model.shape_count
            rows = int(c.rigid_contact_count.numpy()[0])
            f, row_forces = np.zeros((n, n, 6)), f[:rows]
            np.add.at(f, (c.rigid_contact_shape0.numpy()[:rows], c.rigid_contact_shape1.numpy()[:rows]), row_forces)
        forces.append(f)
    return np.array(poses), np.array(forces)


def _replayed(task, commands, device="cuda:0"):
    """A simulator of ``commands.shape[0]`` worlds after its rollout under ``commands``, replayed from a captured
    graph (the reset is device work too: the graph starts from it)."""
    sim = Simulator(task, commands.shape[0], device=device)
    controls = wp.array(commands.astype(np.float32), dtype=float, device=device)
    with wp.ScopedCapture(device=device) as capture:
        sim.reset()
        for step in range(commands.shape[1]):
            sim.apply_controls(controls, step)
            sim.launch_steps(step)
    wp.capture_launch(capture.graph)
    return sim


def _push_commands(task, steps=30):
    """The base drives into the box and pushes it (world 0 straight, world 1 turning)."""
    commands = np.zeros((2, steps, len(task.robot.controls)))
    commands[0, :, 0] = 0.5
    commands[1, :, :2] = [0.4, 0.1]
    commands[1, :, 2] = 0.3
    return commands


def test_push_box_states_and_contact_forces_are_newtons():
    # the base drives into the box and pushes it: ground, box and robot contacts, the planar joint, 4 iterations
    task = load_task("push_box")
    commands = _push_commands(task)
    plain, plain_f = _rollout(task, False, commands)
    fused, fused_f = _rollout(task, True, commands)
    assert np.abs(plain[-1] - plain[0]).max() > 0.3  # something moved a lot
    assert np.abs(plain_f).max() > 1.0  # and pushed: contact forces of more than a newton
    np.testing.assert_allclose(fused, plain, rtol=0, atol=1e-6)
    np.testing.assert_allclose(fused_f, plain_f, rtol=1e-5, atol=1e-4)


def _pick_commands(task, steps=8):
    """Random commands within the limits, the fingers pushed apart: finger 1 opening, finger 2 (which mimics it)
    closing, with full force."""
    rng = np.random.default_rng(0)
    lo = np.array([c.lower for c in task.robot.controls])
    hi = np.array([c.upper for c in task.robot.controls])
    commands = rng.uniform(lo, hi, size=(2, steps, len(lo)))
    names = [c.joint for c in task.robot.controls]
    commands[:, :, names.index("panda_finger_joint1")] = hi[names.index("panda_finger_joint1")]
    commands[:, :, names.index("panda_finger_joint2")] = lo[names.index("panda_finger_joint2")]
    return commands


def _poses_by_switch(switch, task, commands):
    """{value: the fused rollout's poses} with ``simulation.xpbd.<switch>`` False, then True."""
    return {value: _rollout(_with(task, **{switch: value}), True, commands)[0] for value in (False, True)}


def test_pick_states_are_newtons():
    # the 12-DOF arm with gravity compensation, 4 substeps of 12 iterations (the world's), joint limits and the
    # fingers' mimic coupling, in Newton's order (pick's rollouts run the Jacobi mode: tests/test_jacobi_xpbd.py)
    task = _with(load_task("pick"), jacobi=False, rollout_iterations=None, rollout_substeps=None)
    commands = _pick_commands(task)
    plain, _ = _rollout(task, False, commands)
    fused, _ = _rollout(task, True, commands)
    assert np.abs(plain[-1] - plain[0]).max() > 0.01
    np.testing.assert_allclose(fused, plain, rtol=0, atol=1e-6)
    sim = Simulator(task, 2, device="cpu")
    assert sim.solver.fused and sim.solver._has_joint_mimics  # the mimic solve runs inside the fused step
    # the coupling holds: both fingers stand equally open (their offsets along the hand's y axis), though their
    # commands are opposite
    hand, left, right = (sim.body_index(f"robot/{link}") for link in ("panda_hand", "panda_leftfinger",
                                                                        "panda_rightfinger"))
    per_world = sim.bodies_per_world
    for w in range(2):
        x = fused[-1, w * per_world:(w + 1) * per_world]
        (qx, qy, qz, qw), origin = x[hand, 3:], x[hand, :3]
        u = -np.array([qx, qy, qz])  # the hand's inverse rotation
        def in_hand(point):
            d = point - origin
            t = 2.0 * np.cross(u, d)
            return d + qw * t + np.cross(u, t)
        opening_left, opening_right = in_hand(x[left, :3])[1], -in_hand(x[right, :3])[1]
        assert 0.0 < opening_left < 0.045 and abs(opening_left - opening_right) < 1e-3, (opening_left, opening_right)


@pytest.mark.parametrize("jacobi", [False, True])
def test_the_listed_mimic_launch_is_newtons_arithmetic(monkeypatch, jacobi):
    # one thread a follower joint instead of one a joint: the same follower solves, so the same bits on the CPU
    # the listed kernel itself (its lean build: below)
    task = _with(load_task("pick"), jacobi=jacobi, lean_solves=False)
    commands = _pick_commands(task)
    poses = _poses_by_switch("listed_mimics", task, commands)
    assert np.abs(poses[False][-1] - poses[False][0]).max() > 0.01
    np.testing.assert_array_equal(poses[True], poses[False])
    sim = Simulator(task, 3, device="cpu")
    dims = {}
    original = wp.launch

    def recording(kernel, dim, *args, **kwargs):
        dims.setdefault(kernel.key, set()).add(dim if isinstance(dim, int) else tuple(dim))
        return original(kernel, dim, *args, **kwargs)

    unlisted = Simulator(_with(task, listed_mimics=False), 3, device="cpu")
    monkeypatch.setattr(wp, "launch", recording)
    sim.reset()
    sim.launch_steps(0)
    followers = int((sim.model.joint_mimic_joint.numpy() >= 0).sum())
    assert followers == 3  # pick: panda_finger_joint2 mimics panda_finger_joint1, in each of the 3 worlds
    assert dims["solve_listed_joint_mimics"] == {followers} and "solve_joint_mimics" not in dims
    dims.clear()
    sim = unlisted
    sim.reset()
    sim.launch_steps(0)
    assert dims["solve_joint_mimics"] == {sim.model.joint_count} and "solve_listed_joint_mimics" not in dims


@pytest.mark.parametrize("jacobi", [False, True])
def test_the_lean_solves_are_newtons_arithmetic(jacobi):
    # pick has no DISTANCE joint, no D6 joint and prismatic fingers: the lean builds of the joint and the listed
    # mimic solves run, and give Newton's kernels' bits on the CPU
    task = _with(load_task("pick"), jacobi=jacobi)
    commands = _pick_commands(task)
    poses = _poses_by_switch("lean_solves", task, commands)
    assert np.abs(poses[False][-1] - poses[False][0]).max() > 0.01
    np.testing.assert_array_equal(poses[True], poses[False])
    for lean in (True, False):
        sim = Simulator(_with(task, lean_solves=lean), 2, device="cpu")
        sim.reset()
        counts = count_launches(lambda: sim.launch_steps(0))
        assert (counts["solve_lean_body_joints"] > 0) == lean and (counts["solve_body_joints"] > 0) != lean
        assert (counts["solve_lean_listed_mimics"] > 0) == lean
        assert (counts["solve_listed_joint_mimics"] > 0) != lean


def _joint_model(case):
    """Two worlds of a model with a joint the lean solves leave out, beside a revolute pendulum they do not: a
    two-axis D6 pendulum turned about its locked axis (``d6``), a rope of a DISTANCE joint (``distance``) or a
    follower of two linear coordinates mimicking another (``d6_mimic``), each started off its rest."""
    world = newton.ModelBuilder()
    cfg = newton.ModelBuilder.JointDofConfig
    inertia = wp.mat33(np.eye(3) * 0.01)

    def body(x, yaw=0.0):
        turn = wp.quat_from_axis_angle(wp.vec3(0.0, 0.0, 1.0), yaw)
        return world.add_link(xform=wp.transform(wp.vec3(*x), turn), mass=1.0, inertia=inertia)

    a = body((0.3, 0.0, 1.0))
    world.add_joint_revolute(-1, a, axis=(0.0, 1.0, 0.0), parent_xform=wp.transform(wp.vec3(0.0, 0.0, 1.0),
                                                                                      wp.quat_identity()),
                             child_xform=wp.transform(wp.vec3(-0.3, 0.0, 0.0), wp.quat_identity()))
    b = body((0.0, 0.4, 1.3), yaw=0.3 if case == "d6" else 0.0)  # turned about the D6's locked axis
    anchor = wp.transform(wp.vec3(0.0, 0.4, 1.0), wp.quat_identity())
    if case == "d6":
        world.add_joint_d6(-1, b, angular_axes=[cfg(axis=(1.0, 0.0, 0.0)), cfg(axis=(0.0, 1.0, 0.0))],
                           parent_xform=anchor,
                           child_xform=wp.transform(wp.vec3(0.05, 0.0, -0.3), wp.quat_identity()))
    elif case == "distance":
        world.add_joint_distance(-1, b, parent_xform=anchor, min_distance=0.0, max_distance=0.2)
    else:
        lin = [cfg(axis=(1.0, 0.0, 0.0)), cfg(axis=(0.0, 1.0, 0.0))]
        leader = world.add_joint_d6(-1, b, linear_axes=lin, parent_xform=anchor)
        c = body((0.1, -0.4, 1.0))
        follower = world.add_joint_d6(-1, c, linear_axes=lin,
                                      parent_xform=wp.transform(wp.vec3(0.0, -0.4, 1.0), wp.quat_identity()))
        world.set_joint_mimic(follower, leader, coeffs=(0.0, -1.0))
    scene = newton.ModelBuilder()
    scene.replicate(world, 2)
    return scene.finalize(device="cpu")


@pytest.mark.parametrize("case", ["d6", "distance", "d6_mimic"])
def test_joints_the_lean_solves_leave_out_step_newtons_kernels(case):
    # the lean builds have no code for these joints: a model that has them launches Newton's kernel of that
    # solve, and its states are those without the lean solves
    model = _joint_model(case)
    states = {}
    for lean in (False, True):
        solver = FusedXPBD(model, iterations=4, lean_solves=lean)
        a, b, control = model.state(), model.state(), model.control()
        counts = count_launches(lambda: solver.step(a, b, control, None, 1.0 / 240.0))
        for _ in range(40):
            solver.step(a, b, control, None, 1.0 / 240.0)
            a, b = b, a
        states[lean] = a.body_q.numpy()
        if case == "d6_mimic":  # two linear axes are no loss to the joint solve, only to the mimic solve
            assert counts["solve_listed_joint_mimics"] > 0 and counts["solve_lean_listed_mimics"] == 0
            assert (counts["solve_lean_body_joints"] > 0) == lean
        else:
            assert counts["solve_body_joints"] > 0 and counts["solve_lean_body_joints"] == 0
    assert np.abs(states[False] - model.body_q.numpy()).max() > 0.01  # the bodies moved
    np.testing.assert_array_equal(states[True], states[False])


@pytest.mark.parametrize("case", ["plain", "requires_grad", "deterministic"])
def test_a_differentiable_or_deterministic_model_keeps_newtons_joint_and_mimic_kernels(monkeypatch, case):
    # the listed and the lean kernels have no adjoint and none of the deterministic mode's module options: such
    # models step Newton's own
    if case == "deterministic":  # the solvers built now take it as their module option
        monkeypatch.setattr(wp.config, "deterministic", wp.DeterministicMode.RUN_TO_RUN)
    task = _with(load_task("pick"), jacobi=False)
    sim = Simulator(task, 1, device="cpu", requires_grad=case == "requires_grad")
    sim.reset()
    counts = count_launches(lambda: sim.launch_steps(0))
    ours = case == "plain"
    assert (counts["solve_lean_listed_mimics"] > 0) == ours and (counts["solve_lean_body_joints"] > 0) == ours
    assert (counts["solve_joint_mimics"] > 0) != ours and (counts["solve_body_joints"] > 0) != ours
    assert counts["solve_listed_joint_mimics"] == 0


@pytest.mark.skipif(not wp.is_cuda_available(), reason="the second stream is a CUDA stream")
@pytest.mark.parametrize("name", ["pick", "push_box", "push_box_step"])
def test_concurrent_collision_gives_the_serial_states_on_cuda(monkeypatch, name):
    # the collision on its own stream, eagerly and replayed from a captured graph, against the serial step. The
    # branch matters: push_box collided once per step instead of every substep ends 1 cm elsewhere (CPU);
    # push_box_step is push_box as shipped (collide: step, only the first substep forks)
    task = _with(load_task(name.removesuffix("_step")), jacobi=False)  # this branch serves Newton's order too
    if name == "push_box":
        task = _with(task, collide="substep")
    commands = _pick_commands(task) if name == "pick" else _push_commands(task)
    assert task.simulation.concurrent_collision  # the default is on
    serial, serial_f = _rollout(_with(task, concurrent_collision=False), True, commands, device="cuda:0")
    # where the branch's work went: the stream of each mimic launch and of each collision
    mimic_streams, collide_streams = [], []
    launch, collide = wp.launch, newton.CollisionPipeline.collide

    def spy_launch(kernel, *args, **kwargs):
        if getattr(kernel, "key", "") in ("solve_joint_mimics", "solve_listed_joint_mimics",
                                          "solve_lean_listed_mimics"):
            mimic_streams.append(kwargs.get("stream"))
        return launch(kernel, *args, **kwargs)

    def spy_collide(self, *args, **kwargs):
        collide_streams.append(wp.get_stream("cuda:0"))
        return collide(self, *args, **kwargs)

    monkeypatch.setattr(wp, "launch", spy_launch)
    monkeypatch.setattr(newton.CollisionPipeline, "collide", spy_collide)
    concurrent, concurrent_f = _rollout(task, True, commands, device="cuda:0")
    monkeypatch.setattr(wp, "launch", launch)
    monkeypatch.setattr(newton.CollisionPipeline, "collide", collide)
    assert all(s is None for s in mimic_streams)  # Newton's order: the mimic solve on the step's stream
    default = wp.get_stream("cuda:0")
    assert collide_streams and all(s != default for s in collide_streams)
    assert np.abs(serial[-1] - serial[0]).max() > 0.01
    # atomic additions on a GPU come in any order, serial or not
    np.testing.assert_allclose(concurrent, serial, rtol=0, atol=1e-4)
    np.testing.assert_allclose(concurrent_f, serial_f, rtol=1e-3, atol=1e-2)
    sim = _replayed(task, commands)
    assert sim._collide_stream is not None
    np.testing.assert_allclose(sim.state.body_q.numpy(), serial[-1], rtol=0, atol=1e-4)


def test_an_iteration_costs_four_nodes_instead_of_seven():
    task = load_task("push_box")
    counts = {}
    for fused in (False, True):
        sim = Simulator(_with(task, fused=fused), 2, device="cpu")
        sim.reset()
        sim.launch_steps(0)  # warm: the fused buffers exist
        counts[fused] = sum(count_launches(lambda: sim.launch_steps(0)).values())
    print(f"launches, memsets and copies of one push_box control step: Newton {counts[False]}, fused {counts[True]}")
    sim_cfg = task.simulation
    iterations = sim_cfg.solver_options.get("iterations", 2)
    assert counts[False] - counts[True] >= 3 * iterations * sim_cfg.substeps


def test_models_it_does_not_cover_take_newtons_step():
    builder = newton.ModelBuilder()
    builder.add_particle((0.0, 0.0, 1.0), (0.0, 0.0, 0.0), mass=1.0)
    body = builder.add_body(xform=wp.transform((0.0, 0.0, 0.5), wp.quat_identity()))
    builder.add_shape_sphere(body, radius=0.1)
    builder.add_ground_plane()
    model = builder.finalize(device="cpu")
    solver = FusedXPBD(model, iterations=2)
    assert not solver.fused
    a, b = model.state(), model.state()
    pipeline = newton.CollisionPipeline(model)
    contacts = pipeline.contacts()
    pipeline.collide(a, contacts)
    solver.step(a, b, model.control(), contacts, 0.01)  # Newton's step: the particle falls
    assert b.particle_q.numpy()[0, 2] < 1.0


def test_bad_fused_names_the_field():
    from wmppi.config import ConfigError

    task = load_task("push_box")
    with pytest.raises(ConfigError, match="simulation.xpbd.fused"):
        _with(task, fused="yes").simulation.validate("push_box.yaml", "simulation")


def _pendulum_and_kinematic_body():
    """A hinge driven by joint_f, and a kinematic body with a velocity that gravity must not change."""
    builder = newton.ModelBuilder()
    link = builder.add_link(xform=wp.transform((0.0, 0.0, 1.0), wp.quat_identity()))
    builder.add_shape_box(link, hx=0.2, hy=0.05, hz=0.05)
    builder.add_joint_revolute(-1, link, parent_xform=wp.transform((0.0, 0.0, 1.0), wp.quat_identity()),
                               axis=(0.0, 1.0, 0.0))
    builder.add_articulation([0])
    mover = builder.add_body(xform=wp.transform((1.0, 0.0, 0.5), wp.quat_identity()), is_kinematic=True)
    builder.add_shape_sphere(mover, radius=0.1)
    model = builder.finalize(device="cpu")
    model.body_qd.assign(np.array([[0, 0, 0, 0, 0, 0], [0.0, 0.3, 0.0, 0.0, 0.0, 0.0]], dtype=np.float32))
    return model


def _pendulum_states(solver_cls, **options):
    model = _pendulum_and_kinematic_body()
    solver = solver_cls(model, iterations=2, **options)
    a, b, control = model.state(), model.state(), model.control()
    control.joint_f.assign(np.array([2.0], dtype=np.float32))
    poses = []
    for _ in range(20):
        a.clear_forces()
        solver.step(a, b, control, None, 0.01)
        a, b = b, a
        poses.append(a.body_q.numpy().copy())
    return np.array(poses)


def test_joint_forces_beside_a_kinematic_body_are_newtons():
    # (the kinematic copy the fused step skips without kinematic bodies changes nothing here either: integration
    # already leaves a kinematic body alone; the test guards the flag and the joint forces)
    newtons = _pendulum_states(newton.solvers.SolverXPBD)
    assert np.abs(newtons[-1, 0, 3:] - newtons[0, 0, 3:]).max() > 1e-3  # the torque turns the hinge
    np.testing.assert_allclose(newtons[:, 1, :3], [[1.0, 0.0, 0.5]] * 20, atol=1e-6)  # gravity leaves it alone
    fused = FusedXPBD(_pendulum_and_kinematic_body(), iterations=2)
    assert fused.fused and fused._kinematic
    assert not Simulator(load_task("push_box"), 1, device="cpu").solver._kinematic
    np.testing.assert_allclose(_pendulum_states(FusedXPBD), newtons, rtol=0, atol=1e-6)
    # joint_forces=False is a promise that joint_f is zero: broken, the torque is not applied
    ignored = _pendulum_states(FusedXPBD, joint_forces=False)
    assert np.abs(ignored[-1, 0, 3:] - newtons[-1, 0, 3:]).max() > 1e-4


def test_the_simulator_applies_joint_forces_only_for_effort_controls():
    task = load_task("push_box")
    assert not Simulator(task, 1, device="cpu").solver.joint_forces
    controls = [dataclasses.replace(c, mode="effort") if i == 2 else c for i, c in enumerate(task.robot.controls)]
    effort = dataclasses.replace(task, robots=(dataclasses.replace(task.robot, controls=tuple(controls)),))
    assert Simulator(effort, 1, device="cpu").solver.joint_forces
    from wmppi.config import ConfigError
    with pytest.raises(ConfigError, match=r"'simulation.solver_options.joint_forces'"):
        Simulator(_with(task, solver_options={"iterations": 3, "joint_forces": False}), 1, device="cpu")
