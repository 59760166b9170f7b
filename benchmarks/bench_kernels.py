"""Kernel microbenchmarks: every MPPI kernel and one whole iteration (single-integrator model), against
the NumPy reference and an equivalent torch implementation. Prints a Markdown table.

    python benchmarks/bench_kernels.py [--device cuda:0] [--quick]

Warp times: each kernel launched R times inside one captured graph, the graph replayed; the whole
iteration is MPPI's captured graph. NumPy and torch are timed per iteration with the device synchronised.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import numpy as np
import warp as wp

sys.path.insert(0, os.path.dirname(__file__))

from wmppi import MPPI, MPPIConfig  # noqa: E402
from wmppi import reference as ref  # noqa: E402
from wmppi.analytic import IntegratorRollout  # noqa: E402
from wmppi.kernels import sampling, update, weighting  # noqa: E402


def best_time(fn, repeats, sync):
    fn()
    sync()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        sync()
        times.append(time.perf_counter() - t0)
    return min(times)


def graph_of(device, body, launches):
    body()  # load modules
    wp.synchronize_device(device)
    with wp.ScopedCapture(device=device) as cap:
        for _ in range(launches):
            body()
    return cap.graph


def bench_case(device, K, T, nu, *, repeats, with_torch, with_numpy):
    n_knots = 4 if T <= 8 else 8
    config = MPPIConfig(samples=K, horizon=T, nu=nu, noise_sigma=(0.5,) * nu, u_min=(-1.0,) * nu, u_max=(1.0,) * nu,
                        n_knots=n_knots, spline_degree=2, gamma=0.99, eta_lower=5.0, eta_upper=10.0)
    args = dict(start=np.zeros(nu), goal=np.full(nu, 0.5), dt=0.05, weights=[1.0, 0.0, 0.01, 10.0])
    rollout = IntegratorRollout(device=device, **args)
    m = MPPI(config, rollout, device=device)
    sync = lambda: wp.synchronize_device(device)  # noqa: E731
    m.step()
    c = config
    launches = 20
    stages = {
        "sample": lambda: (
            wp.launch(sampling.sample_halton_knots, dim=m.knots.shape,
                      inputs=[c.seed, m.iteration, 1, m.primes, m.permutations, c.reserved_slots, 0, m.shift,
                              m.knots], device=device),
            wp.launch(sampling.sample_spline, dim=(K, T, nu),
                      inputs=[m.plan, m.sigma, m.basis, m.knots, m.u_min, m.u_max, c.mean_slot, c.zero_slot, 0,
                              m.controls], device=device)),
        "rollout": lambda: rollout.rollout(m.controls, m.step_costs, m.terminal_costs),
        "weights": lambda: wp.launch_tiled(
            weighting.compute_weights, dim=[1],
            inputs=[m.step_costs, m.terminal_costs, m.weighting_params, 0, c.bisection_steps, m.beta_state, m.costs,
                    m.weights, m.stats, m.counts, 1],
            block_dim=m._block, device=device),
        "update+shift": lambda: (
            wp.launch_tiled(update.weighted_mean, dim=[T * nu],
                            inputs=[m.controls, m.weights, m.counts, m.plan, 0, m.plan_star, m.variance, 1],
                            block_dim=m._block, device=device),
            wp.launch(update.shift_plan, dim=(T, nu),
                      inputs=[m.plan_star, m.counts, 0, m.variance, 0.5, 0.0, m.sigma, m.plan, m.command,
                              m.iteration], device=device)),
    }
    row = {}
    for name, body in stages.items():
        g = graph_of(device, body, launches)
        row[name] = best_time(lambda: wp.capture_launch(g), repeats, sync) / launches
    m.reset()
    m.capture()
    g = m._graph
    iters = 10
    row["iteration"] = best_time(lambda: [wp.capture_launch(g) for _ in range(iters)], repeats, sync) / iters
    if with_numpy:
        reference = ref.ReferenceMPPI(config, lambda u: ref.integrator_rollout(u, **args))
        shift = np.random.default_rng(0).uniform(size=n_knots * nu)
        row["numpy"] = best_time(lambda: reference.iterate(np.zeros((T, nu)), 1.0, shift_values=shift),
                                 max(1, repeats // 5), lambda: None)
    if with_torch:
        import torch
        from torch_mppi import TorchMPPI

        tdev = "cuda" if wp.get_device(device).is_cuda else "cpu"
        tm = TorchMPPI(config, device=tdev, **args)
        tsync = (lambda: torch.cuda.synchronize()) if tdev == "cuda" else (lambda: None)
        row["torch"] = best_time(tm.iterate, repeats, tsync)
    return row


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--device", default=None, help="Warp device (default: Warp's default)")
    parser.add_argument("--quick", action="store_true", help="K in {256, 1024} only")
    parser.add_argument("--no-torch", action="store_true")
    parser.add_argument("--no-numpy", action="store_true")
    parser.add_argument("--repeats", type=int, default=10)
    args = parser.parse_args(argv)
    wp.config.log_level = wp.LOG_WARNING
    wp.init()
    device = wp.get_device(args.device)
    cpu = f"CPU ({platform.processor() or platform.machine()}, {os.cpu_count()} cores)"
    name = device.name if device.is_cuda else cpu
    with_torch = not args.no_torch
    try:
        import torch  # noqa: F401
    except ImportError:
        with_torch = False
    print(f"device: {device.alias} = {name}; warp {wp.__version__}")
    print("times in ms per call; iteration = the whole captured MPPI iteration; x = speed-up of wmppi's iteration\n")
    cols = ["sample", "rollout", "weights", "update+shift", "iteration"] + (["numpy"] if not args.no_numpy else []) \
        + (["torch"] if with_torch else [])
    header = "| K | T | nu | " + " | ".join(cols) + (" | x numpy" if not args.no_numpy else "") + \
        (" | x torch" if with_torch else "") + " |"
    print(header)
    print("|" + "---|" * (header.count("|") - 1))
    Ks = [256, 1024] if args.quick else [256, 1024, 4096, 16384]
    for K in Ks:
        for T in (8, 32):
            for nu in (3, 12):
                row = bench_case(device, K, T, nu, repeats=args.repeats, with_torch=with_torch,
                                 with_numpy=not args.no_numpy)
                cells = [f"{row[c] * 1e3:.3f}" for c in cols]
                if not args.no_numpy:
                    cells.append(f"{row['numpy'] / row['iteration']:.0f}")
                if with_torch:
                    cells.append(f"{row['torch'] / row['iteration']:.1f}")
                print(f"| {K} | {T} | {nu} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
