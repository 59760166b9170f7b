"""Planning steps per second on the CPU: one process against the sample-sharded planner on worker processes.

    python benchmarks/bench_cpu_workers.py [--task push_box] [--samples 300] [--workers 1 2] [--steps 30] [--rounds 3]

Each configuration plans ``--steps`` closed-loop steps of the task (the world stepped with each command), in
rounds that take the configurations in turn, so a machine whose load changes meets each about equally. Prints
per round and configuration the mean planning time [ms], steps/s, the parent's CPU time per step (a worker
planner's parent mostly waits) and the busiest worker's CPU time per rollout. On a CPU shared with other work
the wall-clock rate says little; the CPU times bound the rate each configuration reaches with a core per
process. ``workers 0`` is :class:`wmppi.planner.Planner` in this process.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def plan_steps(planner, task, steps, seed):
    from wmppi.world import SimulatedWorld

    world = SimulatedWorld(task, seed=seed, device="cpu")
    times, workers = [], []
    c0 = time.process_time()
    for _ in range(steps):
        state = world.observe()
        t0 = time.perf_counter()
        u = planner.compute_action(state)
        times.append(time.perf_counter() - t0)
        workers.append(max(getattr(getattr(planner, "mppi", None), "worker_seconds", None) or [0.0]))
        world.apply(u)
        world.advance()
    return np.array(times), (time.process_time() - c0) / steps, float(np.mean(workers))


def episodes(task, samples, workers, runs):
    """Closed-loop success per pose with the worker planner (the task's success criterion and time limit)."""
    from wmppi.cpu_workers import WorkerPlanner
    from wmppi.episode import run_episode

    print(f"{task.name}, K={samples}, {workers} workers: closed-loop episodes, seeds 0..{runs - 1}")
    print("| pose | success | time to goal [s] (mean of successes) | planning per step [ms] |")
    print("|---|---|---|---|")
    for pose in task.poses:
        results = []
        for seed in range(runs):
            with WorkerPlanner(task, workers=workers, pose=pose, samples=samples, seed=seed) as planner:
                results.append(run_episode(task, pose=pose, seed=seed, device="cpu", planner=planner))
        goals = [r.time_to_goal for r in results if r.success]
        print(f"| {pose} | {len(goals)}/{runs} | {np.mean(goals) if goals else float('nan'):.2f} | "
              f"{1e3 * np.mean([r.plan_time_mean for r in results]):.1f} |", flush=True)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="push_box")
    p.add_argument("--samples", type=int, default=300)
    p.add_argument("--workers", type=int, nargs="+", default=[0, 2])
    p.add_argument("--steps", type=int, default=30)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--episodes", type=int, default=0,
                   help="instead: this many closed-loop episodes per pose (seeds 0..N-1) with the largest --workers")
    args = p.parse_args(argv)
    import os

    import warp as wp

    wp.config.log_level = wp.LOG_WARNING
    from wmppi.cpu_workers import WorkerPlanner
    from wmppi.planner import Planner
    from wmppi.task import load_task

    task = load_task(args.task)
    if args.episodes:
        return episodes(task, args.samples, max(args.workers), args.episodes)
    planners = {}
    for n in args.workers:
        planners[n] = (Planner(task, samples=args.samples, device="cpu") if n == 0 else
                       WorkerPlanner(task, workers=n, samples=args.samples))
        plan_steps(planners[n], task, 2, 0)  # warm
    load = os.getloadavg()[0]
    print(f"{args.task}, K={args.samples}, {os.cpu_count()} CPU cores, load average {load:.1f} at the start")
    print("| round | workers | planning [ms] (mean) | steps/s | parent CPU per step [ms] | busiest worker's CPU "
          "per step [ms] |")
    print("|---|---|---|---|---|---|")
    rates = {n: [] for n in args.workers}
    cpu_bound = {n: [] for n in args.workers}
    for r in range(args.rounds):
        for n, planner in planners.items():
            times, cpu, worker = plan_steps(planner, task, args.steps, r)
            rates[n].append(1.0 / times.mean())
            cpu_bound[n].append(cpu + worker)
            print(f"| {r} | {n or 'one process'} | {1e3 * times.mean():.1f} | {1.0 / times.mean():.1f} | "
                  f"{1e3 * cpu:.1f} | {1e3 * worker:.1f} |", flush=True)
    print(f"load average {os.getloadavg()[0]:.1f} at the end")
    for n in args.workers:
        print(f"workers {n or 'none (one process)'}: best round {max(rates[n]):.1f} steps/s, "
              f"median {np.median(rates[n]):.1f}; with a core each (parent CPU + busiest worker's CPU per step): "
              f"{1.0 / np.median(cpu_bound[n]):.1f} steps/s")
    for planner in planners.values():
        getattr(planner, "close", lambda: None)()


if __name__ == "__main__":
    main()
