"""Sharded MPPI scaling: one iteration of push_box with K samples split over G devices.

    python benchmarks/bench_sharded.py --devices cuda:0 cuda:1 [cuda:2 ...] [--samples 65536 262144]

For each K, times the iteration on the first device alone and on the first G devices for G = 1, 2, 4, 8 (as
many as given), and prints the scaling efficiency ``t(1) / (G t(G))``. Each shard holds its own replica of the
model with K/G worlds. ``--devices cpu cpu`` exercises the split on one CPU.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import warp as wp


def build(task, config, devices):
    from wmppi.sharded import ShardedMPPI, shard_sizes
    from wmppi.sim_rollout import task_rollout

    sizes = shard_sizes(config.samples, len(devices))
    rollouts = [task_rollout(task, size, horizon=config.horizon, device=device, randomize_seed=1000 + g)
                for g, (device, size) in enumerate(zip(devices, sizes, strict=True))]
    mppi = ShardedMPPI(config, rollouts, devices)
    mppi.capture()
    return mppi


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--devices", nargs="+", required=True)
    p.add_argument("--samples", type=int, nargs="+", default=[65536, 262144])
    p.add_argument("--repeats", type=int, default=5)
    args = p.parse_args(argv)
    wp.config.log_level = wp.LOG_WARNING
    from wmppi.task import load_task

    task = load_task("push_box")
    names = ", ".join(f"{d} ({wp.get_device(d).name})" for d in dict.fromkeys(args.devices))
    print(f"push_box, {task.simulation.solver}; devices {names}\n")
    print("| K | G | iteration [ms] | iterations/s | scaling efficiency |")
    print("|---|---|---|---|---|")
    counts = [g for g in (1, 2, 4, 8) if g <= len(args.devices)]
    for K in args.samples:
        config = task.mppi_config(samples=K)
        base = None
        for G in counts:
            mppi = build(task, config, args.devices[:G])
            mppi.step()
            times = []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                mppi.step()
                times.append(time.perf_counter() - t0)
            t = float(np.median(times))
            base = base or t
            print(f"| {K} | {G} | {1e3 * t:.2f} | {1 / t:.1f} | {base / (G * t):.2f} |", flush=True)
            del mppi


if __name__ == "__main__":
    main()
