"""Start-up time: from process start to the first action of a task, with a warm and a cold kernel cache.

    python benchmarks/bench_startup.py [--tasks push_box ...] [--device cuda] [--samples K] [--no-cold]

Runs a fresh Python process that builds the planner and the world and computes one action, and times it
from the outside (interpreter start included) to the line that prints the action, and to the process's exit.
The cold run points Warp at an empty kernel cache.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

CHILD = """
import warp as wp
wp.config.log_level = wp.LOG_WARNING
if {cache!r}:
    wp.config.kernel_cache_dir = {cache!r}
from wmppi.planner import Planner
from wmppi.task import load_task
from wmppi.world import SimulatedWorld
task = load_task({task!r})
planner = Planner(task, samples={samples}, device={device!r})
world = SimulatedWorld(task, device={device!r})
u = planner.compute_action(world.observe())
print("first action", u, flush=True)
"""


def run(task, device, samples, cache) -> tuple[float, float]:
    """Seconds from process start to the first action's line on its output, and to the process's exit."""
    code = CHILD.format(task=task, device=device, samples=samples, cache=cache)
    t0 = time.perf_counter()
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = None
    for line in child.stdout:
        if line.startswith("first action") and first is None:
            first = time.perf_counter() - t0
    err = child.stderr.read()
    child.wait()
    exit_s = time.perf_counter() - t0
    if child.returncode or first is None:
        raise RuntimeError(f"{task}: the child failed (exit {child.returncode}):\n{err}")
    return first, exit_s


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", nargs="+", default=["push_box"])
    p.add_argument("--device", default=None)
    p.add_argument("--samples", type=int, default=None, help="K (default: each task's)")
    p.add_argument("--no-cold", action="store_true", help="time the warm cache only")
    args = p.parse_args(argv)
    for task in args.tasks:
        label = f"{task}, K={args.samples or 'the task'}'s, device {args.device or 'default'}: first action after"
        first = run(task, args.device, args.samples, "")  # fills the default cache where it lacks a module
        warm = min(run(task, args.device, args.samples, "") for _ in range(2))
        print(f"{label} {warm[0]:.2f} s with a warm kernel cache ({warm[1]:.2f} s to the process's exit; the first "
              f"of three runs: {first[0]:.2f} s)", flush=True)
        if not args.no_cold:
            with tempfile.TemporaryDirectory() as cold:
                cold_s = run(task, args.device, args.samples, os.path.join(cold, "cache"))
            print(f"{label} {cold_s[0]:.2f} s with a cold one ({cold_s[1]:.2f} s to the process's exit)", flush=True)


if __name__ == "__main__":
    main()
