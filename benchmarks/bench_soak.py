"""A long run must not drift: N planning steps on the CPU over randomized episodes of every pushing task.

    python benchmarks/bench_soak.py [--steps 10000] [--samples 64] [--episode-steps 100] [--tasks push_box ...]

The tasks take turns, episode by episode (push_box, push_box_diffdrive, push_sphere), each episode in one of the
task's poses with its own seed: a fresh world (its own randomization), the planner's rollout worlds randomized
anew from that seed and its plan reset; one planner per task and pose is built once and reused, so what a long
run could leak or accumulate (graphs, arrays, contact buffers, warnings) does. An episode ends at success or after
``--episode-steps`` steps.

Reports: steps run, episodes, the NaN count (a command, an observed state or a diagnostic cost that is not
finite, or a FloatingPointError; must be 0), samples all bad, the process's resident memory (RSS) at the start
(after the planners are built and have run once), every 1000 steps and at the end, and every warning raised,
once each with its count. Exit status 1 when a NaN was seen.
"""

from __future__ import annotations

import argparse
import collections
import math
import os
import platform
import subprocess
import sys
import time
import warnings

import numpy as np

PUSHING = ("push_box", "push_box_diffdrive", "push_sphere")


def rss_mib() -> float:
    """The process's resident set size [MiB] (``/proc/self/status``'s VmRSS)."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return math.nan


def commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              cwd=os.path.dirname(os.path.abspath(__file__))).stdout.strip() or "unknown"
    except OSError:
        return "unknown"


def main(argv=None) -> int:
    with warnings.catch_warnings():  # restores the warning filters and showwarning afterwards
        return _soak(argv)


def _soak(argv) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=10_000, help="planning steps in all (default 10000)")
    p.add_argument("--samples", type=int, default=64, help="K for every task (default 64)")
    p.add_argument("--episode-steps", type=int, default=100, help="steps per episode at most (default 100)")
    p.add_argument("--device", default="cpu")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--tasks", nargs="+", default=list(PUSHING), choices=PUSHING,
                   help="the pushing tasks (default: every one)")
    args = p.parse_args(argv)
    if args.steps < 1 or args.samples < 2 or args.episode_steps < 1:
        p.error("--steps and --episode-steps must be >= 1, --samples >= 2")

    import warp as wp

    wp.config.quiet = True
    wp.config.log_level = wp.LOG_WARNING
    from wmppi.episode import goal_errors, within_tolerance
    from wmppi.planner import Planner
    from wmppi.task import load_task
    from wmppi.world import SimulatedWorld

    caught = collections.Counter()

    def record(message, category, filename, lineno, file=None, line=None):
        caught[f"{category.__name__}: {message}"] += 1

    warnings.showwarning = record
    warnings.simplefilter("always")

    tasks = {name: load_task(name) for name in args.tasks}
    planners = {}
    for name, task in tasks.items():
        for pose in task.poses:
            planner = Planner(task, pose=pose, samples=args.samples, seed=args.seed, device=args.device)
            planner.compute_action(SimulatedWorld(task, pose=pose, device=args.device).observe())
            planners[name, pose] = planner
    episodes = [(name, pose) for name in args.tasks for pose in tasks[name].poses]
    rss_start = rss_mib()
    print(f"soak: {args.steps} steps, K={args.samples}, episodes of at most {args.episode_steps} steps over "
          f"{', '.join(f'{n} pose {p}' for n, p in episodes)}; device {args.device}, {platform.processor() or '?'}, "
          f"{os.cpu_count()} CPUs, load {os.getloadavg()[0]:.2f}; commit {commit()}", flush=True)
    print(f"RSS at start (planners built, one step each): {rss_start:.1f} MiB", flush=True)

    steps = nan = all_bad = successes = 0
    count = collections.Counter()
    rss_trace = [(0, rss_start)]
    t0 = time.perf_counter()
    episode = 0
    while steps < args.steps:
        name, pose = episodes[episode % len(episodes)]
        task, planner = tasks[name], planners[name, pose]
        seed = args.seed + 1 + episode
        world = SimulatedWorld(task, pose=pose, seed=seed, device=args.device)  # a fresh, randomized world
        planner.sim.randomize(seed, enabled=task.world_randomization)
        planner.mppi.reset()
        count[name] += 1
        for _ in range(min(args.episode_steps, args.steps - steps)):
            state = world.observe()
            try:
                command = planner.compute_action(state)
            except FloatingPointError:
                nan += 1
                break
            if not np.all(np.isfinite(command)):
                nan += 1
                break
            d = planner.diagnostics()
            nan += int(not math.isfinite(d.min_cost))
            all_bad += int(d.all_bad)
            world.apply(command)
            world.advance()
            after = world.observe()
            nan += int(not (np.all(np.isfinite(after.joint_q)) and np.all(np.isfinite(after.joint_qd))))
            steps += 1
            if steps % 1000 == 0:
                rss_trace.append((steps, rss_mib()))
                print(f"  {steps} steps, {episode + 1} episodes, {time.perf_counter() - t0:.0f} s, "
                      f"RSS {rss_trace[-1][1]:.1f} MiB, NaN {nan}", flush=True)
            if within_tolerance(task, *goal_errors(task, pose, world.pose_of(task.success.actor))):
                successes += 1
                break
        episode += 1
    rss_end = rss_mib()
    trace = rss_trace + [(steps, rss_end)] * (rss_trace[-1][0] != steps)
    wall = time.perf_counter() - t0
    print(f"steps {steps}, episodes {episode} ({', '.join(f'{n} {c}' for n, c in count.items())}), "
          f"reached the goal {successes}, {wall:.0f} s ({1e3 * wall / steps:.1f} ms per step)")
    print(f"NaN count: {nan}")
    print(f"iterations with every sample bad: {all_bad}")
    print(f"RSS: start {rss_start:.1f} MiB, end {rss_end:.1f} MiB, change {rss_end - rss_start:+.1f} MiB; "
          f"trace {', '.join(f'{s}: {r:.1f}' for s, r in trace)}")
    print(f"warnings: {sum(caught.values())}" + "".join(f"\n  {n} x {m}" for m, n in caught.items()))
    return 1 if nan else 0


if __name__ == "__main__":
    sys.exit(main())
