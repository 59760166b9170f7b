"""The same MPPI iteration as wmppi's kernels, written plainly in torch: the comparison of bench_kernels.py.

Halton-spline noise with a random shift per iteration, the single-integrator rollout, discounted costs,
the exact beta solve (bisection on log beta, stopping once eta is in the band), the weighted mean and the
time shift, for one device. Eager torch, as a user would write it.
"""

from __future__ import annotations

import math

import torch

from wmppi.halton import first_primes
from wmppi.spline import spline_basis


class TorchMPPI:
    def __init__(self, config, *, start, goal, weights, dt, device):
        c = self.config = config
        self.device = torch.device(device)
        f = dict(dtype=torch.float32, device=self.device)
        K, T, nu = c.samples, c.horizon, c.nu
        reserved = c.reserved_slots
        indices = torch.arange(1, K - reserved + 1, device=self.device, dtype=torch.int64)
        dims = c.n_knots * nu
        primes = torch.tensor(first_primes(dims), device=self.device, dtype=torch.int64)
        # the Halton points, computed once (the shift changes them per iteration)
        h = torch.zeros(K - reserved, dims, dtype=torch.float64, device=self.device)
        rest = indices[:, None].repeat(1, dims)
        scale = 1.0 / primes.double()
        while bool((rest > 0).any()):
            h += (rest % primes).double() * scale
            rest = rest // primes
            scale = scale / primes.double()
        self.halton = h.float()
        self.basis = torch.tensor(spline_basis(T, c.n_knots, c.spline_degree), **f)
        self.sigma = torch.tensor(c.noise_sigma, **f)
        self.u_min = torch.tensor(c.u_min, **f)
        self.u_max = torch.tensor(c.u_max, **f)
        self.plan = torch.zeros(T, nu, **f)
        self.beta = float(c.beta)
        self.discount = torch.tensor([c.gamma**t for t in range(T)], **f)
        self.start = torch.tensor(start, **f)
        self.goal = torch.tensor(goal, **f)
        self.w = weights
        self.dt = dt
        self.generator = torch.Generator(device=self.device).manual_seed(c.seed)

    def _eta(self, costs, beta):
        return torch.exp(-costs / beta).sum()

    def iterate(self):
        c = self.config
        nu = c.nu
        shift = torch.rand(self.halton.shape[1], device=self.device, generator=self.generator)
        u = torch.frac(self.halton + shift).clamp(1e-7, 1 - 1e-7)
        z = math.sqrt(2.0) * torch.erfinv(2.0 * u - 1.0)
        noise = torch.einsum("tj,kji->kti", self.basis, z.view(-1, c.n_knots, nu)) * self.sigma
        samples = torch.cat([self.plan[None], self.plan[None] + noise], 0)
        samples = torch.maximum(torch.minimum(samples, self.u_max), self.u_min)
        # rollout: single integrator
        x = self.start + torch.cumsum(samples, dim=1) * self.dt
        e2 = ((x - self.goal) ** 2).sum(-1)
        step_costs = self.w[0] * e2 + self.w[2] * (samples**2).sum(-1)
        costs = step_costs @ self.discount + self.w[3] * e2[:, -1]
        costs = torch.where(torch.isfinite(costs), costs, torch.full_like(costs, math.inf))
        costs = costs - costs.min()
        beta = self.beta
        eta = self._eta(costs, beta).item()
        if not c.eta_lower <= eta <= c.eta_upper:
            lo, hi = math.log(c.beta_min), math.log(c.beta_max)
            for _ in range(c.bisection_steps):
                mid = 0.5 * (lo + hi)
                beta = math.exp(mid)
                eta = self._eta(costs, beta).item()
                if eta > c.eta_upper:
                    hi = mid
                elif eta < c.eta_lower:
                    lo = mid
                else:
                    break
        self.beta = beta
        weights = torch.exp(-costs / beta) / eta
        plan_star = torch.einsum("k,kti->ti", weights, samples)
        self.plan = torch.cat([plan_star[1:], plan_star[-1:]], 0)
        return plan_star[0]
