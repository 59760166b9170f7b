"""FusedXPBD: Newton's XPBD states and contact forces from fewer launches; Newton's own step where it can't."""

import dataclasses

import newton
import numpy as np
import pytest
import warp as wp

from wmppi.fused_xpbd import FusedXPBD
from wmppi.simulator import Simulator
from wmppi.task import load_task


def _with(task, **fields):
    return dataclasses.replace(task, simulation=dataclasses.replace(task.simulation, **fields))


def _rollout(task, fused, commands, worlds=2):
    """Body poses and contact forces after each control step under ``commands`` (worlds, steps, nu)."""
    sim = Simulator(_with(task, fused_xpbd=fused), worlds, device="cpu")
    assert type(sim.solver) is (FusedXPBD if fused else newton.solvers.SolverXPBD)
    controls = wp.array(commands.astype(np.float32), dtype=float, device="cpu")
    sim.reset()
    poses, forces = [], []
    for step in range(commands.shape[1]):
        sim.apply_controls(controls, step)
        sim.launch_steps(step)
        poses.append(sim.state.body_q.numpy().copy())
        forces.append(sim.observables.contact_f.numpy().copy())
    return np.array(poses), np.array(forces)


def test_push_box_states_and_contact_forces_are_newtons():
    # the base drives into the box and pushes it: ground, box and robot contacts, the planar joint, 4 iterations
    task = load_task("push_box")
    steps, nu = 30, len(task.robot.controls)
    commands = np.zeros((2, steps, nu))
    commands[0, :, 0] = 0.5
    commands[1, :, :2] = [0.4, 0.1]
    commands[1, :, 2] = 0.3
    plain, plain_f = _rollout(task, False, commands)
    fused, fused_f = _rollout(task, True, commands)
    assert np.abs(plain[-1] - plain[0]).max() > 0.3  # something moved a lot
    assert np.abs(plain_f).max() > 1.0  # and pushed: contact forces of more than a newton
    np.testing.assert_allclose(fused, plain, rtol=0, atol=1e-6)
    np.testing.assert_allclose(fused_f, plain_f, rtol=1e-5, atol=1e-4)


def test_pick_states_are_newtons():
    # the 12-DOF arm with gravity compensation, 8 iterations and joint limits, its fingers closing
    task = load_task("pick")
    steps, nu = 8, len(task.robot.controls)
    rng = np.random.default_rng(0)
    lo = np.array([c.lower for c in task.robot.controls])
    hi = np.array([c.upper for c in task.robot.controls])
    commands = rng.uniform(lo, hi, size=(2, steps, nu))
    plain, _ = _rollout(task, False, commands)
    fused, _ = _rollout(task, True, commands)
    assert np.abs(plain[-1] - plain[0]).max() > 0.01
    np.testing.assert_allclose(fused, plain, rtol=0, atol=1e-6)


def test_an_iteration_costs_four_nodes_instead_of_seven(monkeypatch):
    task = load_task("push_box")
    counts = {}
    for fused in (False, True):
        sim = Simulator(_with(task, fused_xpbd=fused), 2, device="cpu")
        sim.reset()
        sim.launch_steps(0)  # warm: the fused buffers exist
        n = [0]
        launch, zero, copy = wp.launch, wp.array.zero_, wp.copy

        def count(f):
            def counted(*args, **kwargs):
                n[0] += 1
                return f(*args, **kwargs)
            return counted
        monkeypatch.setattr(wp, "launch", count(launch))
        monkeypatch.setattr(wp.array, "zero_", count(zero))
        monkeypatch.setattr(wp, "copy", count(copy))
        sim.launch_steps(0)
        monkeypatch.undo()
        counts[fused] = n[0]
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


def test_bad_fused_xpbd_names_the_field():
    from wmppi.config import ConfigError

    task = load_task("push_box")
    with pytest.raises(ConfigError, match="fused_xpbd"):
        _with(task, fused_xpbd="yes").simulation.validate("push_box.yaml", "simulation")
