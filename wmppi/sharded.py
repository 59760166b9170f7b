"""MPPI with its K samples sharded over several Warp devices (GPUs of one host, or CPU shards).

Device ``g`` holds samples ``[first_g, first_g + K_g)`` of the global set and its own rollout (its own model
replica). It draws exactly the noise the single-device MPPI would give those samples (one shared seed, global
sample indices), rolls them out, and reduces them to a few numbers: its minimum cost, its eta at a given
beta, its weighted sum of controls. Those are added on the host, so the weights are the global ones -
the same minimum, eta and beta as one device with all K samples - and the plan does not depend on the
number of devices (up to float32 rounding of sums in another order). No trajectory leaves its device.

Each iteration synchronises with the host at its reductions (a few per iteration, one per bisection step),
so it is not one captured graph; each shard's sampling and rollout, the bulk of the work, runs on its device
concurrently with the others.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import warp as wp

from wmppi.config import MPPIConfig
from wmppi.halton import digit_permutations, first_primes
from wmppi.kernels import shard as sk
from wmppi.mppi import REDUCTION_BLOCK, MPPIDiagnostics, launch_sampling
from wmppi.rollout import Rollout
from wmppi.spline import spline_basis

__all__ = ["ShardedMPPI", "shard_sizes", "bisect_beta"]


def shard_sizes(samples: int, shards: int) -> list[int]:
    """Samples per shard: as equal as possible, the first shards one larger."""
    if not 1 <= shards <= samples:
        raise ValueError(f"shard_sizes: need 1 <= shards <= samples, got {shards} shards for {samples} samples")
    return [samples // shards + (1 if g < samples % shards else 0) for g in range(shards)]


def bisect_beta(eta_of, beta_prev: float, eta_lower: float, eta_upper: float, beta_min: float, beta_max: float,
                steps: int) -> tuple[float, float]:
    """``(beta, eta)`` of the ``bisection`` rule on the host: ``beta_prev`` if its eta is in the band, else the first
    beta of a bisection of log beta over ``[beta_min, beta_max]`` [cost units] whose eta is (the last one tried
    after ``steps`` halvings otherwise).

    ``eta_of(beta)`` is the normaliser ``sum_k exp(-(C_k - min C) / beta)`` at ``beta``; it decreases as beta
    shrinks. The same rule as the single-device kernel ``wmppi.kernels.weighting``, on a sum over shards.
    """
    eta = eta_of(beta_prev)
    if eta_lower <= eta <= eta_upper:
        return beta_prev, eta
    lo, hi = math.log(beta_min), math.log(beta_max)
    beta = beta_prev
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        beta = math.exp(mid)
        eta = eta_of(beta)
        if eta > eta_upper:
            hi = mid
        elif eta < eta_lower:
            lo = mid
        else:
            break
    return beta, eta


class _Shard:
    """The device arrays of one shard (the names :func:`wmppi.mppi.launch_sampling` expects)."""

    def __init__(self, c: MPPIConfig, device, first: int, size: int, rollout: Rollout):
        self.device = wp.get_device(device)
        self.first_sample = first
        self.rollout = rollout
        T, nu = c.horizon, c.nu
        dims = c.n_knots * nu if c.uses_spline else 1
        with wp.ScopedDevice(self.device):
            self.controls = wp.zeros((size, T, nu), dtype=float)
            self.step_costs = wp.zeros((size, T), dtype=float)
            self.terminal_costs = wp.zeros(size, dtype=float)
            self.costs = wp.zeros(size, dtype=float)
            self.weights = wp.zeros(size, dtype=float)
            self.plan = wp.zeros((T, nu), dtype=float)
            self.sigma = wp.array(np.asarray(c.noise_sigma, dtype=np.float32))
            self.u_min = wp.array(np.asarray(c.u_min, dtype=np.float32))
            self.u_max = wp.array(np.asarray(c.u_max, dtype=np.float32))
            self.iteration = wp.zeros(1, dtype=int)
            self.shift = wp.zeros(dims, dtype=float)
            self.knots = wp.zeros((size, dims) if c.uses_spline else (1, 1), dtype=float)
            self.primes = wp.array(first_primes(dims))
            self.permutations = wp.array(digit_permutations(self.primes.numpy(), seed=c.seed,
                                                            scramble=c.halton_scramble))
            basis = spline_basis(T, c.n_knots, c.spline_degree) if c.uses_spline else np.ones((T, 1))
            self.basis = wp.array(basis.astype(np.float32))
            self.partial = wp.zeros(4, dtype=float)
            self.eta = wp.zeros(1, dtype=float)
            self.sums = wp.zeros((T, nu), dtype=float)
        self.block = REDUCTION_BLOCK if self.device.is_cuda else 1
        self.graph = None


def launch_shard(c: MPPIConfig, s: _Shard) -> None:
    """A shard's sampling, rollout and cost reduction (into ``s.partial``)."""
    launch_sampling(c, s, s.device)
    s.rollout.rollout(s.controls, s.step_costs, s.terminal_costs)
    wp.launch_tiled(sk.shard_costs, dim=[1],
                    inputs=[s.step_costs, s.terminal_costs, c.gamma, s.first_sample, s.costs, s.partial],
                    block_dim=s.block, device=s.device)


def launch_shard_eta(s: _Shard, min_cost: float, beta: float) -> None:
    """A shard's part of eta at ``beta`` (into ``s.eta``)."""
    wp.launch_tiled(sk.shard_eta, dim=[1], inputs=[s.costs, min_cost, beta, s.eta], block_dim=s.block,
                    device=s.device)


def launch_shard_weighted_sum(c: MPPIConfig, s: _Shard, min_cost: float, beta: float, inv_eta: float) -> None:
    """A shard's global weights and weighted sum of its controls (into ``s.weights``, ``s.sums``)."""
    wp.launch_tiled(sk.shard_weighted_sum, dim=[c.horizon * c.nu],
                    inputs=[s.controls, s.costs, min_cost, beta, inv_eta, s.weights, s.sums],
                    block_dim=s.block, device=s.device)


class ShardedMPPI:
    """MPPI over ``len(devices)`` shards; the same options, plan and diagnostics as :class:`wmppi.mppi.MPPI`.

    Args:
        config: the options; ``samples`` is the global K.
        rollouts: one rollout per shard, on its device, for ``shard_sizes(K, G)[g]`` samples.
        devices: the Warp devices of the shards (a device may appear more than once).
        initial_plan: ``(T, nu)`` start of the mean plan.
    """

    def __init__(self, config: MPPIConfig, rollouts: Sequence[Rollout], devices: Sequence, *,
                 initial_plan: np.ndarray | None = None):
        if len(rollouts) != len(devices) or not devices:
            raise ValueError(f"ShardedMPPI: need one rollout per device, got {len(rollouts)} and {len(devices)}")
        if config.covariance_update:
            raise ValueError("ShardedMPPI: field 'covariance_update' is not supported with sharding")
        self.config = config
        sizes = shard_sizes(config.samples, len(devices))
        firsts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(int)
        self.shards = [_Shard(config, d, int(f), n, r)
                       for d, f, n, r in zip(devices, firsts, sizes, rollouts, strict=True)]
        self._start(initial_plan)

    def _start(self, initial_plan: np.ndarray | None) -> None:
        """The plan, beta and iteration at construction (the shards exist)."""
        config = self.config
        self.plan = np.zeros((config.horizon, config.nu))
        if initial_plan is not None:
            plan = np.asarray(initial_plan, dtype=np.float64)
            if plan.shape != self.plan.shape or not np.all(np.isfinite(plan)):
                raise ValueError(f"ShardedMPPI: initial_plan must be finite with shape {self.plan.shape}")
            self.plan = np.clip(plan, config.u_min, config.u_max)
        self.plan_star = self.plan.copy()
        self.command = np.zeros(config.nu)
        self.beta = float(config.beta)
        self.iteration = 0
        self._diagnostics = None
        self._broadcast_plan()

    @property
    def shard_sizes(self) -> list[int]:
        return [s.costs.shape[0] for s in self.shards]

    def _broadcast_plan(self):
        for s in self.shards:
            s.plan.assign(self.plan.astype(np.float32))
            s.iteration.assign(np.array([self.iteration], dtype=np.int32))

    def _eta(self, min_cost: float, beta: float) -> float:
        for s in self.shards:
            launch_shard_eta(s, min_cost, beta)
        return float(sum(float(s.eta.numpy()[0]) for s in self.shards))

    def _launch_shard(self, s: _Shard) -> None:
        launch_shard(self.config, s)

    def _run_shards(self) -> np.ndarray:
        """Sample, roll out and reduce every shard; ``(G, 4)`` partials (min, sum, count, argmin)."""
        for s in self.shards:  # sampling, rollouts and cost reductions, concurrently across devices
            if s.graph is not None:
                wp.capture_launch(s.graph)
            else:
                self._launch_shard(s)
        return np.array([s.partial.numpy() for s in self.shards], dtype=np.float64)

    def _weighted_sums(self, min_cost: float, beta: float, inv_eta: float) -> list[np.ndarray]:
        """Each shard's ``(T, nu)`` weighted sum of its controls."""
        for s in self.shards:
            launch_shard_weighted_sum(self.config, s, min_cost, beta, inv_eta)
        return [s.sums.numpy() for s in self.shards]

    def capture(self) -> None:
        """Record each shard's sampling, rollout and cost reduction in a graph on its device (replayed by :meth:`step`).

        Runs them once eagerly first (module loading); the plan and iteration are restored, so no result changes.
        """
        for s in self.shards:
            self._launch_shard(s)
        self._broadcast_plan()
        for s in self.shards:
            with wp.ScopedCapture(device=s.device) as capture:
                self._launch_shard(s)
            s.graph = capture.graph

    def step(self) -> np.ndarray:
        """One iteration over every shard; returns ``u0*`` (host array, ``(nu,)``)."""
        c = self.config
        partials = self._run_shards()
        good = partials[:, 2].sum()
        if good == 0:  # every sample bad: keep the previous plan, shifted
            self.plan_star = self.plan.copy()
            diag = dict(eta=0.0, beta=self.beta, min_cost=math.inf, mean_cost=math.inf, best_index=-1,
                        bad_samples=c.samples, all_bad=True, eta_in_band=False)
        else:
            min_cost = float(partials[:, 0].min())
            best = int(partials[np.argmin(partials[:, 0]), 3])
            beta = self.beta
            if c.beta_rule == "bisection":
                beta, eta = bisect_beta(lambda b: self._eta(min_cost, b), beta, c.eta_lower, c.eta_upper,
                                        c.beta_min, c.beta_max, c.bisection_steps)
            else:
                eta = self._eta(min_cost, beta)
            in_band = c.eta_lower <= eta <= c.eta_upper
            self.plan_star = sum(sums.astype(np.float64) for sums in self._weighted_sums(min_cost, beta, 1.0 / eta))
            next_beta = beta
            if c.beta_rule == "multiplicative":
                if eta > c.eta_upper:
                    next_beta = beta * (1.0 - c.beta_step)
                elif eta < c.eta_lower:
                    next_beta = beta * (1.0 + c.beta_step_increase)
                next_beta = min(max(next_beta, c.beta_min), c.beta_max)
            self.beta = next_beta
            diag = dict(eta=eta, beta=beta, min_cost=min_cost, mean_cost=float(partials[:, 1].sum() / good),
                        best_index=best, bad_samples=int(c.samples - good), all_bad=False, eta_in_band=in_band)
        self.command = self.plan_star[0].copy()
        self.plan = np.concatenate([self.plan_star[1:], self.plan_star[-1:]], axis=0)
        self.iteration += 1
        self._diagnostics = MPPIDiagnostics(iteration=self.iteration, **diag)
        self._broadcast_plan()
        return self.command

    def diagnostics(self) -> MPPIDiagnostics | None:
        """The diagnostics of the last iteration."""
        return self._diagnostics

    def weights(self) -> np.ndarray:
        """The global weights of the last iteration, ``(K,)`` (gathers from every shard)."""
        return np.concatenate([s.weights.numpy() for s in self.shards])
