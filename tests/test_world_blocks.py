"""FusedXPBD.world_blocks: all the summed Jacobi iterations of a substep in one launch, a block of threads a world."""

import sys
from pathlib import Path
from types import SimpleNamespace

import newton
import numpy as np
import pytest
import warp as wp

from wmppi.fused_xpbd import FusedXPBD
from wmppi.kernels import xpbd_world_blocks
from wmppi.simulator import Simulator
from wmppi.world_blocks import WorldBlockIterations, world_layout_problem

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
from profile_iteration import count_launches  # noqa: E402
from test_folded_jacobi import _both as _both_ways  # noqa: E402
from test_folded_jacobi import _jacobi  # noqa: E402
from test_fused_xpbd import _replayed, _with  # noqa: E402
from test_jacobi_xpbd import _random_commands  # noqa: E402

CUDA = pytest.mark.skipif(not wp.is_cuda_available(), reason="needs a CUDA device")


def _both(monkeypatch, task, commands, device="cpu"):
    """Poses and contact forces after each step, in separate launches and a block a world."""
    return _both_ways(monkeypatch, task, commands, device=device, switch="world_blocks")


@pytest.mark.parametrize("name,iterations,weighted", [("pick", None, True), ("pick", 3, True), ("pick", None, False),
                                                      ("push_box", 2, True), ("push_sphere", None, True)])
def test_the_world_blocks_give_the_summed_application_bit_for_bit(monkeypatch, name, iterations, weighted):
    # pick's joints, mimics, contacts and observed contact forces, at its rollouts' iterations and at 3, and with the
    # contact deltas unweighted by their counts (no count buffer)
    task = _jacobi(name, iterations)
    if not weighted:
        task = _with(task, solver_options={**task.simulation.solver_options, "rigid_contact_con_weighting": False})
    commands = _random_commands(task, 5, seed=3)
    (poses, forces), (block_poses, block_forces) = _both(monkeypatch, task, commands)
    assert np.abs(poses[-1] - poses[0]).max() > 0.01  # the commands moved something
    assert np.abs(forces).max() > 0.1  # and there were contacts
    np.testing.assert_array_equal(block_poses, poses)
    np.testing.assert_array_equal(block_forces, forces)


def _recording_block_launches(monkeypatch):
    """Each launch of the world-block module's kernels as launched: the kernel's name, its block_dim, and for
    world_block_iterations its worlds' row counts (None while a graph is captured: nothing can be read back)."""
    launch, seen = wp.launch, []
    counts_at = [a.label for a in xpbd_world_blocks.world_block_iterations.adj.args].index("world_counts")

    def recording(kernel, *args, **kwargs):
        counts = None
        if kernel is xpbd_world_blocks.world_block_iterations and not wp.get_device(kwargs["device"]).is_capturing:
            counts = kwargs["inputs"][counts_at].numpy().copy()
        if kernel in (xpbd_world_blocks.world_block_iterations, xpbd_world_blocks.group_contacts_by_world):
            seen.append((kernel.key, kwargs.get("block_dim"), counts))
        return launch(kernel, *args, **kwargs)

    monkeypatch.setattr(wp, "launch", recording)
    return seen


@CUDA
def test_the_world_blocks_give_the_summed_application_on_cuda(monkeypatch):
    # on a GPU a block of 32 threads a world (eleven worlds: eleven blocks), the atomic additions' order
    # varying: to float rounding; captured and replayed too
    task = _jacobi("pick")
    commands = np.concatenate([_random_commands(task, 5, seed=s) for s in range(3, 9)])[:11]
    launches = _recording_block_launches(monkeypatch)
    (poses, forces), (block_poses, block_forces) = _both(monkeypatch, task, commands, device="cuda:0")
    np.testing.assert_allclose(block_poses, poses, rtol=0, atol=2e-4)
    np.testing.assert_allclose(block_forces, forces, rtol=1e-3, atol=1e-2)
    separate = _replayed(task, commands).state.body_q.numpy()
    monkeypatch.setattr(FusedXPBD, "world_blocks", True)
    eager = len(launches)
    replayed = _replayed(task, commands).state.body_q.numpy()  # its first step is captured
    np.testing.assert_allclose(replayed, separate, rtol=0, atol=2e-4)
    # both kernels in blocks of 32 threads (one build of their module), eagerly and captured
    assert len(launches) > eager > 0 and {block_dim for _, block_dim, _ in launches} == {xpbd_world_blocks.LANES}
    assert {name for name, _, _ in launches} == {"world_block_iterations", "group_contacts_by_world"}


def _rows_per_world(sim):
    """The contact rows of each world in the simulator's last collision."""
    c = sim.contacts
    rows = int(c.rigid_contact_count.numpy()[0])
    shape_world = sim.model.shape_world.numpy()
    worlds = np.maximum(shape_world[c.rigid_contact_shape0.numpy()[:rows]],
                        shape_world[c.rigid_contact_shape1.numpy()[:rows]])
    return np.bincount(worlds[worlds >= 0], minlength=sim.model.world_count)


def test_a_world_with_more_rows_than_its_list_reads_every_row(monkeypatch):
    # lists of 3 slots: pick's worlds, with more contact rows than that, solve every row of their world from the
    # whole buffer; the same poses and forces bit for bit
    import wmppi.world_blocks as world_blocks

    monkeypatch.setattr(world_blocks, "list_capacity", lambda rows, worlds: 3)
    task = _jacobi("pick")
    commands = np.concatenate([_random_commands(task, 5, seed=s) for s in (3, 4)])  # four worlds
    launches = _recording_block_launches(monkeypatch)
    (poses, forces), (block_poses, block_forces) = _both(monkeypatch, task, commands)
    counts = np.concatenate([c for name, _, c in launches if name == "world_block_iterations"])
    assert (counts > 3).all()  # every world overflowed its list (pick's cube on the table: 4 rows)
    assert {block_dim for _, block_dim, _ in launches} == {None}  # on a CPU, a thread a world
    np.testing.assert_array_equal(block_poses, poses)
    np.testing.assert_array_equal(block_forces, forces)


def test_a_substep_is_two_launches(monkeypatch):
    task = _with(_jacobi("pick"), collide="substep")
    counts = {}
    for blocks in (False, True):
        monkeypatch.setattr(FusedXPBD, "world_blocks", blocks)
        sim = Simulator(task, 2, device="cpu")
        sim.reset()
        sim.launch_steps(0)
        counts[blocks] = count_launches(lambda: sim.launch_steps(0))
    iterations, substeps = sim.solver.iterations, sim.substeps  # the rollouts' own counts
    assert counts[True]["world_block_iterations"] == substeps
    assert counts[True]["group_contacts_by_world"] == substeps
    for separate in ("apply_contact_and_joint_deltas_and_clear", "solve_lean_body_joints", "solve_lean_listed_mimics",
                     "solve_body_contact_positions", "accumulate_weighted_contact_impulse_and_clear"):
        assert counts[False][separate] > 0
        assert separate not in counts[True]
    assert "solve_joint_mimics" not in counts[True]
    assert sum(counts[False].values()) - sum(counts[True].values()) >= (4 * iterations - 2) * substeps


@pytest.mark.parametrize("iterations", [None, 2])
def test_the_buffers_are_zero_between_steps(monkeypatch, iterations):
    # the deltas, counts, per-iteration impulses and the worlds' row counts: the next substep adds to them unread
    monkeypatch.setattr(FusedXPBD, "world_blocks", True)
    task = _jacobi("pick", iterations)
    sim = Simulator(task, 2, device="cpu")
    sim.reset()
    controls = wp.array(_random_commands(task, 3, seed=1).astype(np.float32), dtype=float)
    for step in range(3):
        sim.apply_controls(controls, step)
        sim.launch_steps(step)
    blocks = sim.solver._blocks
    assert isinstance(blocks, WorldBlockIterations)
    assert np.abs(sim.observables.contact_f.numpy()).max() > 0.1  # the last substep had contacts to clear
    assert _rows_per_world(sim).min() > 0  # and each world had rows listed
    d = blocks.deltas
    for a in (d.contact_deltas, d.counts, d.joint_deltas, d.mimic_deltas, blocks._impulses, blocks.world_counts):
        assert not a.numpy().any()


@pytest.mark.parametrize("summed,folded,deterministic,match", [
    (False, False, False, "world_blocks needs FusedXPBD.summed_jacobi"),
    (True, True, False, "world_blocks and FusedXPBD.folded_jacobi are both set"),
    (True, False, True, "world_blocks does not run in Warp's deterministic mode"),
])
def test_the_switch_refuses_what_it_cannot_run(monkeypatch, summed, folded, deterministic, match):
    monkeypatch.setattr(FusedXPBD, "world_blocks", True)
    monkeypatch.setattr(FusedXPBD, "summed_jacobi", summed)
    monkeypatch.setattr(FusedXPBD, "folded_jacobi", folded)
    if deterministic:  # the solvers built now take it as their module option
        monkeypatch.setattr(wp.config, "deterministic", wp.DeterministicMode.RUN_TO_RUN)
    sim = Simulator(_jacobi("push_box"), 1, device="cpu")
    sim.reset()
    with pytest.raises(ValueError, match=match):
        sim.launch_steps(0)


def test_the_first_world_block_step_reads_nothing_back(monkeypatch):
    # a step may be captured into a graph (where a read back fails): the layout is read when the solver is built
    monkeypatch.setattr(FusedXPBD, "world_blocks", True)
    sim = Simulator(_jacobi("pick"), 2, device="cpu")
    sim.reset()
    assert sim.solver._blocks is None  # not built yet: the next step builds it

    def refused(self, *args, **kwargs):
        raise AssertionError("read back from the device in a step")

    monkeypatch.setattr(wp.array, "numpy", refused)
    sim.launch_steps(0)
    monkeypatch.undo()
    assert isinstance(sim.solver._blocks, WorldBlockIterations)


def test_a_global_body_has_no_world_block():
    builder = newton.ModelBuilder()
    builder.begin_world()
    body = builder.add_body()
    builder.add_shape_box(body, hx=0.1, hy=0.1, hz=0.1)
    builder.end_world()
    shared = builder.add_body()  # outside every world: all of them touch it
    builder.add_shape_sphere(shared, radius=0.1)
    model = builder.finalize(device="cpu")
    assert world_layout_problem(model) == "1 body(s) are global (world -1)"
    with pytest.raises(ValueError, match=r"FusedXPBD.world_blocks: 1 body\(s\) are global"):
        WorldBlockIterations(FusedXPBD(model, jacobi=True))
    with pytest.raises(ValueError, match="does not step in its fused Jacobi mode"):
        WorldBlockIterations(FusedXPBD(model))  # Newton's order: its layout was never read
    sim = Simulator(_jacobi("pick"), 3, device="cpu")
    assert world_layout_problem(sim.model) is None  # a replicated task's rollouts


def test_the_world_block_kernel_has_no_adjoint_and_a_recorded_rollout_never_launches_it(monkeypatch):
    monkeypatch.setattr(FusedXPBD, "world_blocks", True)
    sim = Simulator(_jacobi("pick"), 1, device="cpu", requires_grad=True)
    WorldBlockIterations(sim.solver)  # Newton's module options applied: the adjoint stays off
    assert wp.get_module_options(module=xpbd_world_blocks)["enable_backward"] is False
    sim.enable_recording(1)
    sim.reset()
    counts = count_launches(lambda: sim.launch_steps(0))
    assert "world_block_iterations" not in counts
    assert counts["solve_body_joints"] > 0  # it stepped, in Newton's kernels
    assert sim.step_solvers[0]._blocks is None


class _Array:
    def __init__(self, values):
        self.values = np.asarray(values, dtype=np.int32)

    def numpy(self):
        return self.values


def _layout(**changes):
    """Two worlds of two bodies, a joint and a shape each, a global ground shape; ``changes`` replaces arrays."""
    fields = dict(body_world=[0, 0, 1, 1], joint_world=[0, 1], joint_parent=[-1, -1], joint_child=[1, 3],
                  shape_world=[-1, 0, 1], shape_body=[-1, 0, 2])
    fields.update(changes)
    model = SimpleNamespace(world_count=2, **{k: _Array(v) for k, v in fields.items()})
    model.body_count, model.joint_count, model.shape_count = (len(fields[k]) for k in ("body_world", "joint_world",
                                                                                      "shape_world"))
    return model


@pytest.mark.parametrize("changes,problem", [
    ({}, None),
    ({"joint_world": [0, -1]}, "1 joint(s) are global (world -1)"),
    ({"body_world": [0, 1, 0, 1]}, "the body worlds are not contiguous (world indices decrease)"),
    ({"joint_parent": [2, -1]}, "a joint's parent body is in another world"),
    ({"joint_child": [1, 0]}, "a joint's child body is in another world"),
    ({"shape_world": [-1, -1, 1]}, "a shape is not in its body's world"),
])
def test_the_layout_check_names_what_a_block_a_world_cannot_run(changes, problem):
    assert world_layout_problem(_layout(**changes)) == problem
