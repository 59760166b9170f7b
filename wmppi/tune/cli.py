"""``wmppi tune TASK``: the command's parser (:func:`add_parser`) and body (:func:`run`)."""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

__all__ = ["add_parser", "run", "storage_url"]

EXTRA = "wmppi tune needs the tune extra: pip install 'wmppi[tune]'"


def add_parser(sub) -> None:
    """Add the ``tune`` subcommand to the ``wmppi`` parser's subparsers ``sub``."""
    p = sub.add_parser("tune", help="search a task's weights, noise and eta band with Optuna; write the best as YAML")
    p.add_argument("task", help="a shipped task (push_box) or a task YAML file")
    p.add_argument("--trials", type=int, default=50, help="trials of the study in all, resumed ones included "
                   "(default: 50)")
    p.add_argument("--episodes", type=int, default=9, help="episodes per pose of a trial (default: 9)")
    p.add_argument("--poses", nargs="+", action="extend", default=None, metavar="P",
                   help="poses of the trials, or random:N for N random layouts (default: every pose)")
    p.add_argument("--storage", default=None, metavar="URL",
                   help="an Optuna storage URL (default: sqlite:///out/tune/TASK.db, resumed if it exists)")
    p.add_argument("--study", default=None, metavar="NAME", help="the study's name (default: the task's)")
    p.add_argument("--workers", type=int, default=1, help="processes on this machine sharing the study (default: 1)")
    p.add_argument("--timeout", type=float, default=None, metavar="S",
                   help="start no trial after S seconds [s] (the running ones finish; the same command resumes)")
    p.add_argument("--device", default=None, help="cpu or cuda (default: Warp's default device)")
    p.add_argument("--samples", type=int, default=None, help="K, the number of samples (default: the task's)")
    p.add_argument("--max-time", type=float, default=None, help="an episode's time limit [s] (default: the task's)")
    p.add_argument("--seed", type=int, default=0, help="seed S: episode i of a trial uses seed S+i; random layouts "
                   "are drawn with S (default: 0)")
    p.add_argument("--prune-after", type=int, default=None, metavar="N",
                   help="the pruner's first rung: a trial may be pruned after N, 3N, 9N... episodes "
                   "(default: two rounds over the poses; 0: never)")
    p.add_argument("--out", default=None, metavar="FILE.yaml", help="the best trial's task file "
                   "(default: out/tune/TASK.yaml)")
    p.add_argument("--confirm-runs", type=int, default=20, help="episodes per pose of the confirmation, on seeds "
                   "after the study's (default: 20; 0: none)")
    p.add_argument("--confirm-poses", nargs="+", action="extend", default=None, metavar="P",
                   help="poses of the confirmation (default: the study's; random:N draws layouts it never saw)")


def storage_url(storage: str | None, task_name: str) -> str:
    """The storage URL: ``storage``, or a SQLite file ``out/tune/TASK.db`` (its folder created)."""
    if storage is not None:
        return storage
    path = Path("out") / "tune" / f"{task_name}.db"
    path.parent.mkdir(parents=True, exist_ok=True)
    return f"sqlite:///{path}"


def _check(args) -> None:
    for name, value, least in (("--trials", args.trials, 1), ("--episodes", args.episodes, 1),
                               ("--workers", args.workers, 1), ("--confirm-runs", args.confirm_runs, 0)):
        if value < least:
            raise ValueError(f"{name}: must be >= {least}, got {value}")
    if args.timeout is not None and not (math.isfinite(args.timeout) and args.timeout > 0.0):
        raise ValueError(f"--timeout: must be a finite number of seconds > 0, got {args.timeout}")
    if args.prune_after is not None and args.prune_after < 0:
        raise ValueError(f"--prune-after: must be >= 0, got {args.prune_after}")


def run(args) -> int:
    """The body of ``wmppi tune``; returns the exit status (2: bad arguments or configuration)."""
    try:
        import optuna  # noqa: F401
    except ModuleNotFoundError:
        print(f"wmppi: {EXTRA}", file=sys.stderr)
        return 2
    import warp as wp

    from wmppi.config import ConfigError
    from wmppi.evaluation import evaluate
    from wmppi.layouts import expand_poses
    from wmppi.progress import ProgressBar
    from wmppi.report import markdown_table
    from wmppi.task import load_task
    from wmppi.tune.study import first_rung, run_workers, write_best
    from wmppi.tune.trial import TrialSettings, prepare

    try:
        _check(args)
        device = wp.get_device(args.device)
        name = load_task(args.task).name
        poses = tuple(args.poses) if args.poses else None
        settings = TrialSettings(task=str(args.task), poses=poses, episodes=args.episodes, samples=args.samples,
                                 max_time=args.max_time, seed=args.seed, device=str(device.alias), prune_after=0)
        prepared = prepare(settings)
        settings = dataclasses.replace(settings, prune_after=first_rung(args.prune_after, len(prepared.poses)))
        url = storage_url(args.storage, name)
        study_name = args.study or name
        out = Path(args.out) if args.out is not None else Path("out") / "tune" / f"{name}.yaml"
        out.parent.mkdir(parents=True, exist_ok=True)
    except (ConfigError, ValueError, RuntimeError, OSError) as e:
        print(f"wmppi: {e}", file=sys.stderr)
        return 2
    where = url.split("@")[-1]  # no password in the output
    print(f"wmppi tune {name}: {len(prepared.space)} parameters, {args.trials} trials of {args.episodes} "
          f"episode(s) on poses {', '.join(prepared.poses)} (seeds {args.seed}..{args.seed + args.episodes - 1}), "
          f"{args.workers} worker(s) on {device.alias} ({device.name}); study {study_name!r} in {where}", flush=True)
    try:
        study = run_workers(settings, prepared, url=url, name=study_name, trials=args.trials, workers=args.workers,
                            shared=args.storage is not None, progress=True, timeout=args.timeout)
    except (ConfigError, ValueError, RuntimeError) as e:
        print(f"\nwmppi: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"\nwmppi: stopped; the same command resumes study {study_name!r} from {where}", file=sys.stderr)
        return 130
    from optuna.trial import TrialState

    pruned = len(study.get_trials(deepcopy=False, states=(TrialState.PRUNED,)))
    complete = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    if not complete:
        print("wmppi: no trial completed; nothing to write", file=sys.stderr)
        return 1
    best = study.best_trial
    print(f"best: trial {best.number} of {len(study.trials)} ({pruned} pruned), score {best.value:.4f}, "
          f"{best.user_attrs.get('successes')}/{best.user_attrs.get('episodes')} successes", flush=True)
    for key, value in best.params.items():
        print(f"  {key} = {value:.6g}")
    try:
        path = write_best(study, prepared, out, settings=settings)
    except (ConfigError, OSError) as e:
        print(f"wmppi: --out: cannot write {out}: {e}", file=sys.stderr)
        return 2
    print(f"wrote {path}", flush=True)
    if args.confirm_runs == 0:
        return 0
    seed = args.seed + args.episodes  # seeds (and layouts) the study never saw
    spec = args.confirm_poses or (list(poses) if poses else None)
    try:
        tuned, confirm = expand_poses(load_task(path), spec, seed=seed, name="--confirm-poses")
        result = evaluate(tuned, poses=confirm, runs=args.confirm_runs, samples=args.samples, seed=seed,
                          device=device, max_time=args.max_time,
                          progress=ProgressBar(len(confirm or tuned.poses) * args.confirm_runs))
    except (ConfigError, ValueError) as e:
        print(f"\nwmppi: {e}", file=sys.stderr)
        return 2
    pose_text = " ".join(spec) if spec else " ".join(result.poses)
    print(f"confirmation (wmppi eval {path} --pose {pose_text} --runs {args.confirm_runs} --seed {seed}"
          f"{f' --samples {args.samples}' if args.samples else ''}"
          f"{f' --max-time {args.max_time:g}' if args.max_time else ''}):", flush=True)
    print(markdown_table(result), end="", flush=True)
    return 0
