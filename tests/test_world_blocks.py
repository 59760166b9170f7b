"""FusedXPBD.world_blocks: all the summed Jacobi iterations of a substep in one launch, a block of threads a world."""

import sys
from pathlib import Path

import numpy as np
import pytest
import warp as wp

from wmppi.fused_xpbd import FusedXPBD
from wmppi.kernels import xpbd_world_blocks
from wmppi.simulator import Simulator
from wmppi.task import load_task
from wmppi.world_blocks import WorldBlockIterations, world_layout_problem

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
from profile_iteration import count_launches  # noqa: E402
from test_fused_xpbd import _replayed, _rollout, _with  # noqa: E402
from test_jacobi_xpbd import _random_commands  # noqa: E402

CUDA = pytest.mark.skipif(not wp.is_cuda_available(), reason="needs a CUDA device")


def _jacobi(name, iterations=None):
    task = _with(load_task(name), jacobi_xpbd=True)
    return task if iterations is None else _with(task, rollout_iterations=iterations)


def _both(monkeypatch, task, commands, device="cpu"):
    """Poses and contact forces after each step, in separate launches and a block a world."""
    monkeypatch.setattr(FusedXPBD, "world_blocks", False)
    separate = _rollout(task, True, commands, worlds=commands.shape[0], device=device)
    monkeypatch.setattr(FusedXPBD, "world_blocks", True)
    blocks = _rollout(task, True, commands, worlds=commands.shape[0], device=device)
    monkeypatch.setattr(FusedXPBD, "world_blocks", False)
    return separate, blocks


@pytest.mark.parametrize("name,iterations", [("pick", None), ("pick", 3), ("push_box", 2), ("push_sphere", None)])
def test_the_world_blocks_give_the_summed_application_bit_for_bit(monkeypatch, name, iterations):
    # pick's joints, mimics, contacts and observed contact forces, at its 12 iterations and at 3
    task = _jacobi(name, iterations)
    commands = _random_commands(task, 5, seed=3)
    (poses, forces), (block_poses, block_forces) = _both(monkeypatch, task, commands)
    assert np.abs(poses[-1] - poses[0]).max() > 0.01  # the commands moved something
    assert np.abs(forces).max() > 0.1  # and there were contacts
    np.testing.assert_array_equal(block_poses, poses)
    np.testing.assert_array_equal(block_forces, forces)


@CUDA
def test_the_world_blocks_give_the_summed_application_on_cuda(monkeypatch):
    # on a GPU a block of 32 threads a world, the atomic additions' order varying: to float rounding; captured
    # and replayed too
    task = _jacobi("pick")
    commands = _random_commands(task, 5, seed=3)
    (poses, forces), (block_poses, block_forces) = _both(monkeypatch, task, commands, device="cuda:0")
    np.testing.assert_allclose(block_poses, poses, rtol=0, atol=2e-4)
    np.testing.assert_allclose(block_forces, forces, rtol=1e-3, atol=1e-2)
    separate = _replayed(task, commands).state.body_q.numpy()
    monkeypatch.setattr(FusedXPBD, "world_blocks", True)
    replayed = _replayed(task, commands)
    assert replayed.solver._blocks is not None and replayed.solver._blocks.lanes == xpbd_world_blocks.LANES
    np.testing.assert_allclose(replayed.state.body_q.numpy(), separate, rtol=0, atol=2e-4)
