"""Weighting stage: discounted costs, importance weights and the adaptive inverse temperature beta.

One kernel, launched as a single tiled block (``wp.launch_tiled(..., dim=[1], block_dim=...)``): every
reduction over the K samples is a block reduction, so results are deterministic and beta and eta never
leave the device. Samples whose cost is NaN or infinite get zero weight and are counted.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})  # never differentiated: forward code only

__all__ = ["compute_weights", "discounted_cost", "BETA_BISECTION", "BETA_MULTIPLICATIVE", "STAT_ETA", "STAT_BETA",
           "STAT_MIN_COST", "STAT_MEAN_COST", "COUNT_BEST", "COUNT_BAD", "COUNT_ALL_BAD", "COUNT_BAND_MISSED",
           "PARAM_GAMMA", "PARAM_ETA_LOWER", "PARAM_ETA_UPPER", "PARAM_BETA_STEP", "PARAM_BETA_STEP_UP",
           "PARAM_BETA_MIN", "PARAM_BETA_MAX", "PARAM_COUNT", "weighting_params"]

# the ``rule`` of compute_weights (``MPPIConfig.beta_rule``)
BETA_BISECTION = wp.constant(0)
BETA_MULTIPLICATIVE = wp.constant(1)

# layout of the ``stats`` (float) and ``counts`` (int) diagnostics arrays
STAT_ETA = wp.constant(0)
STAT_BETA = wp.constant(1)
STAT_MIN_COST = wp.constant(2)
STAT_MEAN_COST = wp.constant(3)
COUNT_BEST = wp.constant(0)
COUNT_BAD = wp.constant(1)
COUNT_ALL_BAD = wp.constant(2)
COUNT_BAND_MISSED = wp.constant(3)

# layout of compute_weights' ``params`` (float): the options read on the device every iteration
PARAM_GAMMA = wp.constant(0)
PARAM_ETA_LOWER = wp.constant(1)
PARAM_ETA_UPPER = wp.constant(2)
PARAM_BETA_STEP = wp.constant(3)
PARAM_BETA_STEP_UP = wp.constant(4)
PARAM_BETA_MIN = wp.constant(5)
PARAM_BETA_MAX = wp.constant(6)
PARAM_COUNT = 7


def weighting_params(gamma: float, eta_lower: float, eta_upper: float, beta_step: float, beta_step_up: float,
                     beta_min: float, beta_max: float) -> list[float]:
    """The host values of compute_weights' ``params``, in their ``PARAM_*`` order."""
    return [gamma, eta_lower, eta_upper, beta_step, beta_step_up, beta_min, beta_max]


@wp.func
def discounted_cost(step_costs: wp.array2d[float], terminal_costs: wp.array[float], k: int,
                    gamma: float) -> float:
    """``sum_t gamma^t step_costs[k, t] + terminal_costs[k]``."""
    cost = float(0.0)
    discount = float(1.0)
    for t in range(step_costs.shape[1]):
        cost += discount * step_costs[k, t]
        discount *= gamma
    return cost + terminal_costs[k]


@wp.kernel
def compute_weights(
    step_costs: wp.array2d[float],
    terminal_costs: wp.array[float],
    params: wp.array[float],
    rule: int,
    bisection_steps: int,
    beta_state: wp.array[float],
    costs: wp.array[float],
    weights: wp.array[float],
    stats: wp.array[float],
    counts: wp.array[int],
    lanes: int,
):
    """``C_k = sum_t gamma^t step_costs[k, t] + terminal_costs[k]``; ``w_k = exp(-(C_k - min C) / beta) / eta``.

    ``params`` holds gamma, eta_lower, eta_upper, beta_step, beta_step_up, beta_min and beta_max at the
    ``PARAM_*`` indices (:func:`weighting_params`): a device array, so that the host changes them between
    iterations of a captured graph.

    ``beta_state[0]`` is the beta of the previous iteration. With ``rule == BETA_BISECTION`` it is kept when
    eta already lies in ``[eta_lower, eta_upper]``, else replaced by a bisection on log beta over
    ``[beta_min, beta_max]`` that stops as soon as eta lands in the band. With ``BETA_MULTIPLICATIVE`` this
    iteration's weights use ``beta_state[0]``, and the next beta is one step towards the band:
    ``beta * (1 - beta_step)`` when eta is above it, ``beta * (1 + beta_step_up)`` when below.
    Writes ``costs`` (+inf for non-finite samples), ``weights``, ``stats`` (eta, beta used, min cost, mean cost
    of the finite samples) and ``counts`` (best sample, non-finite samples, all-bad flag, band-missed flag).

    Each of the block's threads runs ``lanes`` lanes of the strided loops over the samples (stride ``block_dim *
    lanes``): 1 on a GPU; more on the CPU, whose blocks have one thread, to run the strided path there (tests).
    """
    _, thread = wp.tid()
    stride = wp.block_dim() * lanes
    sample_count = costs.shape[0]
    gamma = params[PARAM_GAMMA]
    eta_lower = params[PARAM_ETA_LOWER]
    eta_upper = params[PARAM_ETA_UPPER]
    beta_step = params[PARAM_BETA_STEP]
    beta_step_up = params[PARAM_BETA_STEP_UP]
    beta_min = params[PARAM_BETA_MIN]
    beta_max = params[PARAM_BETA_MAX]

    local_min = float(wp.inf)
    local_sum = float(0.0)
    local_bad = int(0)
    for v in range(lanes):
        k = thread * lanes + v
        while k < sample_count:
            cost = discounted_cost(step_costs, terminal_costs, k, gamma)
            if wp.isfinite(cost):
                local_min = wp.min(local_min, cost)
                local_sum += cost
            else:
                cost = wp.inf
                local_bad += 1
            costs[k] = cost
            k += stride
    min_cost = wp.tile_min(wp.tile(local_min))[0]
    bad = wp.tile_sum(wp.tile(local_bad))[0]
    total = wp.tile_sum(wp.tile(local_sum))[0]
    good = sample_count - bad

    local_best = sample_count
    for v in range(lanes):
        k = thread * lanes + v
        while k < sample_count:
            if costs[k] == min_cost:
                local_best = wp.min(local_best, k)
            k += stride
    best = wp.tile_min(wp.tile(local_best))[0]

    beta = beta_state[0]
    if good == 0:
        for v in range(lanes):
            k = thread * lanes + v
            while k < sample_count:
                weights[k] = 0.0
                k += stride
        if thread == 0:
            stats[0] = 0.0
            stats[1] = beta
            stats[2] = wp.inf
            stats[3] = wp.inf
            counts[0] = -1
            counts[1] = bad
            counts[2] = 1
            counts[3] = 1
        return

    # eta at the previous beta
    local_eta = float(0.0)
    for v in range(lanes):
        k = thread * lanes + v
        while k < sample_count:
            local_eta += wp.exp(-(costs[k] - min_cost) / beta)
            k += stride
    eta = wp.tile_sum(wp.tile(local_eta))[0]

    in_band = eta >= eta_lower and eta <= eta_upper
    if rule == BETA_BISECTION and not in_band:
        lo = wp.log(beta_min)
        hi = wp.log(beta_max)
        for _step in range(bisection_steps):
            mid = 0.5 * (lo + hi)
            beta = wp.exp(mid)
            local_eta = float(0.0)
            for v in range(lanes):
                k = thread * lanes + v
                while k < sample_count:
                    local_eta += wp.exp(-(costs[k] - min_cost) / beta)
                    k += stride
            eta = wp.tile_sum(wp.tile(local_eta))[0]
            if eta > eta_upper:
                hi = mid
            elif eta < eta_lower:
                lo = mid
            else:
                break
        in_band = eta >= eta_lower and eta <= eta_upper

    inv_eta = 1.0 / eta
    for v in range(lanes):
        k = thread * lanes + v
        while k < sample_count:
            weights[k] = wp.exp(-(costs[k] - min_cost) / beta) * inv_eta
            k += stride

    next_beta = beta
    if rule == BETA_MULTIPLICATIVE:
        if eta > eta_upper:
            next_beta = beta * (1.0 - beta_step)
        elif eta < eta_lower:
            next_beta = beta * (1.0 + beta_step_up)
        next_beta = wp.clamp(next_beta, beta_min, beta_max)
    if thread == 0:
        beta_state[0] = next_beta
        stats[STAT_ETA] = eta
        stats[STAT_BETA] = beta
        stats[STAT_MIN_COST] = min_cost
        stats[STAT_MEAN_COST] = total / float(good)
        counts[COUNT_BEST] = best
        counts[COUNT_BAD] = bad
        counts[COUNT_ALL_BAD] = 0
        counts[COUNT_BAND_MISSED] = wp.where(in_band, 0, 1)
