"""Sharding stage: per-shard partial reductions, combined across devices into the exact global weights.

A shard holds samples ``first, first + 1, ...`` of the global set. Each kernel reduces its own samples in
one tiled block (deterministic); the host adds the few partial numbers of all shards.
"""

import warp as wp

from wmppi.kernels.weighting import discounted_cost

wp.set_module_options({"enable_backward": False})  # never differentiated: forward code only

__all__ = ["shard_costs", "shard_eta", "shard_weighted_sum"]


@wp.kernel
def shard_costs(
    step_costs: wp.array2d[float],
    terminal_costs: wp.array[float],
    gamma: float,
    first: int,
    costs: wp.array[float],
    partial: wp.array[float],
):
    """Discounted costs (+inf when not finite) and ``partial = (min, sum of finite, finite count, argmin)``."""
    _, lane = wp.tid()
    stride = wp.block_dim()
    n = costs.shape[0]
    local_min = float(wp.inf)
    local_sum = float(0.0)
    local_good = float(0.0)
    k = lane
    while k < n:
        cost = discounted_cost(step_costs, terminal_costs, k, gamma)
        if wp.isfinite(cost):
            local_min = wp.min(local_min, cost)
            local_sum += cost
            local_good += 1.0
        else:
            cost = wp.inf
        costs[k] = cost
        k += stride
    min_cost = wp.tile_min(wp.tile(local_min))[0]
    total = wp.tile_sum(wp.tile(local_sum))[0]
    good = wp.tile_sum(wp.tile(local_good))[0]
    local_best = n
    k = lane
    while k < n:
        if costs[k] == min_cost and local_best == n:
            local_best = k
        k += stride
    best = wp.tile_min(wp.tile(local_best))[0]
    if lane == 0:
        partial[0] = min_cost
        partial[1] = total
        partial[2] = good
        partial[3] = float(best + first)


@wp.kernel
def shard_eta(costs: wp.array[float], min_cost: float, beta: float, out: wp.array[float]):
    """``out[0] = sum_k exp(-(C_k - min_cost) / beta)`` over the shard's samples (0 for non-finite ones)."""
    _, lane = wp.tid()
    stride = wp.block_dim()
    acc = float(0.0)
    k = lane
    while k < costs.shape[0]:
        acc += wp.exp(-(costs[k] - min_cost) / beta)
        k += stride
    eta = wp.tile_sum(wp.tile(acc))[0]
    if lane == 0:
        out[0] = eta


@wp.kernel
def shard_weighted_sum(
    controls: wp.array3d[float],
    costs: wp.array[float],
    min_cost: float,
    beta: float,
    inv_eta: float,
    weights: wp.array[float],
    sums: wp.array2d[float],
):
    """``sums[t, i] = sum_k w_k controls[k, t, i]`` with the global ``w_k = exp(-(C_k - min) / beta) / eta``.

    One tiled block per ``(t, i)``; block 0 also writes the shard's ``weights``.
    """
    j, lane = wp.tid()
    stride = wp.block_dim()
    nu = sums.shape[1]
    t = j // nu
    i = j - t * nu
    acc = float(0.0)
    k = lane
    while k < costs.shape[0]:
        w = wp.exp(-(costs[k] - min_cost) / beta) * inv_eta
        if j == 0:
            weights[k] = w
        acc += w * controls[k, t, i]
        k += stride
    total = wp.tile_sum(wp.tile(acc))[0]
    if lane == 0:
        sums[t, i] = total
