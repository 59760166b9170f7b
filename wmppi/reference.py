"""NumPy (float64) reference of the MPPI math, written independently of the Warp kernels.

The CPU reference of every test: the same definitions as :mod:`wmppi.mppi` (see its module docstring),
computed plainly on the host. It imports nothing of the library it checks (its primes, beta bisection and
plant steps are its own). The spline basis comes from SciPy's interpolating B-spline
(``scipy.interpolate.make_interp_spline``), a test-only dependency imported on use.
"""

from __future__ import annotations

import dataclasses
import math
from statistics import NormalDist

import numpy as np

__all__ = [
    "prime_bases",
    "radical_inverse",
    "halton_points",
    "scrambled_digits",
    "normal_quantile",
    "spline_matrix",
    "sample_controls",
    "discounted_costs",
    "weights_fixed_beta",
    "solve_beta",
    "multiplicative_beta",
    "weighted_mean",
    "shift",
    "point_mass_step",
    "point_mass_rollout",
    "unicycle_step",
    "unicycle_rollout",
    "integrator_step",
    "integrator_rollout",
    "ReferenceMPPI",
    "ReferenceResult",
]

_NORMAL = NormalDist()


def prime_bases(count: int) -> list[int]:
    """The first ``count`` primes by trial division (the bases of the Halton dimensions)."""
    found: list[int] = []
    candidate = 2
    while len(found) < count:
        if all(candidate % p for p in found if p * p <= candidate):
            found.append(candidate)
        candidate += 1
    return found


def radical_inverse(index: int, base: int) -> float:
    """The textbook radical inverse: the digits of ``index`` in ``base`` mirrored about the radix point."""
    digits = []
    while index > 0:
        index, digit = divmod(index, base)
        digits.append(digit)
    return sum(d * base ** -(n + 1) for n, d in enumerate(digits))


def halton_points(indices, bases, permutations=None) -> np.ndarray:
    """``len(indices) x len(bases)`` Halton points: :func:`radical_inverse` per entry, vectorised over indices.

    ``permutations[d]`` (optional) maps each digit of dimension ``d`` (the scrambled sequence; digit 0 must map
    to 0 so that the expansion stays finite).
    """
    indices = np.asarray(indices, dtype=np.int64)
    out = np.zeros((len(indices), len(bases)))
    for column, base in enumerate(bases):
        rest = indices.copy()
        scale = 1.0 / float(base)
        while np.any(rest > 0):
            rest, digit = np.divmod(rest, int(base))
            if permutations is not None:
                digit = np.asarray(permutations[column])[digit]
            out[:, column] += digit * scale
            scale /= float(base)
    return out


def scrambled_digits(bases, seed: int) -> list[np.ndarray]:
    """Per base ``b`` a random permutation of the digits ``1 .. b-1`` (0 kept), drawn from ``seed``: the
    construction of :func:`wmppi.halton.digit_permutations`, written out plainly."""
    rng = np.random.default_rng([int(seed) & 0xFFFFFFFF, (int(seed) >> 32) & 0xFFFFFFFF, 0x48414C54])
    return [np.concatenate([[0], rng.permutation(np.arange(1, int(b)))]) for b in bases]


def normal_quantile(u, eps: float = 1.0e-7) -> np.ndarray:
    """The standard normal quantile of ``u``, with ``u`` kept ``eps`` away from 0 and 1."""
    u = np.clip(np.asarray(u, dtype=np.float64), eps, 1.0 - eps)
    try:
        from scipy.special import ndtri
    except ImportError:
        return np.vectorize(_NORMAL.inv_cdf, otypes=[np.float64])(u)
    return ndtri(u)


def spline_matrix(horizon: int, n_knots: int, degree: int) -> np.ndarray:
    """``horizon x n_knots``: column j is the interpolating spline through the j-th unit knot vector."""
    from scipy.interpolate import make_interp_spline

    x = np.linspace(0.0, horizon - 1.0, n_knots)
    steps = np.arange(horizon, dtype=np.float64)
    return np.stack([make_interp_spline(x, np.eye(n_knots)[j], k=degree)(steps) for j in range(n_knots)], axis=1)


def sample_controls(plan, sigma, u_min, u_max, *, samples, noise=None, shift=None, n_knots=None, degree=None,
                    primes=None, permutations=None, mean_slot=0, zero_slot=-1) -> np.ndarray:
    """``(K, T, nu)`` samples ``clamp(plan + E_k)``.

    Either ``noise`` (``(K, T, nu)`` standard normals, the Gaussian kind) or the Halton spline
    (``shift``, ``n_knots``, ``degree``, ``primes``, optional digit ``permutations``) gives ``E_k``; reserved slots
    hold the clamped mean and the clamped zero action; non-reserved sample k takes Halton index ``k - reserved + 1``.
    """
    plan = np.asarray(plan, dtype=np.float64)
    horizon, nu = plan.shape
    sigma = np.asarray(sigma, dtype=np.float64)
    reserved = int(mean_slot >= 0) + int(zero_slot >= 0)
    if noise is None:
        basis = spline_matrix(horizon, n_knots, degree)
        indices = np.arange(samples) - reserved + 1
        u = halton_points(np.maximum(indices, 0), primes[: n_knots * nu], permutations) + \
            np.asarray(shift, dtype=np.float64)
        u = u - np.floor(u)
        z = normal_quantile(u).reshape(samples, n_knots, nu)
        noise = np.einsum("tj,kji->kti", basis, z)
    out = plan[None] + sigma[None, None] * np.asarray(noise, dtype=np.float64)
    if mean_slot >= 0:
        out[mean_slot] = plan
    if zero_slot >= 0:
        out[zero_slot] = 0.0
    return np.clip(out, np.asarray(u_min, dtype=np.float64), np.asarray(u_max, dtype=np.float64))


def discounted_costs(step_costs, terminal_costs, gamma: float) -> np.ndarray:
    """``C_k = sum_t gamma^t c_t(k) + terminal_k``."""
    step_costs = np.asarray(step_costs, dtype=np.float64)
    discount = gamma ** np.arange(step_costs.shape[1])
    return step_costs @ discount + np.asarray(terminal_costs, dtype=np.float64)


def _eta(costs, beta):
    finite = np.isfinite(costs)
    return float(np.sum(np.exp(-(costs[finite] - costs[finite].min()) / beta)))


def weights_fixed_beta(costs, beta: float):
    """``(weights, eta)`` at a given beta; non-finite costs get zero weight."""
    costs = np.asarray(costs, dtype=np.float64)
    finite = np.isfinite(costs)
    w = np.zeros_like(costs)
    if not finite.any():
        return w, 0.0
    e = np.exp(-(costs[finite] - costs[finite].min()) / beta)
    w[finite] = e / e.sum()
    return w, float(e.sum())


def bisect_beta(eta_of, beta_prev, eta_lower, eta_upper, beta_min, beta_max, steps) -> tuple[float, float]:
    """``(beta, eta)``: ``beta_prev`` if ``eta_of(beta_prev)`` is in the band, else bisect log beta until it is.

    ``eta_of(beta)`` is the normaliser at ``beta`` (any implementation: this one's, or a sharded sum).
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


def solve_beta(costs, beta_prev, eta_lower, eta_upper, beta_min, beta_max, steps) -> float:
    """The exact rule: keep ``beta_prev`` if eta is in the band, else bisect log beta until it is."""
    costs = np.asarray(costs, dtype=np.float64)
    return bisect_beta(lambda beta: _eta(costs, beta), beta_prev, eta_lower, eta_upper, beta_min, beta_max,
                       steps)[0]


def multiplicative_beta(eta, beta, eta_lower, eta_upper, step, beta_min, beta_max, step_up=None) -> float:
    """The paper's rule: the next beta, one relative step towards the band (``step`` down, ``step_up`` up,
    ``step`` both ways when ``step_up`` is None)."""
    if eta > eta_upper:
        beta = beta * (1.0 - step)
    elif eta < eta_lower:
        beta = beta * (1.0 + (step if step_up is None else step_up))
    return min(max(beta, beta_min), beta_max)


def weighted_mean(controls, weights) -> np.ndarray:
    """``U* = sum_k w_k U_k``."""
    return np.einsum("k,kti->ti", np.asarray(weights, dtype=np.float64), np.asarray(controls, dtype=np.float64))


def shift(plan) -> np.ndarray:
    """The plan one step earlier, its last step repeated."""
    plan = np.asarray(plan, dtype=np.float64)
    return np.concatenate([plan[1:], plan[-1:]], axis=0)


def point_mass_step(state, control, dt):
    """One semi-implicit Euler step of the planar double integrator ``(px, py, vx, vy)``."""
    state = np.asarray(state, dtype=np.float64)
    v = state[..., 2:4] + np.asarray(control, dtype=np.float64) * dt
    p = state[..., 0:2] + v * dt
    return np.concatenate([p, v], axis=-1)


def point_mass_rollout(controls, start, goal, weights, dt):
    """``(step_costs (K, T), terminal (K,))`` of the point mass rollouts, as ``kernels.analytic``."""
    controls = np.asarray(controls, dtype=np.float64)
    K, T, _ = controls.shape
    state = np.broadcast_to(np.asarray(start, dtype=np.float64), (K, 4)).copy()
    goal = np.asarray(goal, dtype=np.float64)
    w = weights
    c = np.zeros((K, T))
    for t in range(T):
        a = controls[:, t]
        state = point_mass_step(state, a, dt)
        e = state[:, :2] - goal
        c[:, t] = w[0] * (e**2).sum(1) + w[1] * (state[:, 2:] ** 2).sum(1) + w[2] * (a**2).sum(1)
    e = state[:, :2] - goal
    return c, w[3] * ((e**2).sum(1) + (state[:, 2:] ** 2).sum(1))


def unicycle_step(state, control, dt):
    """One explicit Euler step of the unicycle ``(x, y, theta)`` under ``(v, omega)``."""
    state = np.asarray(state, dtype=np.float64)
    control = np.asarray(control, dtype=np.float64)
    v, omega = control[..., 0], control[..., 1]
    theta = state[..., 2]
    return np.stack([state[..., 0] + v * np.cos(theta) * dt, state[..., 1] + v * np.sin(theta) * dt,
                     theta + omega * dt], axis=-1)


def unicycle_rollout(controls, start, goal, weights, dt):
    """``(step_costs (K, T), terminal (K,))`` of the unicycle rollouts, as ``kernels.analytic``."""
    controls = np.asarray(controls, dtype=np.float64)
    K, T, _ = controls.shape
    state = np.broadcast_to(np.asarray(start, dtype=np.float64), (K, 3)).copy()
    goal = np.asarray(goal, dtype=np.float64)
    w = weights
    c = np.zeros((K, T))
    for t in range(T):
        u = controls[:, t]
        state = unicycle_step(state, u, dt)
        pos = ((state[:, :2] - goal[:2]) ** 2).sum(1)
        c[:, t] = w[0] * pos + w[1] * (1.0 - np.cos(state[:, 2] - goal[2])) + w[2] * (u**2).sum(1)
    pos = ((state[:, :2] - goal[:2]) ** 2).sum(1)
    return c, w[3] * (pos + 1.0 - np.cos(state[:, 2] - goal[2]))


def integrator_step(state, control, dt):
    """One step of the single integrator ``x += u dt``."""
    return np.asarray(state, dtype=np.float64) + np.asarray(control, dtype=np.float64) * dt


def integrator_rollout(controls, start, goal, weights, dt):
    """``(step_costs (K, T), terminal (K,))`` of the single-integrator rollouts, as ``kernels.analytic``."""
    controls = np.asarray(controls, dtype=np.float64)
    x = np.asarray(start, dtype=np.float64) + np.cumsum(controls, axis=1) * dt
    e2 = ((x - np.asarray(goal, dtype=np.float64)) ** 2).sum(-1)
    return weights[0] * e2 + weights[2] * (controls**2).sum(-1), weights[3] * e2[:, -1]


@dataclasses.dataclass
class ReferenceResult:
    """One reference iteration: the samples, costs, weights, eta, beta, U* and the shifted plan."""

    controls: np.ndarray
    costs: np.ndarray
    weights: np.ndarray
    eta: float
    beta: float
    next_beta: float
    plan_star: np.ndarray
    next_plan: np.ndarray
    next_sigma: np.ndarray
    all_bad: bool


class ReferenceMPPI:
    """One MPPI iteration in float64, driven by an :class:`~wmppi.config.MPPIConfig` and a NumPy rollout.

    Args:
        config: the options (the same object the device MPPI gets).
        rollout: ``f(controls (K, T, nu)) -> (step_costs (K, T), terminal (K,))``.
    """

    def __init__(self, config, rollout):
        self.config = config
        self.rollout = rollout

    def iterate(self, plan, beta, sigma=None, *, shift_values=None, noise=None) -> ReferenceResult:
        """One iteration from ``plan`` and ``beta``, with the Halton ``shift_values`` or the Gaussian ``noise``."""
        c = self.config
        sigma = np.asarray(c.noise_sigma if sigma is None else sigma, dtype=np.float64)
        primes = prime_bases(c.n_knots * c.nu)
        controls = sample_controls(plan, sigma, c.u_min, c.u_max, samples=c.samples, noise=noise,
                                   shift=shift_values, n_knots=c.n_knots, degree=c.spline_degree,
                                   primes=primes, permutations=scrambled_digits(primes, c.seed)
                                   if c.halton_scramble else None, mean_slot=c.mean_slot, zero_slot=c.zero_slot)
        step_costs, terminal = self.rollout(controls)
        costs = discounted_costs(step_costs, terminal, c.gamma)
        costs[~np.isfinite(costs)] = np.inf
        if not np.isfinite(costs).any():
            plan = np.asarray(plan, dtype=np.float64)
            return ReferenceResult(controls, costs, np.zeros(c.samples), 0.0, beta, beta, plan, shift(plan),
                                   sigma, True)
        if c.beta_rule == "bisection":
            beta = solve_beta(costs, beta, c.eta_lower, c.eta_upper, c.beta_min, c.beta_max, c.bisection_steps)
        w, eta = weights_fixed_beta(costs, beta)
        next_beta = beta
        if c.beta_rule == "multiplicative":
            next_beta = multiplicative_beta(eta, beta, c.eta_lower, c.eta_upper, c.beta_step, c.beta_min, c.beta_max,
                                            c.beta_step_up)
        plan_star = weighted_mean(controls, w)
        next_sigma = sigma
        if c.covariance_update:
            var = np.einsum("k,kti->i", w, (controls - plan_star[None]) ** 2) / c.horizon
            next_sigma = (1 - c.covariance_rate) * sigma + c.covariance_rate * np.maximum(np.sqrt(var), c.sigma_min)
        return ReferenceResult(controls, costs, w, eta, beta, next_beta, plan_star, shift(plan_star), next_sigma,
                               False)
