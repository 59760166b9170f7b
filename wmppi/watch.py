"""Watching an episode: ``wmppi run TASK --viewer KIND`` or ``--record FILE`` (options, and the per-step hook)."""

from __future__ import annotations

import argparse
import contextlib
from pathlib import Path

from wmppi.config import ConfigError
from wmppi.recorder import Recorder, scene_camera
from wmppi.viewers import LIVE_KINDS, RECORD_FORMATS

__all__ = ["EpisodeRecorder", "add_run_arguments", "check_run_arguments", "episode_recorder", "watched_run"]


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
    """Reject bad ``--viewer``/``--record``/``--traces`` before anything is built (:class:`ConfigError`)."""
    if args.viewer is not None and args.record is not None:
        raise ConfigError("--viewer and --record: give one of them")
    if args.traces < 0:
        raise ConfigError(f"--traces: must be >= 0, got {args.traces}")
    if args.record is not None and Path(args.record).suffix.lower() not in RECORD_FORMATS:
        raise ConfigError(f"--record {args.record}: unknown format {Path(args.record).suffix or '(no extension)'!r} "
                          f"(choose from {', '.join(RECORD_FORMATS)})")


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
    finally:
        path = hook.close()
        if path is not None:
            print(f"\nwrote {path} ({hook.recorder.frames} frames)", flush=True)
