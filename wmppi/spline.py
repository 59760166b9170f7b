"""Interpolating B-spline basis: maps knot values over the horizon to every control step."""

from __future__ import annotations

import numpy as np

__all__ = ["spline_basis", "knot_times"]


def knot_times(horizon: int, n_knots: int) -> np.ndarray:
    """Times of the knots in control steps: evenly spaced from step 0 to step ``horizon - 1``."""
    if n_knots == 1:
        return np.zeros(1)
    return np.linspace(0.0, horizon - 1.0, n_knots)


def spline_basis(horizon: int, n_knots: int, degree: int) -> np.ndarray:
    """The ``horizon x n_knots`` matrix B with ``E = B @ knots`` for the spline through the knots.

    The spline is the interpolating B-spline of ``degree`` through the knot values at
    :func:`knot_times` (not-a-knot end conditions for odd degrees, interior knots at the midpoints
    for even degrees), so ``E`` equals the knot value at every knot time. Computed once, on the host.

    Args:
        horizon: T, number of control steps.
        n_knots: number of knots, ``degree < n_knots <= horizon``.
        degree: spline degree, 1 to 3.
    """
    if not 1 <= degree < n_knots <= horizon:
        raise ValueError(f"spline_basis: need 1 <= degree < n_knots <= horizon, got {degree}, {n_knots}, {horizon}")
    x = knot_times(horizon, n_knots)
    if degree % 2 == 1:
        h = (degree + 1) // 2
        interior = x[h : n_knots - h]
    else:
        h = degree // 2
        interior = 0.5 * (x[h : n_knots - h - 1] + x[h + 1 : n_knots - h])
    t = np.concatenate([np.full(degree + 1, x[0]), interior, np.full(degree + 1, x[-1])])
    collocation = np.stack([_bspline_values(t, degree, n_knots, u) for u in x])
    evaluation = np.stack([_bspline_values(t, degree, n_knots, float(u)) for u in range(horizon)])
    basis = evaluation @ np.linalg.inv(collocation)
    basis[np.abs(basis) < 1e-14] = 0.0
    return basis


def _bspline_values(t: np.ndarray, degree: int, n: int, u: float) -> np.ndarray:
    """Values of the ``n`` B-spline basis functions of ``degree`` on knot vector ``t`` at ``u``."""
    # the knot span, with the right end closed
    span = int(np.searchsorted(t, u, side="right")) - 1
    span = min(max(span, degree), n - 1)
    values = np.zeros(len(t) - 1)
    values[span] = 1.0
    for p in range(1, degree + 1):
        nxt = np.zeros(len(t) - 1 - p)
        for i in range(len(nxt)):
            left = t[i + p] - t[i]
            right = t[i + p + 1] - t[i + 1]
            a = (u - t[i]) / left * values[i] if left > 0.0 else 0.0
            b = (t[i + p + 1] - u) / right * values[i + 1] if right > 0.0 else 0.0
            nxt[i] = a + b
        values = nxt
    return values[:n]
