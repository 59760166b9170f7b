"""The planner and world of ``wmppi run``: built under a compile notice, on one process or on CPU workers."""

from __future__ import annotations

import numpy as np

from wmppi.config import ConfigError

__all__ = ["build_run"]


def build_run(task, args, device, *, traces: int | None = None):
    """``(planner, world)`` for the command's ``--pose``, ``--samples``, ``--seed`` and ``--workers``, the planner
    keeping ``traces`` rollouts for a viewer (None: none); a line says when Warp compiles kernels for them, and how
    long it took."""
    from wmppi.compile_notice import CompileNotice
    from wmppi.planner import Planner
    from wmppi.world import SimulatedWorld

    workers = args.workers
    if workers is not None:
        if workers < 1:
            raise ConfigError(f"--workers: must be >= 1, got {workers}")
        if not device.is_cpu:
            raise ConfigError(f"--workers: CPU worker processes plan on the CPU; got --device {device.alias}")
        if traces is not None:
            raise ConfigError("--workers: the CPU workers keep no rollout traces; --viewer and --record need the "
                              "single-process planner (leave out --workers)")
    with CompileNotice(f"{task.name} on {device.alias}"):
        if workers is None:
            planner = Planner(task, pose=args.pose, samples=args.samples, seed=args.seed, device=device,
                              **({} if traces is None else {"traces": traces}))
        else:
            from wmppi.cpu_workers import WorkerPlanner

            planner = WorkerPlanner(task, workers=workers, pose=args.pose, samples=args.samples, seed=args.seed)
        # the planner has run its modules (capture, or its workers' first rollout); one step of a spare world
        # runs the world's, so that the episode starts with everything compiled
        spare = SimulatedWorld(task, pose=args.pose, seed=args.seed, device=device)
        spare.apply(np.zeros(planner.config.nu, dtype=np.float32))
        spare.advance()
        world = SimulatedWorld(task, pose=args.pose, seed=args.seed, device=device)
    return planner, world
