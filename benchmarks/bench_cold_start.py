"""Where a cold start goes: each Warp module a task's first action compiles, its compile time and size.

    python benchmarks/bench_cold_start.py [--tasks push_box] [--device cpu] [--samples 300] [--workers 0]

For each task, a fresh Python process with an empty, private kernel cache builds the planner and the
simulated world, plans one action and steps the world once. It records every module load (wall and process
CPU time [s], whether it compiled), the module's kernels and how many of them were launched, and the size of
what the compile wrote to the cache. Process CPU time is the honest cost on a shared machine; wall time is
what a user waits. ``--workers N`` (N >= 2) preloads the task's modules with N threads first
(:func:`wmppi.prebuild.load_task_modules`); ``--backward`` keeps the adjoints of modules never differentiated.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time

CHILD = r"""
import json, os, sys, time
t_start = time.perf_counter(); c_start = time.process_time()
import warp as wp
import warp._src.context as ctx
wp.config.log_level = wp.LOG_WARNING
wp.config.kernel_cache_dir = {cache!r}
loads, launched = [], set()
original_load = ctx.Module.load
def timed_load(self, device, block_dim=None, *a, **k):
    before = len(self.execs)
    t0, c0 = time.perf_counter(), time.thread_time()
    out = original_load(self, device, block_dim, *a, **k)
    if len(self.execs) > before:
        loads.append(dict(module=self.name, wall=time.perf_counter() - t0, cpu=time.thread_time() - c0,
                          kernels=len(self.kernels)))
    return out
ctx.Module.load = timed_load
for name in ("launch", "launch_tiled"):
    original = getattr(wp, name)
    def recording(kernel, *a, _original=original, **k):
        launched.add((kernel.module.name, kernel.key))
        return _original(kernel, *a, **k)
    setattr(wp, name, recording)
if {backward!r}:
    os.environ["WMPPI_KEEP_BACKWARD"] = "1"
from wmppi.planner import Planner
from wmppi.task import load_task
from wmppi.world import SimulatedWorld
task = load_task({task!r})
t_built = None
if {workers!r} >= 2:
    from wmppi.prebuild import load_task_modules
    load_task_modules(task, device={device!r}, samples={samples}, max_workers={workers!r})
planner = Planner(task, samples={samples}, device={device!r})
world = SimulatedWorld(task, device={device!r})
u = planner.compute_action(world.observe())
world.apply(u)
world.advance()
first = time.perf_counter() - t_start
for entry in loads:
    entry["launched"] = sorted(k for m, k in launched if m == entry["module"])
sizes = {{}}
for root, _, files in os.walk({cache!r}):
    for f in files:
        sizes[os.path.basename(root)] = sizes.get(os.path.basename(root), 0) + os.path.getsize(os.path.join(root, f))
print("RESULT", json.dumps(dict(first=first, cpu=time.process_time() - c_start, loads=loads, sizes=sizes)))
"""


def cold_start(task, device, samples, workers=0, backward=False):
    with tempfile.TemporaryDirectory() as cache:
        code = CHILD.format(cache=cache, task=task, device=device, samples=samples, workers=workers,
                            backward=backward)
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
        wall = time.perf_counter() - t0
    line = [x for x in out.stdout.splitlines() if x.startswith("RESULT ")]
    if out.returncode or not line:
        raise RuntimeError(f"cold start of {task} failed:\n{out.stdout}\n{out.stderr}")
    result = json.loads(line[0][7:])
    result["process_wall"] = wall
    return result


def size_of(module, sizes):
    return sum(v for k, v in sizes.items() if k.startswith(f"wp_{module}_"))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", nargs="+", default=["push_box"])
    p.add_argument("--device", default="cpu")
    p.add_argument("--samples", type=int, default=300)
    p.add_argument("--workers", type=int, default=0, help="threads that preload the task's modules (0: none)")
    p.add_argument("--backward", action="store_true", help="keep every module's adjoints")
    p.add_argument("--json", default=None, help="also write the raw figures here")
    args = p.parse_args(argv)
    results = {}
    for task in args.tasks:
        r = cold_start(task, args.device, args.samples, args.workers, args.backward)
        results[task] = r
        print(f"\n{task} on {args.device}, K={args.samples}, workers {args.workers}, "
              f"backward {'kept' if args.backward else 'off where unused'}: first action and world step "
              f"{r['first']:.1f} s after start ({r['process_wall']:.1f} s with interpreter exit), process CPU "
              f"{r['cpu']:.1f} s")
        print("| module | kernels | launched | compile wall [s] | compile CPU [s] | cache [KiB] |")
        print("|---|---|---|---|---|---|")
        for e in sorted(r["loads"], key=lambda e: -e["cpu"]):
            print(f"| {e['module']} | {e['kernels']} | {len(e['launched'])} | {e['wall']:.2f} | {e['cpu']:.2f} | "
                  f"{size_of(e['module'], r['sizes']) / 1024:.0f} |")
        total_cpu = sum(e["cpu"] for e in r["loads"])
        print(f"| all {len(r['loads'])} modules | {sum(e['kernels'] for e in r['loads'])} | "
              f"{sum(len(e['launched']) for e in r['loads'])} | {sum(e['wall'] for e in r['loads']):.2f} | "
              f"{total_cpu:.2f} | {sum(r['sizes'].values()) / 1024:.0f} |")
        print("launched: " + "; ".join(f"{e['module']}: {', '.join(e['launched'])}" for e in r["loads"]
                                        if len(e["launched"]) < e["kernels"]))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
