"""The ``wmppi`` command: ``wmppi run TASK`` runs the closed loop with a live progress line."""

from __future__ import annotations

import argparse
import sys

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="wmppi", description="MPPI with Newton's batched worlds as the model.")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a task in closed loop on a randomized simulated world")
    run.add_argument("task", help="a shipped task (push_box) or a task YAML file")
    run.add_argument("--pose", default=None, help="problem configuration (default: the task's)")
    run.add_argument("--device", default=None, help="cpu or cuda (default: Warp's default device)")
    run.add_argument("--samples", type=int, default=None, help="K, the number of samples (default: the task's)")
    run.add_argument("--seed", type=int, default=0, help="seed of the noise and of the randomization")
    run.add_argument("--max-time", type=float, default=None, help="simulated time limit [s] (default: the task's)")
    return parser


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    import warp as wp

    wp.config.quiet = True
    from wmppi.config import ConfigError
    from wmppi.episode import run_episode
    from wmppi.task import load_task

    try:
        task = load_task(args.task)
        if args.samples is not None and args.samples < 2:
            raise ConfigError(f"--samples: must be >= 2, got {args.samples}")
        device = wp.get_device(args.device)
    except (ConfigError, ValueError, RuntimeError) as e:
        print(f"wmppi: {e}", file=sys.stderr)
        return 2
    tty = sys.stdout.isatty()
    samples = args.samples or task.mppi.get("samples", 256)
    print(f"wmppi run {task.name} pose {args.pose or task.default_pose} on {device.alias} "
          f"({device.name}), K={samples}, seed {args.seed}", flush=True)
    last = [-1.0]

    def progress(t, dist, yaw, hz):
        if tty or t - last[0] >= 1.0 - 1e-9:
            last[0] = t
            line = f"t={t:6.2f} s  box distance {dist:6.3f} m  yaw error {yaw:5.3f} rad  planning {hz:6.1f} Hz"
            print(("\r" + line) if tty else line, end="" if tty else "\n", flush=True)

    try:
        r = run_episode(task, pose=args.pose, samples=args.samples, seed=args.seed, device=device,
                        max_time=args.max_time, progress=progress)
    except ConfigError as e:
        print(f"\nwmppi: {e}", file=sys.stderr)
        return 2
    if tty:
        print()
    outcome = "success" if r.success else "failure"
    reached = f"time to goal {r.time_to_goal:.2f} s" if r.success else \
        f"not reached in {r.steps * task.simulation.dt:.2f} s (distance {r.final_distance:.3f} m, " \
        f"yaw error {r.final_yaw_error:.3f} rad{', touched an obstacle' if r.touched_forbidden else ''})"
    print(f"{outcome}: {reached}; mean planning time {r.plan_time_mean * 1e3:.2f} ms per step", flush=True)
    return 0 if r.success else 1


if __name__ == "__main__":
    sys.exit(main())
