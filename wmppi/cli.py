"""The ``wmppi`` command: ``wmppi run TASK`` runs the closed loop with a live progress line; ``wmppi eval TASK``
runs many episodes per pose and writes the paper's Table I (see :mod:`wmppi.evaluation` and :mod:`wmppi.report`);
``wmppi tune TASK`` searches the task's weights with Optuna (see :mod:`wmppi.tune`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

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
    run.add_argument("--workers", type=int, default=None,
                     help="plan on N CPU worker processes, one core each (--device cpu; see wmppi.cpu_workers)")
    from wmppi.watch import add_run_arguments

    add_run_arguments(run)  # --viewer, --record, --traces, --port
    ev = sub.add_parser("eval", help="run N randomized episodes per pose and write results.json, table.md, TASK.png")
    ev.add_argument("task", help="a shipped task (push_box) or a task YAML file")
    ev.add_argument("--pose", nargs="+", action="extend", default=None, metavar="N",
                    help="problem configurations, repeatable, or random:N for N random layouts drawn with --seed "
                         "(default: every pose of the task)")
    ev.add_argument("--runs", type=int, default=20, help="episodes per pose (default: 20)")
    ev.add_argument("--device", default=None, help="cpu or cuda (default: Warp's default device)")
    ev.add_argument("--samples", type=int, default=None, help="K, the number of samples (default: the task's)")
    ev.add_argument("--seed", type=int, default=0, help="seed of the first episode; episode i uses seed S+i")
    ev.add_argument("--max-time", type=float, default=None, help="simulated time limit [s] (default: the task's)")
    ev.add_argument("--out", default=None, metavar="DIR", help="output folder (default: out/eval/TASK)")
    from wmppi import check

    check.add_parser(sub)
    from wmppi.watch import add_eval_arguments

    add_eval_arguments(ev)  # --record DIR, --record-failures, --record-format, --traces
    from wmppi.replay import add_parser as add_replay_parser

    add_replay_parser(sub)
    from wmppi.bridge.commands import add_parsers  # light: Zenoh and rosbags load when serve or sim-robot runs

    add_parsers(sub)
    from wmppi import prebuild

    prebuild.add_parser(sub)
    from wmppi.tune.cli import add_parser as add_tune_parser

    add_tune_parser(sub)
    from wmppi.gui.command import add_parser as add_gui_parser

    add_gui_parser(sub)
    return parser


_EVAL_NAMES = {"runs": "--runs", "samples": "--samples", "max_time": "--max-time", "poses": "--pose"}


def device_argument(name):
    """``--device``: the Warp device, or a :class:`ConfigError` that names the argument and the devices there are."""
    import warp as wp

    from wmppi.config import ConfigError

    try:
        return wp.get_device(name)
    except (RuntimeError, ValueError) as e:
        known = ", ".join(d.alias for d in wp.get_devices())
        raise ConfigError(f"--device: {e} (devices here: {known})") from None


def _check_seed(task, seed: int, runs: int) -> None:
    """``--seed``: every episode's seed (``seed`` to ``seed + runs - 1``) must be a valid MPPI seed."""
    from wmppi.config import ConfigError

    for s in (seed, seed + max(runs, 1) - 1):
        try:
            task.mppi_config(seed=s)
        except ConfigError as e:
            raise ConfigError(f"--seed: must be from 0 to 2**31 - 1 (with --runs), got {seed}") from e


def _eval(args) -> int:

    from wmppi.config import ConfigError
    from wmppi.evaluation import check_arguments, evaluate
    from wmppi.layouts import expand_poses
    from wmppi.progress import ProgressBar
    from wmppi.report import markdown_table, write_results
    from wmppi.task import load_task
    from wmppi.watch import eval_runner

    try:
        task = load_task(args.task)
        runner = eval_runner(args)
        task, args.pose = expand_poses(task, args.pose, seed=args.seed, name="--pose")  # random:N layouts
        poses = check_arguments(task, args.pose, args.runs, args.samples, args.max_time, _EVAL_NAMES)
        _check_seed(task, args.seed, args.runs)
        samples = task.mppi_config(**({} if args.samples is None else {"samples": args.samples})).samples
        device = device_argument(args.device)
    except (ConfigError, ValueError, RuntimeError, ImportError) as e:  # ImportError: a missing extra, named
        print(f"wmppi: {e}", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out is not None else Path("out") / "eval" / task.name
    try:  # fail before the episodes, not after them
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        print(f"wmppi: --out: cannot create {out}: {e}", file=sys.stderr)
        return 2
    print(f"wmppi eval {task.name} poses {', '.join(poses)}; {args.runs} run(s) each "
          f"on {device.alias} ({device.name}), K={samples}, seeds {args.seed}..{args.seed + args.runs - 1}",
          flush=True)
    try:
        result = evaluate(task, poses=args.pose, runs=args.runs, samples=args.samples, seed=args.seed,
                          device=device, max_time=args.max_time, progress=ProgressBar(len(poses) * args.runs),
                          episode_runner=runner)
        paths = write_results(result, out)
    except (ConfigError, ValueError) as e:
        print(f"\nwmppi: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"wmppi: --out: cannot write {out}: {e}", file=sys.stderr)
        return 2
    print(markdown_table(result), end="", flush=True)
    print(f"wrote {paths['json']}, {paths['table']}, {paths['plot']} ({result.wall_time:.1f} s)", flush=True)
    return 0


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    if args.command == "check":
        from wmppi import check

        return check.run(args)
    if getattr(args, "handler", None) is not None:  # serve, sim-robot
        import warp as wp

        wp.config.log_level = wp.LOG_WARNING
        return args.handler(args)
    if args.command == "prebuild":
        from wmppi import prebuild

        return prebuild.run(args)
    if args.command == "tune":
        import warp as wp

        from wmppi.tune.cli import run as tune

        wp.config.log_level = wp.LOG_WARNING
        return tune(args)
    if args.command == "eval":
        import warp as wp

        wp.config.log_level = wp.LOG_WARNING  # Warp 1.19: no banner, no module-load lines (config.quiet is gone)
        return _eval(args)
    if args.command == "gui":
        from wmppi.gui.command import run as gui

        return gui(args)
    if args.command == "replay":
        from wmppi.replay import run as replay

        return replay(args)
    import warp as wp

    wp.config.log_level = wp.LOG_WARNING
    from wmppi.config import ConfigError
    from wmppi.episode import run_episode, within_tolerance
    from wmppi.evaluation import check_arguments
    from wmppi.progress import goal_error_text
    from wmppi.task import load_task
    from wmppi.watch import check_run_arguments

    try:
        task = load_task(args.task)
        # the same checks as eval's: --samples >= 2, --max-time finite, > 0 and past the hold time, a known --pose
        check_arguments(task, None if args.pose is None else [args.pose], 1, args.samples, args.max_time, _EVAL_NAMES)
        _check_seed(task, args.seed, 1)
        check_run_arguments(args)
        device = device_argument(args.device)
    except (ConfigError, ValueError, RuntimeError, ImportError) as e:  # ImportError: a missing extra, named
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
            line = (f"t={t:6.2f} s  {task.success.actor} {goal_error_text(task.success, dist, yaw)}  "
                    f"planning {hz:6.1f} Hz")
            print(("\r" + line) if tty else line, end="" if tty else "\n", flush=True)

    try:
        from wmppi.watch import watched_run

        with watched_run(args, task, device) as (planner, world, on_step):
            r = run_episode(task, pose=args.pose, samples=args.samples, seed=args.seed, device=device,
                            max_time=args.max_time, progress=progress, planner=planner, world=world,
                            on_step=on_step)
    except (ConfigError, ValueError, ImportError, RuntimeError) as e:  # ImportError: a missing extra, named
        print(f"\nwmppi: {e}", file=sys.stderr)
        return 2
    if tty:
        print()
    outcome = "success" if r.success else "failure"
    held = task.success.hold_time > 0.0 and within_tolerance(task, r.final_distance, r.final_yaw_error)
    reached = f"time to goal {r.time_to_goal:.2f} s" if r.success else \
        f"not reached in {r.steps * task.simulation.dt:.2f} s (distance {r.final_distance:.3f} m" \
        f"{f', yaw error {r.final_yaw_error:.3f} rad' if task.success.yaw_tolerance is not None else ''}" \
        f"{', touched an obstacle' if r.touched_forbidden else ''}" \
        f"{f', not held for {task.success.hold_time:g} s' if held else ''})"
    print(f"{outcome}: {reached}; mean planning time {r.plan_time_mean * 1e3:.2f} ms per step", flush=True)
    return 0 if r.success else 1


if __name__ == "__main__":
    sys.exit(main())
