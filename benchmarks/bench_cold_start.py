"""Where a cold start goes: each Warp module a task's first action compiles, its compile time and size.

    python benchmarks/bench_cold_start.py [--tasks push_box] [--device cpu] [--samples 300] [--threads 1 2]

For each task, a fresh Python process with an empty, private kernel cache builds the planner and the
simulated world, plans one action and steps the world once. It records every module load (wall and process
CPU time [s], whether it compiled), the module's kernels and how many of them were launched, and the size of
what the compile wrote to the cache. Process CPU time is the honest cost on a shared machine; wall time is
what a user waits. ``--threads 1 2`` then unloads those modules and compiles them again into an empty cache
with ``wp.force_load(max_workers=N)``, N threads at a time: what compiling independent modules in parallel gains.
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
from wmppi.planner import Planner
from wmppi.task import load_task
from wmppi.world import SimulatedWorld
task = load_task({task!r})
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
cpu_first = time.process_time() - c_start
recompile = {{}}
ctx.Module.load = original_load
modules = [ctx.user_modules[e["module"]] for e in loads]
for n in {threads!r}:  # the same modules again, into an empty cache, n threads at a time
    wp.config.kernel_cache_dir = os.path.join({cache!r}, f"threads{{n}}")
    os.makedirs(wp.config.kernel_cache_dir)
    for m in modules:
        m.unload()
    t0, c0 = time.perf_counter(), time.process_time()
    wp.force_load(device={device!r}, modules=modules, max_workers=n)
    recompile[n] = dict(wall=time.perf_counter() - t0, cpu=time.process_time() - c0)
print("RESULT", json.dumps(dict(first=first, cpu=cpu_first, loads=loads, sizes=sizes, recompile=recompile)))
"""


def cold_start(task, device, samples, threads=()):
    with tempfile.TemporaryDirectory() as cache:
        code = CHILD.format(cache=cache, task=task, device=device, samples=samples, threads=list(threads))
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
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
    p.add_argument("--threads", type=int, nargs="*", default=[],
                   help="then compile the same modules again into an empty cache with each of these thread counts")
    p.add_argument("--json", default=None, help="also write the raw figures here")
    args = p.parse_args(argv)
    results = {}
    for task in args.tasks:
        r = cold_start(task, args.device, args.samples, args.threads)
        results[task] = r
        print(f"\n{task} on {args.device}, K={args.samples}: first action and world step "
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
        for n, t in r["recompile"].items():
            print(f"the same {len(r['loads'])} modules into an empty cache with {n} thread(s): {t['wall']:.1f} s wall, "
                  f"{t['cpu']:.1f} s process CPU")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
