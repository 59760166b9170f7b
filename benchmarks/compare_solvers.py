"""Closed-loop push_box across Newton solvers: the measurement behind the task's default solver.

    python benchmarks/compare_solvers.py [--device cpu] [--samples 64] [--runs 2] [--pose 1]

Each solver runs with the task's contact parameters and the solver options below (found stable for this
scene: a 30 kg base on a velocity-driven planar joint pushing a 5 kg box at up to 0.5 m/s, 4 substeps of 10 ms).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np
import warp as wp

OPTIONS = {
    "semi_implicit": {"joint_attach_ke": 1.0e4, "joint_attach_kd": 1.0e3},
    "xpbd": {"iterations": 4},
    "featherstone": {},
    "mujoco": {},
}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--device", default=None)
    p.add_argument("--samples", type=int, default=64)
    p.add_argument("--runs", type=int, default=2)
    p.add_argument("--pose", default="1")
    p.add_argument("--solvers", nargs="+", default=list(OPTIONS))
    args = p.parse_args(argv)
    wp.config.log_level = wp.LOG_WARNING
    from wmppi.episode import run_episode
    from wmppi.task import load_task

    base = load_task("push_box")
    device = wp.get_device(args.device)
    print(f"push_box pose {args.pose}, K={args.samples}, device {device.alias} ({device.name})\n")
    print("| solver | options | success | time to goal [s] | planning per step [ms] |")
    print("|---|---|---|---|---|")
    for solver in args.solvers:
        sim = dataclasses.replace(base.simulation, solver=solver, solver_options=OPTIONS[solver])
        if solver == "featherstone":
            sim = dataclasses.replace(sim, contact_kd=60.0)
        task = dataclasses.replace(base, simulation=sim)
        results = []
        for run in range(args.runs):
            r = run_episode(task, pose=args.pose, samples=args.samples, seed=run, device=device)
            print(f"  {solver} run {run}: {r.success} {r.time_to_goal} d={r.final_distance:.3f}", file=sys.stderr)
            results.append(r)
        ok = [r.time_to_goal for r in results if r.success]
        ttg = f"{np.mean(ok):.2f}" if ok else "-"
        plan = np.mean([r.plan_time_mean for r in results]) * 1e3
        print(f"| {solver} | {OPTIONS[solver]} | {len(ok)}/{len(results)} | {ttg} | {plan:.2f} |", flush=True)


if __name__ == "__main__":
    main()
