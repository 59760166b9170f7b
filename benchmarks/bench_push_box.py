"""push_box in closed loop: success, simulated time to goal and planning time, with the rollout alone.

    python benchmarks/bench_push_box.py [--device cuda] [--samples 300 1024] [--poses 1 2] [--runs 3]

Each run is an episode with its own seed: fresh randomization of the world and of the rollout worlds.
Prints a Markdown table. The rollout-alone time is one horizon of the K worlds (reset, T steps with their
substeps, costs) replayed from its own captured graph, on the same device in the same process.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import numpy as np
import warp as wp


def rollout_alone_ms(planner, repeats=20):
    m = planner.mppi
    body = lambda: planner.rollout.rollout(m.controls, m.step_costs, m.terminal_costs)  # noqa: E731
    body()
    with wp.ScopedCapture(device=planner.device) as cap:
        body()
    times = []
    for _ in range(repeats):
        wp.synchronize_device(planner.device)
        t0 = time.perf_counter()
        wp.capture_launch(cap.graph)
        wp.synchronize_device(planner.device)
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times))


def iteration_ms(planner, repeats=20):
    state = planner.sim.initial_state
    times = []
    for _ in range(repeats + 2):
        t0 = time.perf_counter()
        planner.compute_action(state)
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times[2:]))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="push_box")
    p.add_argument("--device", default=None)
    p.add_argument("--samples", type=int, nargs="+", default=[64, 128])
    p.add_argument("--poses", nargs="+", default=["1", "2"])
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--max-time", type=float, default=None)
    args = p.parse_args(argv)
    wp.config.log_level = wp.LOG_WARNING
    from wmppi.episode import run_episode
    from wmppi.planner import Planner
    from wmppi.task import load_task

    task = load_task(args.task)
    device = wp.get_device(args.device)
    name = device.name if device.is_cuda else f"CPU {platform.machine()}, {os.cpu_count()} cores"
    print(f"task {task.name}, solver {task.simulation.solver} x{task.simulation.substeps} substeps, "
          f"device {device.alias} ({name}), warp {wp.__version__}\n")
    print("| K | pose | runs | success | time to goal [s] mean +- std | planning per step [ms] | "
          "iteration alone [ms] | rollout alone [ms] |")
    print("|---|---|---|---|---|---|---|---|")
    for K in args.samples:
        probe = Planner(task, samples=K, device=device)
        roll = rollout_alone_ms(probe)
        it = iteration_ms(probe)
        del probe
        for pose in args.poses:
            results = []
            for run in range(args.runs):
                r = run_episode(task, pose=pose, samples=K, seed=run, device=device, max_time=args.max_time)
                results.append(r)
                print(f"  K={K} pose {pose} run {run}: {'success' if r.success else 'failure'} "
                      f"t={r.time_to_goal} d={r.final_distance:.3f} yaw={r.final_yaw_error:.3f} "
                      f"plan {r.plan_time_mean * 1e3:.2f} ms", file=sys.stderr, flush=True)
            ok = [r.time_to_goal for r in results if r.success]
            ttg = f"{np.mean(ok):.2f} +- {np.std(ok):.2f}" if ok else "-"
            plan = np.mean([r.plan_time_mean for r in results]) * 1e3
            print(f"| {K} | {pose} | {len(results)} | {len(ok)}/{len(results)} | {ttg} | {plan:.2f} | {it:.2f} | "
                  f"{roll:.2f} |", flush=True)


if __name__ == "__main__":
    main()
