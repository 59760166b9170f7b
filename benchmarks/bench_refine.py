"""Plain against gradient-refined MPPI in closed loop, at equal samples and at equal planning time.

    python benchmarks/bench_refine.py [--device cuda] [--task push_box] [--samples 300] [--steps 2] [--runs 5]

Three planners per pose: plain MPPI with K samples; refined MPPI with K samples and ``--steps`` gradient
steps; plain MPPI with the K that costs as much planning time per step as the refined one (found by
timing iterations at growing K). Each episode has its own seed (fresh randomization). Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
import warp as wp


def iteration_seconds(task, device, samples, refine, repeats=10):
    from wmppi.planner import Planner

    planner = Planner(task, samples=samples, device=device, refine=refine)
    state = planner.sim.initial_state
    planner.compute_action(state)
    t0 = time.perf_counter()
    for _ in range(repeats):
        planner.compute_action(state)
    return (time.perf_counter() - t0) / repeats


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--device", default=None)
    p.add_argument("--task", default="push_box")
    p.add_argument("--samples", type=int, default=300)
    p.add_argument("--steps", type=int, default=2)
    p.add_argument("--learning-rate", type=float, default=0.05)
    p.add_argument("--poses", nargs="+", default=["1"])
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--max-time", type=float, default=None)
    p.add_argument("--planners", nargs="+", choices=["plain", "refined", "equal"],
                   default=["plain", "refined", "equal"],
                   help="which of the three planners to run (default: all)")
    p.add_argument("--equal-samples", type=int, default=None,
                   help="K of plain MPPI at equal time, measured earlier (skips the timing search)")
    p.add_argument("--calibrate", action="store_true", help="only time the iterations and print K at equal time")
    args = p.parse_args(argv)
    if args.equal_samples is not None and args.equal_samples < 1:
        raise SystemExit(f"bench_refine: --equal-samples must be >= 1, got {args.equal_samples}")
    wp.config.log_level = wp.LOG_WARNING
    from wmppi.episode import run_episode
    from wmppi.planner import Planner
    from wmppi.task import load_task

    task = load_task(args.task)
    device = wp.get_device(args.device)
    refine = {"steps": args.steps, "learning_rate": args.learning_rate}
    if args.equal_samples is None and ("equal" in args.planners or args.calibrate):
        refined_time = iteration_seconds(task, device, args.samples, refine)
        matched, k = args.samples, args.samples
        while k <= 64 * args.samples:
            if iteration_seconds(task, device, k, None) > refined_time:
                break
            matched = k
            k = int(k * 1.5)
        print(f"task {task.name}, device {device.alias} ({device.name}); refined iteration {refined_time * 1e3:.2f} ms "
              f"at K={args.samples}; plain MPPI at equal planning time: K={matched}\n")
    else:  # given, or not needed by the planners asked for
        matched = args.equal_samples
        print(f"task {task.name}, device {device.alias} ({device.name})"
              + (f"; plain MPPI at equal planning time: K={matched} (--equal-samples)" if matched else "") + "\n")
    if args.calibrate:
        return
    print("| planner | K | pose | success | time to goal [s] mean +- std | planning per step [ms] | "
          "refinement: accepted steps per iteration, mean over every step |")
    print("|---|---|---|---|---|---|---|")
    variants = [(key, name, K, ref) for key, name, K, ref in
                (("plain", "plain", args.samples, None),
                 ("refined", f"refined ({args.steps} steps)", args.samples, refine),
                 ("equal", "plain, equal time", matched, None)) if key in args.planners]
    for _, name, K, ref in variants:
        for pose in args.poses:
            results, accepted, lowered = [], [], []
            for run in range(args.runs):
                planner = Planner(task, pose=pose, samples=K, seed=run, device=device, refine=ref)

                def record(*_, planner=planner):  # after each step, outside its planning time
                    if planner.refiner is not None:
                        d = planner.refine_diagnostics()
                        accepted.append(d.accepted_steps)
                        if np.isfinite(d.cost_before) and d.cost_before > 0.0:
                            lowered.append(1.0 - min(d.cost_after, d.cost_before) / d.cost_before)
                r = run_episode(task, pose=pose, seed=run, device=device, planner=planner, max_time=args.max_time,
                                progress=record)
                results.append(r)
                print(f"  {name} K={K} pose {pose} run {run}: {r.success} {r.time_to_goal}", file=sys.stderr,
                      flush=True)
            ok = [r.time_to_goal for r in results if r.success]
            ttg = f"{np.mean(ok):.2f} +- {np.std(ok):.2f}" if ok else "-"
            plan = np.mean([r.plan_time_mean for r in results]) * 1e3
            # the cost lowered is averaged over the steps whose starting cost is finite and positive
            acc = (f"{np.mean(accepted):.2f}; cost of U* lowered "
                   f"{100 * np.mean(lowered) if lowered else float('nan'):.2f}% (over {len(lowered)} of "
                   f"{len(accepted)} steps; steps accepted in {np.mean(np.array(accepted) > 0) * 100:.0f}%)"
                   ) if accepted else "-"
            print(f"| {name} | {K} | {pose} | {len(ok)}/{len(results)} | {ttg} | {plan:.2f} | {acc} |", flush=True)


if __name__ == "__main__":
    main()
