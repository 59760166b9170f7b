"""How much a busy second core slows a CPU planner pinned to the first: is this machine's second core its own?

    python benchmarks/bench_second_core.py [--task push_box] [--samples 128] [--iterations 50] [--rounds 4]

A planner pinned to the first core of this process's affinity plans ``--iterations`` steps, alternately with the
last core idle and with a pure-Python busy loop pinned there (a process that touches no memory to speak of).
Printed per round: iterations/s and the planning thread's CPU time over wall time. On a machine whose cores are
independent the two rates agree; where they do not (a virtual machine's vCPUs sharing a physical core, say), any
second process, a browser included, slows the planner though it never runs on its core.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--task", default="push_box")
    p.add_argument("--samples", type=int, default=128)
    p.add_argument("--iterations", type=int, default=50)
    p.add_argument("--rounds", type=int, default=4, help="pairs of rounds: idle, then busy")
    args = p.parse_args(argv)
    cores = sorted(os.sched_getaffinity(0))
    if len(cores) < 2:
        p.error("needs at least two cores")
    os.sched_setaffinity(0, {cores[0]})
    import warp as wp

    wp.config.log_level = wp.LOG_WARNING
    from wmppi.planner import Planner
    from wmppi.task import load_task
    from wmppi.world import SimulatedWorld

    task = load_task(args.task)
    planner = Planner(task, samples=args.samples, device="cpu")
    world = SimulatedWorld(task, device="cpu")
    for _ in range(5):
        planner.compute_action(world.observe())
    print(f"{args.task}, K={args.samples}, planner on core {cores[0]}, busy loop on core {cores[-1]}")
    rates = {"idle": [], "busy": []}
    for i in range(2 * args.rounds):
        busy = None
        if i % 2:
            busy = subprocess.Popen(["taskset", "-c", str(cores[-1]), sys.executable, "-c", "while True: pass"])
            time.sleep(0.3)
        try:
            wall, cpu = time.perf_counter(), time.thread_time()
            for _ in range(args.iterations):
                planner.compute_action(world.observe())
            wall, cpu = time.perf_counter() - wall, time.thread_time() - cpu
        finally:
            if busy is not None:
                busy.kill()
                busy.wait()
        label = "busy" if busy is not None else "idle"
        rates[label].append(args.iterations / wall)
        print(f"second core {label}: {args.iterations / wall:.1f} it/s, planning thread on the CPU {cpu / wall:.2f}",
              flush=True)
    ratios = [b / a for a, b in zip(rates["idle"], rates["busy"], strict=True)]
    print("busy / idle per pair: " + ", ".join(f"{r:.3f}" for r in ratios))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
