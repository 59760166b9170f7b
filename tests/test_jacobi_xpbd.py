"""FusedXPBD's Jacobi mode (``simulation.xpbd.jacobi``): contacts and joints solved from the same poses."""

import sys
from pathlib import Path

import newton
import numpy as np
import pytest
import warp as wp
from newton._src.solvers.xpbd.kernels import apply_body_deltas

from wmppi.config import ConfigError
from wmppi.fused_xpbd import FusedXPBD
from wmppi.kernels.xpbd import apply_contact_and_joint_deltas_and_clear
from wmppi.planner import Planner
from wmppi.simulation_config import XPBDConfig
from wmppi.simulator import Simulator
from wmppi.task import TASKS_DIR, load_task
from wmppi.world import SimulatedWorld

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
from bench_planner import switches  # noqa: E402
from profile_iteration import count_launches  # noqa: E402
from test_fused_xpbd import _push_commands, _replayed, _rollout, _with  # noqa: E402  (the same scenes and rollout)


def _poses(task, commands, device="cpu", streams=True):
    """Body poses after each control step (test_fused_xpbd's rollout)."""
    return _rollout(task, True, commands, worlds=commands.shape[0], device=device, streams=streams)[0]


def _launch_arguments(monkeypatch, keys, argument, work):
    """``work()``'s launches of the kernels ``keys`` as (key, the launch's keyword ``argument``), in order."""
    seen = []
    launch = wp.launch

    def spy(kernel, *args, **kwargs):
        key = getattr(kernel, "key", "")
        if key in keys:
            seen.append((key, kwargs.get(argument)))
        return launch(kernel, *args, **kwargs)

    monkeypatch.setattr(wp, "launch", spy)
    try:
        return seen, work()
    finally:
        monkeypatch.setattr(wp, "launch", launch)


def _random_commands(task, steps, seed):
    """Two worlds' commands drawn uniformly within the controls' limits, ``(2, steps, nu)``."""
    lo = np.array([c.lower for c in task.robot.controls])
    hi = np.array([c.upper for c in task.robot.controls])
    return np.random.default_rng(seed).uniform(lo, hi, size=(2, steps, len(lo)))


@pytest.mark.parametrize("mimics", [True, False])
def test_the_contact_and_joint_application_is_newtons(mimics):
    # the fused application against Newton's apply_body_deltas launched once on the weighted contact deltas plus
    # the joints' and the mimics' (none without mimics). Static bodies keep their state; all inputs cleared. On
    # the CPU the bits agree.
    rng = np.random.default_rng(3)
    n = 64
    quat = rng.normal(size=(n, 4))
    q = np.concatenate([rng.uniform(-1, 1, (n, 3)), quat / np.linalg.norm(quat, axis=1, keepdims=True)], axis=1)
    qd = rng.normal(scale=0.5, size=(n, 6))
    com = rng.uniform(-0.05, 0.05, (n, 3))
    a = rng.normal(size=(n, 3, 3))
    inertia = np.einsum("nij,nkj->nik", a, a) + 0.1 * np.eye(3)
    inv_m = rng.uniform(0.5, 5.0, n)
    inv_m[::7] = 0.0  # static bodies
    dc, dj, dm = (rng.normal(scale=0.02, size=(n, 6)) for _ in range(3))
    if not mimics:
        dm[:] = 0.0
    counts = rng.integers(0, 4, n).astype(float)  # 0: no contact moved the body
    f32 = dict(dtype=np.float32)
    args = [wp.array(q.astype(**f32), dtype=wp.transform), wp.array(qd.astype(**f32), dtype=wp.spatial_vector),
            wp.array(com.astype(**f32), dtype=wp.vec3), wp.array(inertia.astype(**f32), dtype=wp.mat33),
            wp.array(inv_m.astype(**f32)), wp.array(np.linalg.inv(inertia).astype(**f32), dtype=wp.mat33)]
    deltas = [wp.array(d.astype(**f32), dtype=wp.spatial_vector) for d in (dc, dj, dm)]
    weights = wp.array(counts.astype(**f32))
    q_out, qd_out = wp.zeros(n, dtype=wp.transform), wp.zeros(n, dtype=wp.spatial_vector)
    wp.launch(apply_contact_and_joint_deltas_and_clear, dim=n,
              inputs=[*args, deltas[0], weights, deltas[1], deltas[2] if mimics else None, 0.01],
              outputs=[q_out, qd_out])
    joints = dj.astype(**f32) + dm.astype(**f32)
    # the weight as the kernel forms it: 1 / count where a contact moved the body
    weight = np.where(counts > 0, 1.0 / np.maximum(counts, 1.0), 1.0).astype(np.float32)
    inputs = [*args, wp.array(dc.astype(**f32) * weight[:, None] + joints, dtype=wp.spatial_vector), None, 0.01]
    q2, qd2 = wp.zeros_like(q_out), wp.zeros_like(qd_out)
    wp.launch(apply_body_deltas, dim=n, inputs=inputs, outputs=[q2, qd2])
    assert np.abs(q2.numpy() - q).max() > 1e-3  # the deltas moved the dynamic bodies
    np.testing.assert_array_equal(q_out.numpy(), q2.numpy())
    np.testing.assert_array_equal(qd_out.numpy(), qd2.numpy())
    np.testing.assert_array_equal(q_out.numpy()[::7], q[::7].astype(np.float32))
    for cleared in (*deltas[:3 if mimics else 2], weights):
        assert not cleared.numpy().any()


def test_push_box_stays_near_newtons_order_and_departs_from_it():
    # a Jacobi step between the blocks is another solver: the pushed box ends within millimetres of Newton's
    # Gauss-Seidel order (0.9 cm after 30 steps on the CPU, against a 0.57 m push), but not on it
    task = _with(load_task("push_box"), collide="substep")
    commands = _push_commands(task)
    serial = _poses(task, commands)
    jacobi = _poses(_with(task, jacobi=True), commands)
    assert np.abs(serial[-1] - serial[0]).max() > 0.3
    assert np.isfinite(jacobi).all()
    difference = np.abs(jacobi - serial).max()
    assert 1e-4 < difference < 0.03, difference


def test_a_tasks_block_size_reaches_its_solver_and_a_bad_one_names_the_field(tmp_path):
    pick = load_task("pick")
    assert Simulator(pick, 1, device="cpu").solver.block_dim == 160
    assert Simulator(load_task("push_box"), 1, device="cpu").solver.block_dim == XPBDConfig().block_dim  # default
    sim = Simulator(pick, 1, device="cpu")
    sim.reset()
    sim.launch_steps(0)
    assert sim.solver._block is None  # a CPU launches with Warp's default
    source = (TASKS_DIR / "pick.yaml").read_text()
    assert "    block_dim: 160" in source
    for bad, why in (("100", "multiple of 32"), ("2048", "multiple of 32"), ("true", "must be an integer")):
        path = tmp_path / "pick.yaml"
        path.write_text(source.replace("    block_dim: 160", f"    block_dim: {bad}"))
        with pytest.raises(ConfigError, match=rf"pick.yaml.*simulation.xpbd.block_dim.*{why}"):
            load_task(path)
    newtons = source.replace("    jacobi: true", "    jacobi: false\n    fused: false")
    path.write_text(newtons)
    with pytest.raises(ConfigError, match=r"simulation.xpbd.block_dim.*needs fused true"):
        load_task(path)
    for key, value in (("block_dim", "64"), ("lean_solves", "false"), ("listed_mimics", "false")):
        options = source.replace("joint_linear_relaxation: 1.0}", f"joint_linear_relaxation: 1.0, {key}: {value}}}")
        path.write_text(options)
        with pytest.raises(ConfigError,
                           match=rf"solver_options.{key}.*set by the simulator from simulation.xpbd.{key}"):
            Simulator(load_task(path), 1, device="cpu")


def test_a_bad_block_size_names_the_argument():
    model = Simulator(load_task("push_box"), 1, device="cpu").model
    for bad in (48, 0, 2048, True, 64.0):
        with pytest.raises(ValueError, match=r"FusedXPBD.block_dim.*multiple of 32"):
            FusedXPBD(model, block_dim=bad)


@pytest.mark.parametrize("name", ["pick", "push_box"])
def test_an_iteration_applies_its_deltas_once(name):
    # one application per solver iteration instead of two, so one node fewer per iteration, whatever the count
    # of iterations: pick's 12, push_box's 3 (the in-place application needs no copy at the end)
    task = _with(load_task(name), collide="substep")
    counts = {}
    for jacobi in (False, True):
        sim = Simulator(_with(task, jacobi=jacobi), 2, device="cpu")
        assert sim.solver.jacobi == jacobi
        sim.reset()
        sim.launch_steps(0)
        counts[jacobi] = count_launches(lambda: sim.launch_steps(0))
    iterations = sim.solver.iterations * sim.substeps  # the rollouts' own counts
    assert counts[True]["apply_contact_and_joint_deltas_and_clear"] == iterations
    assert "apply_body_deltas_and_clear" not in counts[True]
    assert counts[False]["apply_body_deltas_and_clear"] == 2 * iterations
    # the joint and mimic solves in their lean builds (tests/test_fused_xpbd.py)
    solves = ("solve_body_contact_positions", "solve_lean_body_joints") + (
        ("solve_lean_listed_mimics",) if name == "pick" else ())
    for solve in solves:
        assert counts[True][solve] == counts[False][solve] == iterations
    assert counts[True]["copy"] <= counts[False]["copy"]
    assert sum(counts[False].values()) - sum(counts[True].values()) >= iterations


def test_the_no_mimics_what_if_leaves_out_the_mimic_solve_only_while_entered():
    task = load_task("pick")
    counts = {}
    for skip in (False, True, False):
        with switches({"no_mimics": skip}):
            sim = Simulator(task, 2, device="cpu")
            sim.reset()
            counts.setdefault(skip, []).append(count_launches(lambda: sim.launch_steps(0)))
    iterations = sim.solver.iterations * sim.substeps  # the rollouts' own counts
    assert [c["solve_lean_listed_mimics"] for c in counts[False]] == [iterations, iterations]
    assert counts[True][0]["solve_lean_listed_mimics"] == 0
    assert counts[True][0]["solve_lean_body_joints"] == iterations
    with pytest.raises(SystemExit, match="no_mimics=0: write true or false"):
        with switches({"no_mimics": 0}):
            pass


def test_the_fast_math_what_if_sets_the_lean_modules_option_only_while_entered():
    from wmppi.kernels import xpbd_lean

    seen = []
    for fast in (False, True, False):
        with switches({"fast_math": fast}):
            seen.append(wp.get_module_options(module=xpbd_lean)["fast_math"])
    assert seen == [False, True, False]
    assert wp.get_module_options(module=xpbd_lean)["fast_math"] is False
    with pytest.raises(SystemExit, match="fast_math='yes': write true or false"):
        with switches({"fast_math": "yes"}):
            pass


def test_the_world_keeps_newtons_order():
    task = _with(load_task("push_box"), jacobi=True)
    assert Simulator(task, 1, device="cpu").solver.jacobi  # the rollouts
    assert not SimulatedWorld(task, device="cpu", capture=False).sim.solver.jacobi  # the plant
    assert SimulatedWorld(task, device="cpu", capture=False, model_physics=True).sim.solver.jacobi
    pick = load_task("pick")  # ships the mode: its planner's rollouts run it, its world does not
    assert pick.simulation.xpbd.jacobi and Planner(pick, samples=8, capture=False).sim.solver.jacobi
    assert not SimulatedWorld(pick, device="cpu", capture=False).sim.solver.jacobi


def test_rollout_iterations_set_the_model_not_the_world():
    pick = _with(load_task("pick"), rollout_iterations=5)
    assert pick.simulation.solver_options["iterations"] == 12 and pick.simulation.xpbd.jacobi
    assert Planner(pick, samples=8, capture=False).sim.solver.iterations == 5  # the rollouts
    assert SimulatedWorld(pick, device="cpu", capture=False).sim.solver.iterations == 12  # the plant
    assert SimulatedWorld(pick, device="cpu", capture=False, model_physics=True).sim.solver.iterations == 5
    unset = _with(load_task("pick"), rollout_iterations=None)
    assert Planner(unset, samples=8, capture=False).sim.solver.iterations == 12  # unset: solver_options
    # a gradient refiner tapes its own solver from the same config: the model's XPBD iterations stay out of it
    push = _with(load_task("push_box"), rollout_iterations=2)
    planner = Planner(push, samples=8, capture=False, refine={"steps": 1})
    assert planner.sim.solver.iterations == 2 and type(planner.refiner.sim.solver).__name__ != "FusedXPBD"


def test_rollout_substeps_set_the_model_not_the_world():
    pick = _with(load_task("pick"), rollout_substeps=2)
    assert pick.simulation.substeps == 4
    assert Planner(pick, samples=8, capture=False).sim.substeps == 2  # the rollouts
    assert SimulatedWorld(pick, device="cpu", capture=False).sim.substeps == 4  # the plant
    assert SimulatedWorld(pick, device="cpu", capture=False, model_physics=True).sim.substeps == 2
    unset = _with(load_task("pick"), rollout_substeps=None)
    assert Planner(unset, samples=8, capture=False).sim.substeps == 4  # unset: substeps
    planner = Planner(_with(load_task("push_box"), rollout_substeps=1), samples=8, capture=False,
                      refine={"steps": 1})
    assert planner.sim.substeps == 1 and planner.refiner.sim.substeps == 4  # the tape keeps its own substeps


def test_a_rollout_of_fewer_substeps_steps_with_the_longer_substep():
    # two substeps of dt / 2 where the world takes four of dt / 4: the same control period, the model's own steps
    pick = _with(load_task("pick"), rollout_substeps=2)
    rollouts, coarse = SimulatedWorld(pick, device="cpu", capture=False, model_physics=True), \
        SimulatedWorld(_with(pick, substeps=2, rollout_substeps=None), device="cpu", capture=False,
                       model_physics=True)
    fine = SimulatedWorld(_with(pick, rollout_substeps=None), device="cpu", capture=False, model_physics=True)
    plant, plant_unset = (SimulatedWorld(t, device="cpu", capture=False)
                          for t in (pick, _with(pick, rollout_substeps=None)))
    for world in (rollouts, coarse, fine, plant, plant_unset):
        world.advance()
    np.testing.assert_array_equal(rollouts.observe().joint_q, coarse.observe().joint_q)
    assert np.abs(rollouts.observe().joint_q - fine.observe().joint_q).max() > 0.0  # 2 substeps are not 4
    np.testing.assert_array_equal(plant.observe().joint_q, plant_unset.observe().joint_q)  # the plant ignores it


def test_bad_jacobi_settings_name_the_field():
    task = load_task("push_box")
    with pytest.raises(ConfigError, match=r"simulation.xpbd'.*solver 'xpbd' only, got solver 'semi_implicit'"):
        _with(task, solver="semi_implicit", jacobi=True).simulation.validate("push_box.yaml", "simulation")
    with pytest.raises(ConfigError, match=r"simulation.xpbd.jacobi.*fused False"):
        _with(task, fused=False, jacobi=True).simulation.validate("push_box.yaml", "simulation")
    with pytest.raises(ConfigError, match=r"simulation.xpbd.jacobi': must be true or false"):
        _with(task, jacobi="yes").simulation.validate("push_box.yaml", "simulation")
    with pytest.raises(ConfigError, match=r"'simulation.solver_options.jacobi'"):
        Simulator(_with(task, solver_options={"iterations": 3, "jacobi": True}), 1, device="cpu")


def test_a_free_body_on_the_ground_steps_as_in_newtons_order():
    # its only joint is the free joint, which adds no delta: the two orders are the same arithmetic
    builder = newton.ModelBuilder()
    body = builder.add_body(xform=wp.transform((0.0, 0.0, 0.09), wp.quat_identity()))
    builder.add_shape_sphere(body, radius=0.1)
    builder.add_ground_plane()
    model = builder.finalize(device="cpu")
    poses = []
    for jacobi in (False, True):
        solver = FusedXPBD(model, iterations=2, jacobi=jacobi)
        assert (solver._joint_deltas is not None) == jacobi
        a, b = model.state(), model.state()
        pipeline = newton.CollisionPipeline(model)
        contacts = pipeline.contacts()
        for _ in range(10):
            pipeline.collide(a, contacts)
            solver.step(a, b, model.control(), contacts, 0.01)
            a, b = b, a
        poses.append(a.body_q.numpy())
    assert poses[0][0, 2] > 0.09  # the contact pushed the sphere out of the ground
    np.testing.assert_array_equal(poses[1], poses[0])


@pytest.mark.skipif(not wp.is_cuda_available(), reason="the solves' streams are CUDA streams")
@pytest.mark.parametrize("collision", ["serial", "concurrent"])
def test_the_three_solves_run_as_branches_on_cuda(monkeypatch, collision):
    # pick, the mimics and the contacts included: the solves on their streams, eagerly and replayed from a
    # captured graph, against the same solver on one stream; with the collision on its branch too
    task = _with(load_task("pick"), jacobi=True, concurrent_collision=collision == "concurrent")
    commands = _random_commands(task, 8, seed=0)
    serial = _poses(task, commands, device="cuda:0", streams=False)
    streams, branched = _launch_arguments(monkeypatch, ("solve_lean_body_joints", "solve_lean_listed_mimics"),
                                          "stream", lambda: _poses(task, commands, device="cuda:0"))
    default = wp.get_stream("cuda:0")
    joint_streams = {id(s) for key, s in streams if key == "solve_lean_body_joints"}
    mimic_streams = {id(s) for key, s in streams if key == "solve_lean_listed_mimics"}
    assert streams and all(s is not None and s != default for _, s in streams)
    assert len(joint_streams) == len(mimic_streams) == 1 and joint_streams != mimic_streams
    assert np.abs(serial[-1] - serial[0]).max() > 0.01
    np.testing.assert_allclose(branched, serial, rtol=0, atol=1e-4)
    sim = _replayed(task, commands)
    np.testing.assert_allclose(sim.state.body_q.numpy(), serial[-1], rtol=0, atol=1e-4)


@pytest.mark.skipif(not wp.is_cuda_available(), reason="the solves' streams are CUDA streams")
def test_the_serial_mimics_what_if_runs_the_mimic_solve_on_the_joint_branch_on_cuda(monkeypatch):
    task = _with(load_task("pick"), jacobi=True)
    commands = _random_commands(task, 8, seed=0)
    serial = _poses(task, commands, device="cuda:0", streams=False)
    with switches({"serial_mimics": True}):
        streams, joined = _launch_arguments(monkeypatch, ("solve_lean_body_joints", "solve_lean_listed_mimics"),
                                            "stream", lambda: _poses(task, commands, device="cuda:0"))
    assert {key for key, _ in streams} == {"solve_lean_body_joints", "solve_lean_listed_mimics"}
    assert len({id(s) for _, s in streams}) == 1 and streams[0][1] != wp.get_stream("cuda:0")
    np.testing.assert_allclose(joined, serial, rtol=0, atol=1e-4)
    assert FusedXPBD.__init__.__name__ == "__init__"  # the what-if left


@pytest.mark.skipif(not wp.is_cuda_available(), reason="threads per block matter on a CUDA device")
@pytest.mark.parametrize("block", [64, 160])
def test_the_block_size_leaves_the_states_on_cuda(monkeypatch, block):
    # pick in the Jacobi mode with the summed application, its iteration's launches in blocks of 64 threads or
    # of its task's 160 (simulation.xpbd.block_dim), against Warp's 256: the same states up to the order of the
    # contact solve's atomic additions
    task = _with(load_task("pick"), jacobi=True)
    assert task.simulation.xpbd.block_dim == 160
    commands = _random_commands(task, 8, seed=1)
    default = _poses(_with(task, block_dim=None), commands, device="cuda:0")
    blocks, small = _launch_arguments(monkeypatch,
                                      ("solve_lean_body_joints", "apply_contact_and_joint_deltas_and_clear"),
                                      "block_dim", lambda: _poses(_with(task, block_dim=block), commands,
                                                                  device="cuda:0"))
    assert blocks and {b for _, b in blocks} == {block}
    assert np.abs(default[-1] - default[0]).max() > 0.01
    np.testing.assert_allclose(small, default, rtol=0, atol=1e-4)
