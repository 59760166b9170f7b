"""Where one planning iteration's time goes on a GPU: every kernel and memset, grouped by who launches it.

    python benchmarks/profile_iteration.py --device cuda:0 --task push_box --samples 1024 [--variants ...]
    python benchmarks/profile_iteration.py --count --device cpu --tasks push_box pick \
        --variants default newton:xpbd.fused=false

One iteration is launched eagerly under Warp's CUDA activity timer (``wp.ScopedTimer(cuda_filter=
wp.TIMING_ALL)``), which records the device time of each kernel and memset. The same iteration replayed
from its captured graph is timed as well. Their difference, divided by the number of graph nodes, is the
cost a node adds beyond its own execution (launch latency and the gaps between dependent nodes): when it
dominates, the iteration is latency-bound and only fewer nodes make it faster. Prints a Markdown table per
case: the nodes and device time of the solver (Newton), the collision pipeline, and the planner's own
kernels (wmppi), then the ten most expensive kernels.

``--count`` runs on any device: it counts the launches, copies and memsets of one eager iteration (each is a
node of the captured graph), per kernel, without timing them.
"""

from __future__ import annotations

import argparse
import collections
import re
import sys
from pathlib import Path

import warp as wp

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_planner import parse_variant, replay_ms, switches, with_simulation  # noqa: E402


def kernel_key(name: str) -> str:
    """A timing result's name (``forward kernel KEY_HASH``) -> the kernel's key; other activities unchanged."""
    for prefix in ("forward kernel ", "backward kernel "):
        if name.startswith(prefix):
            return re.sub(r"_[0-9a-f]{6,}$", "", name[len(prefix):])
    return name


def kernel_owners() -> dict[str, str]:
    """Every kernel key of wmppi and of Newton's collision pipeline -> the part it belongs to."""
    import importlib
    import pkgutil

    import newton._src.geometry as collision

    import wmppi
    import wmppi.kernels

    owners = {}
    for package, owner in ((collision, "newton collision"), (wmppi.kernels, "wmppi"), (wmppi, "wmppi")):
        for info in pkgutil.iter_modules(package.__path__):
            try:
                module = importlib.import_module(f"{package.__name__}.{info.name}")
            except ImportError:
                continue
            for value in vars(module).values():  # defined here, not imported (FusedXPBD imports Newton's)
                if isinstance(value, wp.Kernel) and value.func.__module__.startswith(package.__name__):
                    owners.setdefault(value.key, owner)
    return owners


def owner_of(name: str, owners: dict[str, str]) -> str:
    """Which part of the iteration launched the activity ``name``."""
    if not name.startswith(("forward kernel", "backward kernel", "builtin kernel")):
        return "memset/copy"
    return owners.get(kernel_key(name), "newton solver")


def profile(planner, device, replays):
    m = planner.mppi
    m.launch_iteration()  # warm: every module loaded
    wp.synchronize_device(device)
    with wp.ScopedTimer("iteration", print=False, synchronize=True, cuda_filter=wp.TIMING_ALL) as timer:
        m.launch_iteration()
    graph_ms = replay_ms(device, m._graph, replays)
    return timer.timing_results, graph_ms


def count_nodes(planner) -> collections.Counter:
    """Launches, copies and memsets of one eager ``launch_iteration``, by kernel key (``copy``, ``memset``)."""
    planner.mppi.launch_iteration()  # warm: buffers that are made once exist
    return count_launches(planner.mppi.launch_iteration)


def count_launches(work) -> collections.Counter:
    """Launches, copies and memsets that ``work()`` issues (each one node of a captured graph), by kernel key."""
    counts = collections.Counter()
    originals = {"launch": wp.launch, "launch_tiled": wp.launch_tiled, "copy": wp.copy}
    methods = {name: getattr(wp.array, name) for name in ("zero_", "fill_")}  # assign goes through wp.copy

    def counted(name, f, key=None):
        def wrapper(*args, **kwargs):
            kernel = kwargs.get("kernel", args[0] if args else None)
            counts[key or getattr(kernel, "key", name)] += 1
            return f(*args, **kwargs)
        return wrapper
    try:
        for name, f in originals.items():
            setattr(wp, name, counted(name, f, "copy" if name == "copy" else None))
        for name, f in methods.items():
            setattr(wp.array, name, counted(name, f, "memset"))
        work()
    finally:
        for name, f in originals.items():
            setattr(wp, name, f)
        for name, f in methods.items():
            setattr(wp.array, name, f)
    return counts


def print_counts(args) -> None:
    from wmppi.planner import Planner
    from wmppi.task import load_task

    device = wp.get_device(args.device)
    print(f"device {device.alias}, warp {wp.__version__}: nodes of one iteration (launches, copies, memsets)\n")
    print("| task | variant | K | nodes | most frequent |")
    print("|---|---|---|---|---|")
    for task_name in args.tasks:
        for variant, fields in map(parse_variant, args.variants):
            for K in args.samples:
                with switches(fields):
                    planner = Planner(with_simulation(load_task(task_name), fields, variant), samples=K, device=device)
                    counts = count_nodes(planner)
                top = ", ".join(f"{k} {n}" for k, n in counts.most_common(4))
                print(f"| {task_name} | {variant} | {K} | {sum(counts.values())} | {top} |", flush=True)
                planner = None


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--device", default="cuda:0")
    p.add_argument("--tasks", nargs="+", default=["push_box"])
    p.add_argument("--samples", type=int, nargs="+", default=[1024])
    p.add_argument("--variants", nargs="+", default=["default"], help="NAME:FIELD=VALUE,... (see bench_planner)")
    p.add_argument("--replays", type=int, default=20)
    p.add_argument("--top", type=int, default=10)
    p.add_argument("--count", action="store_true", help="count the nodes of one iteration (any device), no timing")
    args = p.parse_args(argv)
    wp.config.log_level = wp.LOG_WARNING
    if args.count:
        print_counts(args)
        return
    device = wp.get_device(args.device)
    if not device.is_cuda:
        raise SystemExit(f"profile_iteration: --device {args.device}: CUDA activity timing needs a CUDA device")
    from wmppi.planner import Planner
    from wmppi.task import load_task

    ours = kernel_owners()
    print(f"device {device.alias} ({device.name}), warp {wp.__version__}\n")
    for task_name in args.tasks:
        for variant, fields in map(parse_variant, args.variants):
            for K in args.samples:
                with switches(fields):
                    planner = Planner(with_simulation(load_task(task_name), fields, variant), samples=K, device=device)
                    results, graph_ms = profile(planner, device, args.replays)
                groups = collections.defaultdict(lambda: [0, 0.0])
                kernels = collections.defaultdict(lambda: [0, 0.0])
                for r in results:
                    g = groups[owner_of(r.name, ours)]
                    g[0] += 1
                    g[1] += r.elapsed
                    k = kernels[kernel_key(r.name)]
                    k[0] += 1
                    k[1] += r.elapsed
                nodes = len(results)
                busy = sum(r.elapsed for r in results)
                print(f"### {task_name}, {variant}, K = {K}, T = {planner.config.horizon}\n")
                print(f"graph replay {graph_ms:.3f} ms; {nodes} nodes whose own device time sums to {busy:.3f} ms; "
                      f"{1e3 * (graph_ms - busy) / max(nodes, 1):.2f} us per node beyond its execution\n")
                print("| launched by | nodes | device time [ms] | share of the replay |")
                print("|---|---|---|---|")
                for owner, (count, ms) in sorted(groups.items(), key=lambda kv: -kv[1][1]):
                    print(f"| {owner} | {count} | {ms:.3f} | {100 * ms / graph_ms:.0f}% |")
                print(f"| (between nodes) | | {graph_ms - busy:.3f} | {100 * (graph_ms - busy) / graph_ms:.0f}% |\n")
                print("| kernel | launches | device time [ms] | mean [us] |")
                print("|---|---|---|---|")
                for name, (count, ms) in sorted(kernels.items(), key=lambda kv: -kv[1][1])[: args.top]:
                    print(f"| {name} | {count} | {ms:.3f} | {1e3 * ms / count:.1f} |")
                print(flush=True)
                planner = None


if __name__ == "__main__":
    main()
