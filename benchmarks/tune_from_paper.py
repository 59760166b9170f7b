"""wmppi tune from the paper's weights: push_box and push_box_diffdrive, and push_box over random layouts.

    python benchmarks/tune_from_paper.py --device cuda [--trials 60] [--episodes 9] [--workers 1]
        [--cases push_box push_box_diffdrive push_box_random] [--timeout S] [--trial-max-time S]
        [--confirm-runs 20] [--confirm-workers 1] [--prune-after N] [--fix NAME ...] [--out out/tune_from_paper]

Each case writes a copy of the shipped task with the paper's weights (push_box: omega_t 0.2, omega_Op 2,
omega_Or 3, omega_a 0.6, omega_c 10, no fades; push_box_diffdrive: omega_t 0.1, omega_Op 2, omega_Or 3,
omega_a 0.6, omega_c 100 with the shipped 1 cm margin), runs ``wmppi tune`` on it (the default search space: the
weights, the contact margin, the noise sigmas, the eta band), and confirms on
seeds the study never saw (``--confirm-runs`` per pose, seeds from ``--episodes`` on): the tuned task, the
paper's weights and the shipped hand-tuned task, on the same seeds. push_box's copy also holds two candidate terms at
weight 0, clearances of the box from each obstacle (0.55 m): the paper's cost is unchanged, and the study may weigh
them (0 to 20, linear) and fade the yaw and alignment terms (radius 0.01 to 0.5 m), through the task's ``tune: add``,
as a user who suspects a term would write it. ``push_box_random`` tunes that push_box copy over ``--layouts``
random layouts and confirms on 20 other layouts, one episode each.
``--confirm-workers N`` runs the confirmations (a weight set and pose each) in N processes at once.
``--prune-after N`` sets the pruner's first rung (default: ``wmppi tune``'s, two rounds over the poses, a random
layout being a pose).
``--fix`` keeps parameters at the copy's values through its ``tune: fix``: ``--fix noise eta`` tunes the objective
alone (the weights and the contact margin; ``noise`` stands for the controls' sigmas, ``eta`` for the band).

Prints, per case: the trials (complete, pruned), the study's wall time, and a success table. ``--samples`` and
``--max-time`` shrink the problem for a CPU (say so when quoting such a run).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import yaml

PAPER = {
    "push_box": [
        {"type": "body_distance", "actor": "robot", "target": "box", "planar": True, "weight": 0.2},
        {"type": "goal_distance", "actor": "box", "planar": True, "weight": 2.0},
        {"type": "goal_yaw", "actor": "box", "yaw_symmetry": 4, "weight": 3.0},
        {"type": "push_alignment", "actor": "box", "target": "robot", "weight": 0.6},
        {"type": "contact", "actors": ["obstacle_1", "obstacle_2"], "weight": 10.0},
    ],
    "push_box_diffdrive": [
        {"type": "body_distance", "actor": "robot", "target": "box", "planar": True, "weight": 0.1},
        {"type": "goal_distance", "actor": "box", "planar": True, "weight": 2.0},
        {"type": "goal_yaw", "actor": "box", "yaw_symmetry": 4, "weight": 3.0},
        {"type": "push_alignment", "actor": "box", "target": "robot", "weight": 0.6},
        {"type": "contact", "actors": ["obstacle_1", "obstacle_2"], "margin": 0.01, "weight": 100.0},
    ],
}
CANDIDATES = {"push_box": [
    {"type": "clearance", "actor": "box", "target": "obstacle_1", "planar": True, "radius": 0.55, "weight": 0.0},
    {"type": "clearance", "actor": "box", "target": "obstacle_2", "planar": True, "radius": 0.55, "weight": 0.0},
]}
"""Terms beyond the paper's, at weight 0 (the paper's cost unchanged), for the study to weigh (``tune: add``)."""
ADD = {"push_box": {"objective[2].radius": [0.01, 0.5], "objective[3].radius": [0.01, 0.5],
                    "objective[5].weight": {"low": 0.0, "high": 20.0, "log": False},
                    "objective[6].weight": {"low": 0.0, "high": 20.0, "log": False}}}
"""Options the paper's weights leave at 0 that a study may also tune (``tune: add``): the fades of the yaw and
alignment terms, the candidate terms' weights (linear from 0: the study's first trial is the paper's cost)."""
CASES = {"push_box": ("push_box", None), "push_box_diffdrive": ("push_box_diffdrive", None),
         "push_box_random": ("push_box", "random")}


def fix_names(data: dict, fix: tuple[str, ...]) -> list[str]:
    """The parameter names of ``--fix``: ``noise`` stands for each control's sigma, ``eta`` for the eta band."""
    groups = {"noise": [f"robots[0].controls[{j}].noise_sigma" for j in range(len(data["robots"][0]["controls"]))],
              "eta": ["mppi.eta_lower", "mppi.eta_ratio"]}
    return [name for item in fix for name in groups.get(item, [item])]


def paper_task(shipped: str, folder: Path, name: str, fix: tuple[str, ...] = ()) -> Path:
    """A copy of the shipped task with the paper's objective and ``fix`` in its ``tune: fix``; returns its path."""
    from wmppi.schema import load_yaml
    from wmppi.task import task_path

    data = load_yaml(task_path(shipped))
    data.update(name=name, objective=PAPER[shipped] + CANDIDATES.get(shipped, []),
                notes=f"{shipped} with the paper's weights" + (", and candidate terms at weight 0."
                                                               if shipped in CANDIDATES else "."))
    data.pop("tune", None)
    tune = {"add": ADD[shipped]} if shipped in ADD else {}
    names = fix_names(data, fix)
    if names:
        tune["fix"] = names
    if tune:
        data["tune"] = tune
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=110))
    return path


def confirm(source: str, spec, seed: int, runs: int, samples, device: str, max_time, pose=None) -> list[tuple]:
    """One confirmation: ``runs`` episodes a pose of ``source`` (or of ``pose`` alone) from ``seed``, with the
    layouts of ``spec`` drawn from ``seed``; returns ``(pose, successes, runs, mean, std)`` per pose."""
    import warp as wp

    from wmppi.evaluation import evaluate
    from wmppi.layouts import expand_poses
    from wmppi.task import load_task

    wp.config.log_level = wp.LOG_WARNING
    task, poses = expand_poses(load_task(source), spec, seed=seed, name="--confirm-poses")
    if pose is not None:
        poses = [pose]
    r = evaluate(task, poses=poses, runs=runs, samples=samples, seed=seed, device=device, max_time=max_time)
    return [(s.pose, s.successes, s.runs, s.time_to_goal_mean, s.time_to_goal_std) for s in r.summaries()]


def confirm_all(jobs: list[tuple], workers: int) -> list[list[tuple]]:
    """:func:`confirm` for each job's arguments, ``workers`` processes at a time (1: in this process)."""
    if workers <= 1:
        return [confirm(*job) for job in jobs]
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        return list(pool.map(confirm, *zip(*jobs)))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--device", default=None)
    p.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    p.add_argument("--trials", type=int, default=60)
    p.add_argument("--episodes", type=int, default=9, help="episodes per pose of a trial")
    p.add_argument("--layouts", type=int, default=8, help="random layouts of push_box_random's trials")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--samples", type=int, default=None)
    p.add_argument("--max-time", type=float, default=None, help="an episode's limit [s], trials and confirmations")
    p.add_argument("--trial-max-time", type=float, default=None,
                   help="a trial's episodes' limit [s] (default: --max-time); confirmations keep --max-time")
    p.add_argument("--timeout", type=float, default=None, help="start no trial of a case after S seconds")
    p.add_argument("--confirm-runs", type=int, default=20, help="episodes a pose of each confirmation (0: none)")
    p.add_argument("--confirm-workers", type=int, default=1, help="confirmation processes at once")
    p.add_argument("--prune-after", type=int, default=None, metavar="N",
                   help="the pruner's first rung (default: two rounds over the poses; 0: never)")
    p.add_argument("--fix", nargs="+", default=[], metavar="NAME",
                   help="parameters kept at the copy's values (tune: fix); noise and eta name groups")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="out/tune_from_paper")
    args = p.parse_args(argv)
    if args.prune_after is not None and args.prune_after < 0:
        p.error(f"--prune-after: must be >= 0, got {args.prune_after}")

    import warp as wp

    wp.config.log_level = wp.LOG_WARNING
    from optuna.trial import TrialState

    from wmppi.task import load_task
    from wmppi.tune.study import first_rung, run_workers, write_best
    from wmppi.tune.trial import TrialSettings, prepare

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    device = wp.get_device(args.device)
    print(f"tune_from_paper on {device.alias} ({device.name}), {args.trials} trials of {args.episodes} episode(s) "
          f"per pose, K = {args.samples or 'the task'}'s, {args.workers} worker(s)", flush=True)
    rows = []
    for case in args.cases:
        shipped, layouts = CASES[case]
        path = paper_task(shipped, out, f"{case}_paper", tuple(args.fix))
        poses = (f"random:{args.layouts}",) if layouts else None
        settings = TrialSettings(task=str(path), poses=poses, episodes=args.episodes, samples=args.samples,
                                 max_time=args.max_time if args.trial_max_time is None else args.trial_max_time,
                                 seed=args.seed, device=str(device.alias),
                                 prune_after=0)
        prepared = prepare(settings)  # the poses, for the pruner's default rung
        settings = dataclasses.replace(settings, prune_after=first_rung(args.prune_after, len(prepared.poses)))
        url = f"sqlite:///{out / f'{case}.db'}"
        t0 = time.perf_counter()
        study = run_workers(settings, prepared, url=url, name=case, trials=args.trials, workers=args.workers,
                            progress=True, timeout=args.timeout)
        wall = time.perf_counter() - t0
        if not study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)):
            print(f"{case}: no trial completed in {wall:.0f} s ({len(study.trials)} ran)", flush=True)
            continue
        tuned = write_best(study, prepared, out / f"{case}_tuned.yaml", settings=settings)
        pruned = len(study.get_trials(deepcopy=False, states=(TrialState.PRUNED,)))
        complete = len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)))
        print(f"{case}: {len(study.trials)} trials ({complete} complete, {pruned} pruned) in {wall:.0f} s "
              f"(this run); best trial {study.best_trial.number}, score {study.best_value:.4f}; wrote {tuned}",
              flush=True)
        if args.confirm_runs == 0:
            continue
        seed = args.seed + args.episodes
        spec = ["random:20"] if layouts else None
        runs = 1 if layouts else args.confirm_runs
        labels = (("tuned", str(tuned)), ("paper", str(path)), ("hand-tuned", shipped))
        poses = [None] if layouts else list(load_task(path).poses)
        jobs = [(source, spec, seed, runs, args.samples, str(device.alias), args.max_time, pose)
                for _, source in labels for pose in poses]
        t0 = time.perf_counter()
        done = iter(confirm_all(jobs, args.confirm_workers))
        for label, _ in labels:
            summaries = [s for _ in poses for s in next(done)]
            if layouts:
                successes = sum(s[1] for s in summaries)
                rows.append((case, label, "20 random layouts", f"{successes}/{len(summaries)}", "-"))
            for pose, successes, n, mean, std in ([] if layouts else summaries):
                ttg = "-" if mean is None else f"{mean:.2f} +- {std:.2f}"
                rows.append((case, label, pose, f"{successes}/{n}", ttg))
            print(f"  {label}: " + ", ".join(f"pose {s[0]} {s[1]}/{s[2]}" for s in summaries), flush=True)
        print(f"  confirmation: {time.perf_counter() - t0:.0f} s", flush=True)
    first = args.seed + args.episodes
    print(f"\nConfirmation ({device.alias}, {device.name}), seeds from {first}: a named pose {args.confirm_runs} "
          f"episodes, a random layout (drawn from seed {first}) one:")
    print("| case | weights | pose | successes | time to goal [s] |\n|---|---|---|---|---|")
    for row in rows:
        print("| " + " | ".join(row) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
