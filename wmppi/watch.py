"""Watching an episode: ``wmppi run TASK --viewer KIND`` or ``--record FILE`` (options, and the per-step hook)."""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from pathlib import Path

from wmppi.config import ConfigError
from wmppi.recorder import Recorder, scene_camera
from wmppi.viewers import LIVE_KINDS, RECORD_FORMATS, check_available

__all__ = ["EpisodeRecorder", "add_eval_arguments", "add_run_arguments", "check_run_arguments", "episode_recorder",
           "eval_runner", "recording_runner", "watched_run"]


def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    """``--viewer``, ``--record``, ``--traces``, ``--port`` of ``wmppi run``."""
    parser.add_argument("--viewer", choices=LIVE_KINDS, default=None,
                        help="watch live: gl (a window), viser or rerun (a browser), usd (writes wmppi.usda)")
    parser.add_argument("--record", default=None, metavar="FILE",
                        help=f"write the run without a window, the format by extension: {', '.join(RECORD_FORMATS)}")
    parser.add_argument("--traces", type=int, default=32, metavar="N",
                        help="rollouts drawn after each planning step (default: 32 of K)")
    parser.add_argument("--port", type=int, default=8080, help="port of --viewer viser on 127.0.0.1 (default 8080)")


def check_run_arguments(args) -> None:
    """Reject bad ``--viewer``/``--record``/``--traces`` before anything is built (:class:`ConfigError`; a missing
    extra: :class:`~wmppi.viewers.ViewerExtraMissing`; ``--viewer gl`` without a display: RuntimeError)."""
    if args.viewer is not None and args.record is not None:
        raise ConfigError("--viewer and --record: give one of them")
    if args.traces < 0:
        raise ConfigError(f"--traces: must be >= 0, got {args.traces}")
    if args.record is not None and Path(args.record).suffix.lower() not in RECORD_FORMATS:
        raise ConfigError(f"--record {args.record}: unknown format {Path(args.record).suffix or '(no extension)'!r} "
                          f"(choose from {', '.join(RECORD_FORMATS)})")
    check_available(viewer=args.viewer, record=args.record)


class EpisodeRecorder:
    """The ``on_step`` hook of :func:`wmppi.episode.run_episode` that draws each step into a :class:`Recorder`:
    the world's state, the planner's traces and the scalars min cost, eta, beta and planning rate [Hz]."""

    def __init__(self, recorder: Recorder):
        self.recorder = recorder

    def __call__(self, world, planner, plan_time: float) -> None:
        frame = planner.trace_frame()
        scalars = {"planning_rate_hz": 1.0 / max(plan_time, 1e-9)}
        if frame is not None:
            scalars.update(min_cost=frame.min_cost, eta=frame.eta, beta=frame.beta)
        self.recorder.record(world.sim.state, time=world.time, traces=frame, scalars=scalars)

    def close(self):
        return self.recorder.close()


def episode_recorder(task, world, *, viewer: str | None = None, record: str | Path | None = None,
                     pose: str | None = None, port: int = 8080, width: int = 640,
                     height: int = 480) -> EpisodeRecorder:
    """A hook that shows the episode in a live ``viewer`` or writes it to ``record``, the camera on the scene."""
    p = task.pose(pose)
    points = [world.pose_of(task.success.actor)[:3], world.pose_of(task.robot.name)[:3],
              (p.goal[0], p.goal[1], p.goal_height)]
    camera = scene_camera(points)
    fps = max(1, int(round(1.0 / task.simulation.dt)))
    lift = 0.25 if p.goal_height == 0.0 else 0.0  # planar pushing: lines above the pushed bodies, not inside them
    if viewer is not None:
        rec = Recorder.live(viewer, world.sim.model, fps=fps, camera=camera, port=port, trace_lift=lift)
    else:
        rec = Recorder(record, world.sim.model, fps=fps, camera=camera, width=width, height=height, trace_lift=lift)
    return EpisodeRecorder(rec)


@contextlib.contextmanager
def watched_run(args, task, device):
    """``(planner, world, on_step)`` for ``wmppi run``: (None, None, None) when nothing is watched; else a planner
    that keeps ``--traces`` rollouts, the world, and the recorder's hook, closed (the recording written) at exit."""
    if args.viewer is None and args.record is None:
        yield None, None, None
        return
    from wmppi.planner import Planner
    from wmppi.world import SimulatedWorld

    planner = Planner(task, pose=args.pose, samples=args.samples, seed=args.seed, device=device, traces=args.traces)
    world = SimulatedWorld(task, pose=args.pose, seed=args.seed, device=device)
    hook = episode_recorder(task, world, viewer=args.viewer, record=args.record, pose=args.pose, port=args.port)
    try:
        yield planner, world, hook
        if args.viewer in ("gl", "viser", "rerun") and sys.stdin.isatty():
            _keep_open(hook.recorder, world)
    finally:
        path = hook.close()
        if path is not None:
            print(f"\nwrote {path} ({hook.recorder.frames} frames)", flush=True)


def _keep_open(recorder, world) -> None:
    """After the episode, keep a live viewer showing its last frame until its window is closed or Ctrl+C."""
    print("\nthe episode is over; the viewer stays open (close its window or press Ctrl+C)", flush=True)
    try:
        while recorder.is_running:
            if recorder.kind == "live" and type(recorder.viewer).__name__ == "ViewerGL":
                recorder.record(world.sim.state, time=world.time)  # keeps the window responsive
            else:
                time.sleep(0.1)
    except KeyboardInterrupt:
        pass


def add_eval_arguments(parser: argparse.ArgumentParser) -> None:
    """``--record DIR``, ``--record-failures``, ``--record-format``, ``--traces`` of ``wmppi eval``."""
    parser.add_argument("--record", default=None, metavar="DIR",
                        help="write one recording per episode to DIR (TASK_pose-P_seed-S.EXT)")
    parser.add_argument("--record-failures", action="store_true", help="with --record: keep only failed episodes")
    parser.add_argument("--record-format", default="mp4", choices=[e.lstrip(".") for e in RECORD_FORMATS],
                        help="format of the recordings (default: mp4)")
    parser.add_argument("--traces", type=int, default=32, metavar="N",
                        help="with --record: rollouts drawn after each planning step (default: 32 of K)")


def recording_runner(folder: str | Path, *, failures_only: bool = False, ext: str = "mp4", traces: int = 32):
    """An ``episode_runner`` for :func:`wmppi.evaluation.evaluate` that records each episode to
    ``folder/TASK_pose-P_seed-S.EXT`` (its traces beside it); ``failures_only`` deletes the successes' files."""
    from wmppi.episode import run_episode
    from wmppi.planner import Planner
    from wmppi.recorder import traces_path
    from wmppi.world import SimulatedWorld

    folder = Path(folder)
    check_available(record=f"x.{ext}")
    folder.mkdir(parents=True, exist_ok=True)

    def run(task, *, pose, samples, seed, device, max_time, progress):
        planner = Planner(task, pose=pose, samples=samples, seed=seed, device=device, traces=traces)
        world = SimulatedWorld(task, pose=pose, seed=seed, device=device)
        path = folder / f"{task.name}_pose-{pose}_seed-{seed}.{ext}"
        hook = episode_recorder(task, world, record=path, pose=pose)
        try:
            result = run_episode(task, pose=pose, samples=samples, seed=seed, device=device, max_time=max_time,
                                 progress=progress, planner=planner, world=world, on_step=hook)
        finally:
            hook.close()
        if failures_only and result.success:
            for p in (path, traces_path(path)):
                p.unlink(missing_ok=True)
        return result

    return run


def eval_runner(args):
    """The ``episode_runner`` that ``wmppi eval``'s ``--record`` options ask for (None without ``--record``)."""
    if args.traces < 0:
        raise ConfigError(f"--traces: must be >= 0, got {args.traces}")
    if args.record is None:
        if args.record_failures:
            raise ConfigError("--record-failures: needs --record DIR")
        return None
    return recording_runner(args.record, failures_only=args.record_failures, ext=args.record_format,
                            traces=args.traces)
