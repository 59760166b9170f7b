"""The XPBD options are per solver: two planners or simulators of differently configured tasks in one process."""

import sys
from pathlib import Path

import numpy as np
import warp as wp

from wmppi.fused_xpbd import FusedXPBD
from wmppi.planner import Planner
from wmppi.simulation_config import XPBDConfig
from wmppi.simulator import Simulator
from wmppi.task import load_task

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from profile_iteration import count_launches  # noqa: E402
from test_fused_xpbd import _pick_commands, _with  # noqa: E402


def _step(sim, controls, step):
    sim.apply_controls(controls, step)
    sim.launch_steps(step)
    return sim.state.body_q.numpy().copy()


def test_two_simulators_keep_their_own_options_and_states():
    # pick twice in one process: Newton's kernels launched Newton's way in one, the lean listed solves with 160
    # threads a block in the other, stepped in turns. Each launches its own kernels, and each ends where it ends
    # alone (the lean and listed solves are Newton's arithmetic: the same bits on the CPU)
    task = _with(load_task("pick"), jacobi=False)
    newtons = _with(task, lean_solves=False, listed_mimics=False, block_dim=64, concurrent_collision=False)
    lean = _with(task, block_dim=160)
    a, b = Simulator(newtons, 2, device="cpu"), Simulator(lean, 2, device="cpu")
    assert (a.solver.lean_solves, a.solver.listed_mimics, a.solver.block_dim) == (False, False, 64)
    assert (b.solver.lean_solves, b.solver.listed_mimics, b.solver.block_dim) == (True, True, 160)
    assert not a.concurrent_collision and b.concurrent_collision
    commands = _pick_commands(task)
    controls = wp.array(commands.astype(np.float32), dtype=float, device="cpu")
    a.reset()
    b.reset()
    interleaved = {"a": [], "b": []}
    counts = {}
    for step in range(commands.shape[1]):
        if step == 0:
            counts["a"] = count_launches(lambda: _step(a, controls, step))
            counts["b"] = count_launches(lambda: _step(b, controls, step))
            a.reset()
            b.reset()
        interleaved["a"].append(_step(a, controls, step))
        interleaved["b"].append(_step(b, controls, step))
    assert counts["a"]["solve_body_joints"] > 0 and counts["a"]["solve_joint_mimics"] > 0
    assert "solve_lean_body_joints" not in counts["a"] and "solve_lean_listed_mimics" not in counts["a"]
    assert counts["b"]["solve_lean_body_joints"] > 0 and counts["b"]["solve_lean_listed_mimics"] > 0
    assert "solve_body_joints" not in counts["b"] and "solve_joint_mimics" not in counts["b"]
    alone = Simulator(lean, 2, device="cpu")
    alone.reset()
    by_itself = [_step(alone, controls, step) for step in range(commands.shape[1])]
    assert np.abs(by_itself[-1] - by_itself[0]).max() > 0.01  # the commands moved the arm
    np.testing.assert_array_equal(np.array(interleaved["b"]), np.array(by_itself))
    np.testing.assert_array_equal(np.array(interleaved["a"]), np.array(by_itself))


def test_two_planners_keep_their_own_solver_order_and_iterations():
    pick = load_task("pick")  # the rollouts: the Jacobi mode, 20 iterations, 160 threads a block
    other = _with(pick, jacobi=False, rollout_iterations=7, block_dim=None, lean_solves=False)
    first, second = Planner(pick, samples=8, capture=False), Planner(other, samples=8, capture=False)
    s1, s2 = first.sim.solver, second.sim.solver
    assert (s1.jacobi, s1.iterations, s1.block_dim, s1.lean_solves) == (True, 20, 160, True)
    assert (s2.jacobi, s2.iterations, s2.block_dim, s2.lean_solves) == (False, 7, None, False)
    counts = [count_launches(lambda p=p: p.sim.launch_steps(0)) for p in (first, second)]
    assert counts[0]["apply_contact_and_joint_deltas_and_clear"] > 0 and "apply_body_deltas_and_clear" not in counts[0]
    assert counts[1]["apply_body_deltas_and_clear"] > 0 and "apply_contact_and_joint_deltas_and_clear" not in counts[1]
    assert counts[1]["solve_body_joints"] == 7 * second.sim.substeps


def test_the_solver_takes_the_configs_defaults():
    # one default, in XPBDConfig: FusedXPBD's keyword arguments are the same values
    defaults = XPBDConfig()
    model = Simulator(load_task("push_box"), 1, device="cpu").model
    solver = FusedXPBD(model)
    assert (solver.jacobi, solver.block_dim, solver.lean_solves, solver.listed_mimics) == (
        defaults.jacobi, defaults.block_dim, defaults.lean_solves, defaults.listed_mimics)
    for name in ("concurrent_mimics", "summed_jacobi", "folded_jacobi", "world_blocks"):
        assert not hasattr(FusedXPBD, name)
    assert not hasattr(Simulator, "concurrent_collision")
