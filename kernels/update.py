"""Update stage: the weighted mean plan, the optional diagonal covariance update and the time shift."""

import warp as wp

from wmppi.kernels.weighting import COUNT_ALL_BAD

wp.set_module_options({"enable_backward": False})  # never differentiated: forward code only

__all__ = ["weighted_mean", "shift_plan"]


@wp.kernel
def weighted_mean(
    controls: wp.array3d[float],
    weights: wp.array[float],
    counts: wp.array[int],
    plan: wp.array2d[float],
    covariance: int,
    plan_star: wp.array2d[float],
    variance: wp.array2d[float],
    lanes: int,
):
    """``plan_star[t, i] = sum_k weights[k] * controls[k, t, i]``, one tiled block per ``(t, i)``.

    With ``covariance != 0`` also ``variance[t, i] = sum_k weights[k] * (controls[k, t, i] - plan_star[t, i])^2``.
    When every sample was bad (``counts[2] != 0``) the previous ``plan`` is kept. Each thread runs ``lanes`` lanes
    of the strided loops over the samples (see :func:`wmppi.kernels.weighting.compute_weights`).
    """
    j, thread = wp.tid()
    stride = wp.block_dim() * lanes
    nu = plan.shape[1]
    t = j // nu
    i = j - t * nu
    if counts[2] != 0:
        if thread == 0:
            plan_star[t, i] = plan[t, i]
            variance[t, i] = 0.0
        return
    sample_count = weights.shape[0]
    acc = float(0.0)
    for v in range(lanes):
        k = thread * lanes + v
        while k < sample_count:
            acc += weights[k] * controls[k, t, i]
            k += stride
    mean = wp.tile_sum(wp.tile(acc))[0]
    spread = float(0.0)
    if covariance != 0:
        for v in range(lanes):
            k = thread * lanes + v
            while k < sample_count:
                d = controls[k, t, i] - mean
                spread += weights[k] * d * d
                k += stride
        spread = wp.tile_sum(wp.tile(spread))[0]
    if thread == 0:
        plan_star[t, i] = mean
        variance[t, i] = spread


@wp.kernel
def shift_plan(
    plan_star: wp.array2d[float],
    counts: wp.array[int],
    covariance: int,
    variance: wp.array2d[float],
    covariance_rate: float,
    sigma_min: float,
    sigma: wp.array[float],
    plan: wp.array2d[float],
    command: wp.array[float],
    iteration: wp.array[int],
):
    """Warm start: ``plan[t] = plan_star[min(t + 1, T - 1)]``; ``command = plan_star[0]``; advance the iteration.

    With ``covariance != 0`` (and some good sample), ``sigma[i]`` moves by ``covariance_rate`` towards
    ``max(sqrt(mean_t variance[t, i]), sigma_min)``.
    """
    t, i = wp.tid()
    horizon = plan.shape[0]
    plan[t, i] = plan_star[wp.min(t + 1, horizon - 1), i]
    if t == 0:
        command[i] = plan_star[0, i]
        if covariance != 0 and counts[COUNT_ALL_BAD] == 0:
            var = float(0.0)
            for s in range(horizon):
                var += variance[s, i]
            std = wp.max(wp.sqrt(var / float(horizon)), sigma_min)
            sigma[i] = (1.0 - covariance_rate) * sigma[i] + covariance_rate * std
        if i == 0:
            iteration[0] = iteration[0] + 1
