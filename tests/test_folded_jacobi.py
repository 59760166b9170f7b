"""FusedXPBD.folded_jacobi: the summed Jacobi iterations as one launch each, the application folded in."""

import sys
from pathlib import Path

import newton
import numpy as np
import pytest
import warp as wp

from wmppi.folded_jacobi import FoldedIterations
from wmppi.fused_xpbd import FusedXPBD
from wmppi.kernels import xpbd_folded, xpbd_folded_solves
from wmppi.simulator import Simulator
from wmppi.task import load_task

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))
from profile_iteration import count_launches  # noqa: E402
from test_fused_xpbd import _replayed, _rollout, _with  # noqa: E402
from test_jacobi_xpbd import _random_commands  # noqa: E402

CUDA = pytest.mark.skipif(not wp.is_cuda_available(), reason="needs a CUDA device")


def _jacobi(name, iterations=None):
    task = _with(load_task(name), jacobi_xpbd=True)
    return task if iterations is None else _with(task, rollout_iterations=iterations)


def _both(monkeypatch, task, commands, device="cpu", switch="folded_jacobi"):
    """Poses and contact forces after each step, with the FusedXPBD ``switch`` off (the separate launches) and on."""
    monkeypatch.setattr(FusedXPBD, switch, False)
    off = _rollout(task, True, commands, worlds=commands.shape[0], device=device)
    monkeypatch.setattr(FusedXPBD, switch, True)
    on = _rollout(task, True, commands, worlds=commands.shape[0], device=device)
    monkeypatch.setattr(FusedXPBD, switch, False)
    return off, on


@pytest.mark.parametrize("name,iterations", [("pick", None), ("pick", 5), ("pick", 3), ("push_box", 1),
                                             ("push_sphere", None)])
def test_the_folded_iterations_give_the_summed_application_bit_for_bit(monkeypatch, name, iterations):
    # the same arithmetic in other launches: pick's joints, mimics, contacts and observed contact forces at its
    # rollouts' iterations, and the pose buffers' two parities and the slots' three phases at 1, 3 and 5
    task = _jacobi(name, iterations)
    commands = _random_commands(task, 5, seed=3)
    (poses, forces), (folded_poses, folded_forces) = _both(monkeypatch, task, commands)
    assert np.abs(poses[-1] - poses[0]).max() > 0.01  # the commands moved something
    assert np.abs(forces).max() > 0.1  # and there were contacts
    np.testing.assert_array_equal(folded_poses, poses)
    np.testing.assert_array_equal(folded_forces, forces)


@pytest.mark.parametrize("iterations", [None, 2])
def test_the_deltas_and_impulses_are_zero_between_steps(monkeypatch, iterations):
    # every slot is clear once a substep ends (the next one's first launch adds to slot 0 unread), and so are
    # the per-iteration impulses
    monkeypatch.setattr(FusedXPBD, "folded_jacobi", True)
    task = _jacobi("pick", iterations)
    sim = Simulator(task, 2, device="cpu")
    sim.reset()
    controls = wp.array(_random_commands(task, 3, seed=1).astype(np.float32), dtype=float)
    for step in range(3):
        sim.apply_controls(controls, step)
        sim.launch_steps(step)
    folder = sim.solver._folder
    assert folder is not None
    arrays = [a for s in folder.slots for a in (s.contact_deltas, s.counts, s.joint_deltas, s.mimic_deltas)]
    assert np.abs(sim.observables.contact_f.numpy()).max() > 0.1  # the last substep had contacts to clear
    for a in arrays + list(folder._impulses):
        assert not a.numpy().any()


def test_an_iteration_is_one_launch(monkeypatch):
    task = _with(_jacobi("pick"), collide="substep")
    counts = {}
    for folded in (False, True):
        monkeypatch.setattr(FusedXPBD, "folded_jacobi", folded)
        sim = Simulator(task, 2, device="cpu")
        sim.reset()
        sim.launch_steps(0)
        counts[folded] = count_launches(lambda: sim.launch_steps(0))
    iterations, substeps = sim.solver.iterations, sim.substeps  # the rollouts' own counts
    assert counts[True]["folded_jacobi_iteration"] == (iterations + 1) * substeps
    for unfolded in ("apply_contact_and_joint_deltas_and_clear", "solve_lean_body_joints", "solve_lean_listed_mimics",
                     "solve_body_contact_positions"):
        assert counts[False][unfolded] == iterations * substeps
        assert unfolded not in counts[True]
    assert "solve_joint_mimics" not in counts[True] and "solve_joint_mimics" not in counts[False]
    # the contact impulses are observed in the last substep: accumulated in the same launches once folded
    assert counts[False]["accumulate_weighted_contact_impulse_and_clear"] == iterations
    assert "accumulate_weighted_contact_impulse_and_clear" not in counts[True]
    assert sum(counts[False].values()) - sum(counts[True].values()) >= 3 * iterations * substeps


def test_folding_needs_the_summed_application(monkeypatch):
    monkeypatch.setattr(FusedXPBD, "folded_jacobi", True)
    monkeypatch.setattr(FusedXPBD, "summed_jacobi", False)
    sim = Simulator(_jacobi("push_box"), 1, device="cpu")
    sim.reset()
    with pytest.raises(ValueError, match="folded_jacobi needs FusedXPBD.summed_jacobi"):
        sim.launch_steps(0)


def test_newtons_order_ignores_the_fold(monkeypatch):
    # the switch belongs to the Jacobi mode: a world in Newton's order steps as before
    task = load_task("push_box")
    commands = _random_commands(task, 4, seed=0)
    (poses, _), (folded, _) = _both(monkeypatch, task, commands)
    np.testing.assert_array_equal(folded, poses)


def test_the_folded_kernels_take_newtons_module_options():
    # Newton's XPBD sets its kernels' module options (its deterministic mode) per solver; the folded copies
    # follow them, so a deterministic solver stays deterministic folded
    from newton._src.solvers.xpbd import kernels as newton_kernels

    solver = Simulator(_jacobi("pick"), 1, device="cpu").solver
    FoldedIterations(solver)
    options = solver._module_options
    assert options[xpbd_folded] == options[newton_kernels]
    assert "deterministic" in options[xpbd_folded]


def test_the_folded_kernel_has_no_adjoint_and_a_recorded_rollout_never_launches_it(monkeypatch):
    # its backward made the CUDA build last minutes; a differentiable state steps through Newton's kernels
    monkeypatch.setattr(FusedXPBD, "folded_jacobi", True)
    task = _jacobi("pick")
    sim = Simulator(task, 1, device="cpu", requires_grad=True)
    FoldedIterations(sim.solver)  # Newton's module options applied: the adjoint stays off
    assert wp.get_module_options(module=xpbd_folded)["enable_backward"] is False
    sim.enable_recording(1)
    sim.reset()
    counts = count_launches(lambda: sim.launch_steps(0))
    assert "folded_jacobi_iteration" not in counts
    assert counts["solve_body_joints"] > 0  # it stepped, in Newton's kernels
    assert sim.step_solvers[0]._folder is None


@pytest.mark.parametrize("key", ["folded_jacobi", "extra_application", "world_blocks"])
def test_the_benchmark_refuses_jacobi_switches_for_newtons_order(key):
    from bench_planner import check_switches

    check_switches({key: True}, "v", task=load_task("pick"))  # pick's rollouts run the Jacobi mode
    with pytest.raises(SystemExit, match=f"--variants v: {key} needs a task with simulation.jacobi_xpbd true"):
        check_switches({key: True}, "v", task=load_task("push_box"))


@pytest.mark.skipif(newton.__version__ != xpbd_folded_solves.NEWTON_VERSION,
                    reason=f"the vendored solves were written from Newton {xpbd_folded_solves.NEWTON_VERSION}")
def test_the_vendored_solves_are_newtons_but_for_the_listed_edits():
    import vendor_newton_xpbd

    assert vendor_newton_xpbd.check() == ""


def test_the_vendoring_stops_where_newton_changed(monkeypatch):
    import vendor_newton_xpbd

    spec = vendor_newton_xpbd.MASS
    broken = (*spec[:3], [("body_q[body]", "pose", 2)])  # Newton reads the pose once: "2" must not pass
    with pytest.raises(SystemExit, match="occurs 1 times, expected 2"):
        vendor_newton_xpbd.vendored(broken)


@CUDA
def test_the_folded_iterations_give_the_summed_application_on_cuda(monkeypatch):
    # on a GPU the atomic additions' order varies, so to float rounding; captured and replayed too
    task = _jacobi("pick")
    commands = _random_commands(task, 5, seed=3)
    (poses, forces), (folded_poses, folded_forces) = _both(monkeypatch, task, commands, device="cuda:0")
    np.testing.assert_allclose(folded_poses, poses, rtol=0, atol=2e-4)
    np.testing.assert_allclose(folded_forces, forces, rtol=1e-3, atol=1e-2)
    unfolded = _replayed(task, commands).state.body_q.numpy()
    monkeypatch.setattr(FusedXPBD, "folded_jacobi", True)
    replayed = _replayed(task, commands).state.body_q.numpy()
    np.testing.assert_allclose(replayed, unfolded, rtol=0, atol=2e-4)
