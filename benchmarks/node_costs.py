"""What one graph node of each kernel costs inside a captured graph, launched in a dependent chain.

    python benchmarks/node_costs.py --device cuda:0 --task pick --samples 1024 --variants t6:mppi.horizon=6
    python benchmarks/node_costs.py --device cuda:0 --task pick --match solve_ apply_ --chain 200

One planning iteration is launched eagerly while every ``wp.launch`` is also recorded as a command (Warp's
``record_cmd``) with the arguments it had. For each kernel key (the first launch of it; ``--match`` filters by
substring) a graph of ``--chain`` launches of that command, one after another on one stream, is captured and
replayed; the replay's time over the chain's length is what a node of that kernel adds to a critical path:
its execution plus the gap between dependent nodes. An empty kernel over the same number of threads as the
largest recorded launch gives the floor of a node that does nothing. The repeated launches read what the
previous one wrote (solves add to their deltas again, an application applies zeros), which changes values, not
work: every kernel here does the same arithmetic whatever the values.

On a CPU (no graphs) it times each launch alone, which checks the script, not a GPU's figures. Prints a
Markdown table per variant: kernel, threads, launches in one iteration, microseconds a node.
"""

from __future__ import annotations

import argparse
import collections
import sys
import time
from pathlib import Path

import warp as wp

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_planner import parse_variant, switches, with_simulation  # noqa: E402
from profile_iteration import count_launches  # noqa: E402


@wp.kernel
def empty_node(x: wp.array(dtype=float)):
    """Does nothing: the floor of a node."""
    tid = wp.tid()
    if tid < 0:
        x[0] = 0.0


def record_launches(work) -> tuple[dict, collections.Counter]:
    """The first launch of each kernel key that ``work()`` issues, as (command, threads), and how many launches
    of each (``profile_iteration.count_launches``'s counts, copies and memsets included)."""
    first = {}
    original = wp.launch

    def recording(kernel, dim, *args, **kwargs):
        if kernel.key not in first and not kwargs.get("record_cmd"):
            threads = 1
            for d in (dim,) if isinstance(dim, int) else dim:
                threads *= int(d)
            first[kernel.key] = (original(kernel, dim, *args, **{**kwargs, "record_cmd": True}), threads)
        return original(kernel, dim, *args, **kwargs)

    wp.launch = recording
    try:
        counts = count_launches(work)  # wraps the recording launch: one pass does both
    finally:
        wp.launch = original
    return first, counts


def chain_us(device, launch, chain: int, replays: int) -> float:
    """Microseconds a node of ``launch()`` adds to a dependent chain in a replayed graph (on a CPU, where there
    are no graphs, a launch's own time)."""
    if device.is_cuda:
        with wp.ScopedCapture(device=device, force_module_load=False) as capture:
            for _ in range(chain):
                launch()
        run = lambda: wp.capture_launch(capture.graph)  # noqa: E731
    else:
        def run():
            for _ in range(chain):
                launch()
    run()  # warm
    wp.synchronize_device(device)
    t0 = time.perf_counter()
    for _ in range(replays):
        run()
    wp.synchronize_device(device)
    return (time.perf_counter() - t0) / (replays * chain) * 1e6


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--device", default="cuda:0")
    p.add_argument("--task", default="pick")
    p.add_argument("--samples", type=int, default=1024)
    p.add_argument("--variants", nargs="+", default=["default"], help="NAME:FIELD=VALUE,... (see bench_planner)")
    p.add_argument("--match", nargs="+", default=[], help="time only kernel keys containing one of these")
    p.add_argument("--chain", type=int, default=100, help="nodes in each timed graph")
    p.add_argument("--replays", type=int, default=20)
    args = p.parse_args(argv)
    for name in ("samples", "chain", "replays"):
        if getattr(args, name) < 1:
            raise SystemExit(f"node_costs: --{name} must be >= 1, got {getattr(args, name)}")
    wp.config.quiet = True
    from wmppi.planner import Planner
    from wmppi.task import load_task

    device = wp.get_device(args.device)
    for variant, fields in map(parse_variant, args.variants):
        with switches(fields):
            planner = Planner(with_simulation(load_task(args.task), fields, variant), samples=args.samples,
                              device=device, capture=False)
            planner.mppi.launch_iteration()  # warm: buffers made once exist
            first, counts = record_launches(planner.mppi.launch_iteration)
            wp.synchronize_device(device)
            print(f"\n{device.name}, task {args.task}, variant {variant}, K = {args.samples}: a node's cost in a "
                  f"chain of {args.chain}, {args.replays} replays\n")
            print("| kernel | threads | launches an iteration | us a node |\n|---|---|---|---|")
            largest = max(n for _, n in first.values())
            scratch = wp.zeros(1, dtype=float, device=device)
            floor = chain_us(device, lambda: wp.launch(empty_node, dim=largest, inputs=[scratch], device=device),
                             args.chain, args.replays)
            print(f"| (empty kernel) | {largest} | - | {floor:.2f} |")
            keys = [k for k in first if not args.match or any(m in k for m in args.match)]
            if not keys:
                raise SystemExit(f"node_costs: --match {' '.join(args.match)}: no kernel of the iteration matches "
                                 f"(its kernels: {', '.join(sorted(counts))})")
            for key in sorted(keys, key=lambda k: -counts[k]):
                cmd, n = first[key]
                us = chain_us(device, cmd.launch, args.chain, args.replays)
                print(f"| {key} | {n} | {counts[key]} | {us:.2f} |", flush=True)
            planner = None


if __name__ == "__main__":
    main()
