"""Sampling quality of the knot noise: textbook against scrambled Halton, with random noise as the yardstick.

    python benchmarks/bench_halton.py [--samples 500] [--dims 36] [--iterations 20] [--seeds 5] [--device cpu]

The knots come from the sampling kernel itself (``sample_halton_knots``, a Cranley-Patterson shift new every
iteration, as ``noise: halton_shifted``), at pick's size by default (n_knots 3 x nu 12 = 36 dimensions, K = 500).
Printed per sampler, over iterations and seeds:

- the correlation of the two highest dimensions (bases 149 and 151 at the default size) of the unshifted points;
- the largest |correlation| between any two dimensions of the shifted knots (normal quantiles) in one iteration,
  mean and worst over iterations;
- the centered L2 discrepancy (``scipy.stats.qmc.discrepancy``) of the shifted points in [0, 1)^dims.
"""

from __future__ import annotations

import argparse

import numpy as np
import warp as wp
from scipy.special import ndtr, ndtri
from scipy.stats import qmc

from wmppi.halton import digit_permutations, first_primes
from wmppi.kernels import sampling


def knots(device, samples, primes, table, seed, iteration, shifted):
    """``(samples - 1, dims)`` knots of non-reserved samples (slot 0 reserved for the mean) and the shift."""
    dims = len(primes)
    out = wp.zeros((samples, dims), dtype=float, device=device)
    shift = wp.zeros(dims, dtype=float, device=device)
    wp.launch(sampling.sample_halton_knots, dim=out.shape,
              inputs=[seed, wp.array([iteration], dtype=int, device=device), int(shifted),
                      wp.array(primes, device=device), wp.array(table, device=device), 1, 0, shift, out],
              device=device)
    return out.numpy()[1:].astype(np.float64), shift.numpy()


def max_abs_corr(z):
    c = np.corrcoef(z, rowvar=False)
    return float(np.max(np.abs(c[np.triu_indices(c.shape[0], 1)])))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--samples", type=int, default=500)
    parser.add_argument("--dims", type=int, default=36)
    parser.add_argument("--iterations", type=int, default=20)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--device", default="cpu")
    args = parser.parse_args(argv)
    wp.config.log_level = wp.LOG_WARNING
    device = wp.get_device(args.device)
    primes = first_primes(args.dims)
    print(f"K = {args.samples} ({args.samples - 1} non-reserved points), {args.dims} dimensions "
          f"(bases {primes[0]}..{primes[-1]}), "
          f"{args.iterations} iterations x {args.seeds} seeds, kernels on {device.alias}")
    print("| sampler | corr(last two dims), unshifted | max abs corr per iteration: mean / worst "
          "| CL2 discrepancy: mean / worst |")
    print("|---|---|---|---|")
    rng = np.random.default_rng(0)
    for name in ("textbook Halton", "scrambled Halton", "random (Gaussian)"):
        corr_last, worst, disc = [], [], []
        for seed in range(args.seeds):
            table = digit_permutations(primes, seed=seed, scramble=name.startswith("scrambled"))
            if name.startswith("random"):
                u0 = rng.uniform(size=(args.samples - 1, args.dims))
            else:
                z0, _ = knots(device, args.samples, primes, table, seed, 0, shifted=False)
                u0 = ndtr(z0)
            corr_last.append(np.corrcoef(u0[:, -2], u0[:, -1])[0, 1])
            for it in range(args.iterations):
                if name.startswith("random"):
                    u = rng.uniform(size=(args.samples - 1, args.dims))
                    z = ndtri(np.clip(u, 1e-7, 1.0 - 1e-7))
                else:
                    z, _ = knots(device, args.samples, primes, table, seed, it, shifted=True)
                    u = ndtr(z)
                worst.append(max_abs_corr(z))
                disc.append(qmc.discrepancy(np.clip(u, 0.0, 1.0 - 1e-12)))
        print(f"| {name} | {np.mean(corr_last):.3f} | {np.mean(worst):.3f} / {np.max(worst):.3f} "
              f"| {np.mean(disc):.4g} / {np.max(disc):.4g} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
