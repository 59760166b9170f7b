"""What watching costs: planning iterations/s with the viewer off, with traces on, and with a recording on.

    python benchmarks/bench_viewer.py [--device cpu] [--tasks push_box pick] [--samples 128] [--steps 20]
                                      [--rounds 3] [--traces 32] [--record mp4]

Per task, three closed loops run side by side on their own worlds, interleaved step by step (so a shared CPU's
load falls on all three alike): ``off`` (a planner without traces), ``traces`` (a planner keeping ``--traces``
rollouts, read back with ``trace_frame()`` each step) and ``record`` (the same, drawn each step into a recording
of ``--record``'s format). Planning time is ``compute_action`` plus the trace read; the recording's own time per
frame (drawing, off-screen rendering, encoding) is timed apart. Prints a Markdown table: the median over rounds
(``--steps`` steps each) of the iterations/s, the ratio to ``off`` and the recording's ms per frame.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import warp as wp


def trace_work_ms(planner, reps: int = 50) -> float:
    """ms per iteration of what traces add: the rollout's T position records, the gathers, the host copy, the read."""
    from wmppi.kernels import traces as trace_kernels

    r = planner.rollout
    sim = r.sim
    t0 = time.perf_counter()
    for _ in range(reps):
        for t in range(r.traces.shape[2]):
            wp.launch(trace_kernels.record_positions, dim=r.traces.shape[:2],
                      inputs=[sim.state.body_q, sim.bodies_per_world, r._trace_index, t, r.traces], device=sim.device)
        planner.traces.enqueue()
        wp.synchronize_device(sim.device)
        planner.trace_frame()
    return 1e3 * (time.perf_counter() - t0) / reps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--tasks", nargs="+", default=["push_box", "pick"])
    ap.add_argument("--samples", type=int, default=128)
    ap.add_argument("--steps", type=int, default=20, help="planning steps per loop and round")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--traces", type=int, default=32)
    ap.add_argument("--record", default="mp4", help="recording format (an extension of wmppi run --record)")
    ap.add_argument("--modes", nargs="+", default=["off", "traces", "record"], choices=["off", "traces", "record"])
    args = ap.parse_args()
    wp.config.log_level = wp.LOG_WARNING

    from wmppi.planner import Planner
    from wmppi.task import load_task
    from wmppi.watch import episode_recorder
    from wmppi.world import SimulatedWorld

    device = wp.get_device(args.device)
    out = Path(tempfile.mkdtemp(prefix="bench_viewer_"))
    print(f"device {device.alias} ({device.name}; {platform.processor() or platform.machine()}), K = {args.samples}, "
          f"{args.traces} traces, {args.steps} steps x {args.rounds} rounds, recording .{args.record}\n")
    print("| task | mode | iterations/s | vs off | recording ms/frame |")
    print("|---|---|---:|---:|---:|")
    for name in args.tasks:
        task = load_task(name)
        loops = {}
        for mode in dict.fromkeys(["off", *args.modes]):
            planner = Planner(task, samples=args.samples, device=device, traces=0 if mode == "off" else args.traces)
            world = SimulatedWorld(task, device=device)
            hook = episode_recorder(task, world, record=out / f"{name}.{args.record}") if mode == "record" else None
            loops[mode] = (planner, world, hook)
        times = {m: [] for m in loops}
        record_ms = []
        for _ in range(args.rounds * args.steps):
            for mode, (planner, world, hook) in loops.items():  # one step of each in turn: the same load on all
                t0 = time.perf_counter()
                u = planner.compute_action(world.observe())
                if mode != "off":
                    planner.trace_frame()
                dt = time.perf_counter() - t0
                times[mode].append(dt)
                world.apply(u)
                world.advance()
                if hook is not None:
                    t1 = time.perf_counter()
                    hook(world, planner, dt)
                    record_ms.append(1e3 * (time.perf_counter() - t1))
        # per round: steps over the summed planning time; the median over rounds
        rates = {m: [args.steps / sum(t[r * args.steps:(r + 1) * args.steps]) for r in range(args.rounds)]
                 for m, t in times.items()}
        off = statistics.median(rates["off"])
        for mode in loops:
            r = statistics.median(rates[mode])
            rec = f"{statistics.median(record_ms):.1f}" if mode == "record" else "-"
            print(f"| {name} | {mode} | {r:.1f} | {r / off:.3f} | {rec} |", flush=True)
        if "traces" in loops:  # the traces' own work, timed alone: what the load's noise hides in the rates
            print(f"<!-- {name}: trace work {trace_work_ms(loops['traces'][0]):.3f} ms per iteration, an iteration "
                  f"off {1e3 / off:.1f} ms -->")
        if "record" in loops:
            loops["record"][2].close()
        print(f"<!-- {name}: iterations/s per round: "
              + "; ".join(f"{m} {np.round(r, 1).tolist()}" for m, r in rates.items()) + " -->")


if __name__ == "__main__":
    main()
