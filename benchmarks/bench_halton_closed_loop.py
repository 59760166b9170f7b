"""Closed-loop success and time to goal with the textbook and the scrambled Halton sequence.

    python benchmarks/bench_halton_closed_loop.py [--tasks pick push_box] [--runs 20] [--device cuda]
        [--samples K] [--poses 1] [--max-time SEC] [--samplers textbook scrambled] [--seed 0]

Each task is evaluated once per sampler with the same seeds (episode i of a pose uses seed ``--seed`` + i): the
task's own ``mppi`` section, then the same with ``halton_scramble: true``. Prints one Markdown row per task, pose and
sampler: successes, mean and standard deviation of the time to goal, mean planning time, with the device, K
and the commit. The same as ``wmppi eval TASK --runs 20`` on a copy of the task file whose ``mppi`` section
adds ``halton_scramble: true``.
"""

from __future__ import annotations

import argparse
import dataclasses

import warp as wp

from wmppi.evaluation import evaluate
from wmppi.task import load_task


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tasks", nargs="+", default=["pick", "push_box"])
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0, help="seed of each pose's first episode")
    parser.add_argument("--device", default=None)
    parser.add_argument("--samples", type=int, default=None)
    parser.add_argument("--poses", nargs="+", default=None)
    parser.add_argument("--samplers", nargs="+", default=["textbook", "scrambled"], choices=["textbook", "scrambled"])
    parser.add_argument("--max-time", type=float, default=None, help="[s] (default: the task's)")
    args = parser.parse_args(argv)
    wp.config.log_level = wp.LOG_WARNING
    print("| task | pose | sampler | device | K | successes | time to goal [s] | planning [ms] | commit |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name in args.tasks:
        base = load_task(name)
        for label in args.samplers:
            scramble = label == "scrambled"
            task = dataclasses.replace(base, mppi=dict(base.mppi, halton_scramble=scramble))
            result = evaluate(task, poses=args.poses, runs=args.runs, samples=args.samples, device=args.device,
                              max_time=args.max_time, seed=args.seed)
            for s in result.summaries():
                ttg = "-" if s.time_to_goal_mean is None else f"{s.time_to_goal_mean:.2f} +- {s.time_to_goal_std:.2f}"
                plan = "-" if s.plan_time_mean is None else f"{1e3 * s.plan_time_mean:.1f}"
                print(f"| {name} | {s.pose} | {label} | {result.device_name} | {result.samples} "
                      f"| {s.successes}/{s.runs} | {ttg} | {plan} | {(result.commit or '?')[:10]} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
