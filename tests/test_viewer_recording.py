"""A short push_box run recorded in each format and read back: frames, traces' shapes, the best trace."""

import numpy as np
import pytest

from wmppi.episode import run_episode
from wmppi.planner import Planner
from wmppi.recorder import _segments, cost_colors, load_traces
from wmppi.replay import read_recording
from wmppi.task import load_task
from wmppi.watch import episode_recorder
from wmppi.world import SimulatedWorld

STEPS, K, N = 5, 12, 4
NEEDS = {"mp4": ["pyglet", "imageio_ffmpeg"], "rrd": ["rerun"], "usda": ["pxr"], "viser": ["viser"], "json": []}


@pytest.mark.parametrize("ext", list(NEEDS))
def test_recording_is_written_and_read_back(ext, tmp_path):
    for module in NEEDS[ext]:
        pytest.importorskip(module, reason="the viewer extra")
    task = load_task("push_box")
    planner = Planner(task, samples=K, device="cpu", traces=N)
    world = SimulatedWorld(task, device="cpu")
    path = tmp_path / f"run.{ext}"
    hook = episode_recorder(task, world, record=path, width=160, height=128)
    lowest = []  # the lowest-cost rollout's path of every step, read from the rollout itself

    def on_step(world, planner, plan_time):
        hook(world, planner, plan_time)
        lowest.append(planner.rollout.traces.numpy()[:, int(np.argmin(planner.mppi.costs.numpy()))].copy())

    run_episode(task, planner=planner, world=world, max_time=STEPS * task.simulation.dt, on_step=on_step)
    assert hook.close() == path and path.stat().st_size > 0

    T = planner.config.horizon
    got = read_recording(path)
    traces = load_traces(path)
    assert traces["paths"].shape == (STEPS, 2, N, T, 3) and traces["costs"].shape == (STEPS, N)
    assert list(traces["bodies"]) == ["box", "robot"]
    np.testing.assert_array_equal(traces["best"], np.array(lowest))
    np.testing.assert_allclose(traces["time"], task.simulation.dt * np.arange(1, STEPS + 1))
    assert set(traces) >= {"min_cost", "eta", "beta", "planning_rate_hz"}
    if ext == "viser":
        assert got["duration"] == pytest.approx(STEPS * task.simulation.dt, abs=1e-6)
        assert set(got["lines"]) == {"rollouts", "best", "plan"}
        return
    assert got["frames"] == STEPS
    if ext in ("rrd", "usda"):  # the lines in the file: as many segments per frame as the traces make
        for i in range(STEPS):
            colors = np.broadcast_to(cost_colors(traces["costs"][i])[None], (2, N, 3))
            expected = len(_segments(traces["paths"][i], colors)[0])
            assert got["lines"]["rollouts"][i] == expected
            assert got["lines"]["best"][i] == len(_segments(traces["best"][i], np.zeros((2, 3)))[0])
        assert max(got["lines"]["rollouts"]) > 0


def test_eval_records_one_file_per_episode(tmp_path):
    from wmppi.cli import main

    rec = tmp_path / "rec"
    argv = ["eval", "push_box", "--pose", "1", "--runs", "2", "--samples", "8", "--max-time", "0.12", "--device",
            "cpu", "--out", str(tmp_path / "out"), "--record", str(rec), "--record-format", "json", "--traces", "3",
            "--record-failures"]
    assert main(argv) == 0
    names = sorted(p.name for p in rec.iterdir())
    assert names == ["push_box_pose-1_seed-0.json", "push_box_pose-1_seed-0.json.traces.npz",
                     "push_box_pose-1_seed-1.json", "push_box_pose-1_seed-1.json.traces.npz"]  # both failed: kept
    for seed in (0, 1):
        got = read_recording(rec / f"push_box_pose-1_seed-{seed}.json")
        assert got["frames"] == 3 and got["traces"]["paths"].shape[:3] == (3, 2, 3)
