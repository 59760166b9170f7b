"""A trial's episodes one after another: a planner and a world built for each episode, or built once a pose and
reset for the next seed (what ``wmppi tune``'s trials do).

    python benchmarks/bench_trial_episodes.py [--task push_box] [--episodes 3] [--device cpu] [--max-time S]
        [--samples K]

Prints, per way and in all: the wall time of the episodes' setup (building, or resetting) and of the whole
episodes, and checks that both ways ran the same episodes (the same steps and path).
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--task", default="push_box")
    p.add_argument("--episodes", type=int, default=3, help="episodes per pose")
    p.add_argument("--device", default=None)
    p.add_argument("--samples", type=int, default=None)
    p.add_argument("--max-time", type=float, default=None, help="an episode's limit [s] (default: the task's)")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)

    import warp as wp

    wp.config.log_level = wp.LOG_WARNING
    from wmppi.episode import run_episode
    from wmppi.task import load_task
    from wmppi.tune.trial import episode_pair

    task = load_task(args.task)
    device = wp.get_device(args.device)
    paths, walls = {}, {}
    for way in ("built each episode", "reset each episode"):
        setup = total = 0.0
        built = {}
        for i in range(args.episodes):
            for pose in task.poses:
                seed = args.seed + i
                t0 = time.perf_counter()
                if way.startswith("built"):
                    built = {}  # nothing kept: a new pair every episode
                planner, world = episode_pair(built, task, pose, seed=seed, samples=args.samples, device=device)
                wp.synchronize_device(device)
                t1 = time.perf_counter()
                r = run_episode(task, pose=pose, seed=seed, max_time=args.max_time, planner=planner, world=world)
                t2 = time.perf_counter()
                setup, total = setup + t1 - t0, total + t2 - t0
                paths.setdefault((pose, seed), []).append(r.path)
                print(f"{way}: pose {pose} seed {seed}: setup {t1 - t0:.2f} s, episode {t2 - t1:.2f} s "
                      f"({r.steps} steps, {'success' if r.success else 'failure'})", flush=True)
        walls[way] = (setup, total)
    same = all(len(v) == 2 and v[0].shape == v[1].shape and np.array_equal(v[0], v[1]) for v in paths.values())
    n = args.episodes * len(task.poses)
    print(f"\n{task.name} on {device.alias} ({device.name}), K = {args.samples or task.mppi_config().samples}, "
          f"{n} episodes each way; the same episodes both ways: {same}")
    for way, (setup, total) in walls.items():
        print(f"  {way}: setup {setup:.2f} s ({setup / n:.2f} s an episode), in all {total:.2f} s")
    (_, built_total), (_, reset_total) = walls.values()
    print(f"  reset / built: in all {reset_total / built_total:.3f}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
