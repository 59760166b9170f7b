"""Refinement stage: gradient steps on plans from a tape, accepted only where the cost went down."""

import warp as wp

__all__ = ["discounted_total", "select_best", "load_plans", "gradient_norms", "gradient_step", "accept_better",
           "count_accepted", "store_best_plan"]


@wp.kernel
def discounted_total(
    step_costs: wp.array2d[float],
    terminal_costs: wp.array2d[float],
    gamma: float,
    total: wp.array[float],
):
    """``total[m] = sum_t gamma^t step_costs[m, t] + terminal_costs[m, 0]`` (differentiable)."""
    m, t = wp.tid()
    wp.atomic_add(total, m, wp.pow(gamma, float(t)) * step_costs[m, t])
    if t == 0:
        wp.atomic_add(total, m, terminal_costs[m, 0])


@wp.kernel
def load_plans(
    plan_star: wp.array2d[float],
    controls: wp.array3d[float],
    best: wp.array[int],
    plans: wp.array3d[float],
):
    """Plan 0 is ``plan_star``; plan ``m > 0`` is sample ``best[m]`` (see :func:`select_best`).

    Launch over (M, T, nu)."""
    m, t, i = wp.tid()
    if m == 0:
        plans[0, t, i] = plan_star[t, i]
        return
    plans[m, t, i] = controls[best[m], t, i]


@wp.kernel
def select_best(costs: wp.array[float], best: wp.array[int]):
    """``best[1:]`` = indices of the ``len(best) - 1`` lowest finite costs, ascending (one thread)."""
    count = best.shape[0]
    for m in range(1, count):
        lowest = float(wp.inf)
        index = int(0)
        for k in range(costs.shape[0]):
            c = costs[k]
            taken = bool(False)
            for n in range(1, m):
                if best[n] == k:
                    taken = True
            if not taken and c < lowest:
                lowest = c
                index = k
        best[m] = index


@wp.kernel
def gradient_step(
    plans: wp.array3d[float],
    grad: wp.array3d[float],
    grad_norm_max: float,
    learning_rate: float,
    scale: float,
    norms: wp.array[float],
    u_min: wp.array[float],
    u_max: wp.array[float],
    trial: wp.array3d[float],
):
    """``trial = clamp(plans - scale * learning_rate * g)``, ``g`` the gradient clipped to norm ``grad_norm_max``.

    ``norms[m]`` is the gradient norm of plan ``m`` (computed by :func:`gradient_norms`); NaN gradients leave
    the plan unchanged.
    """
    m, t, i = wp.tid()
    g = grad[m, t, i]
    n = norms[m]
    if not (wp.isfinite(n) and wp.isfinite(g)):
        g = 0.0
        n = 0.0
    if grad_norm_max > 0.0 and n > grad_norm_max:
        g = g * grad_norm_max / n
    trial[m, t, i] = wp.clamp(plans[m, t, i] - scale * learning_rate * g, u_min[i], u_max[i])


@wp.kernel
def gradient_norms(grad: wp.array3d[float], norms: wp.array[float]):
    """``norms[m] = |grad[m]|`` (one thread per plan)."""
    m = wp.tid()
    acc = float(0.0)
    for t in range(grad.shape[1]):
        for i in range(grad.shape[2]):
            g = grad[m, t, i]
            acc += g * g
    norms[m] = wp.sqrt(acc)


@wp.kernel
def accept_better(
    trial_cost: wp.array[float],
    trial: wp.array3d[float],
    cost: wp.array[float],
    plans: wp.array3d[float],
    accepted: wp.array[int],
):
    """Where ``trial_cost[m] < cost[m]`` (finite): ``plans[m] = trial[m]``, ``cost[m] = trial_cost[m]``, flag it.

    ``accepted[m]`` becomes 1 (one flag per plan, however many line-search trials improve it).
    """
    m = wp.tid()
    c = trial_cost[m]
    if wp.isfinite(c) and c < cost[m]:
        for t in range(plans.shape[1]):
            for i in range(plans.shape[2]):
                plans[m, t, i] = trial[m, t, i]
        cost[m] = c
        accepted[m] = 1


@wp.kernel
def count_accepted(flags: wp.array[int], total: wp.array[int]):
    """``total[0] += flags[m]``, then clear the flag: accepted gradient steps, once per plan and step."""
    m = wp.tid()
    wp.atomic_add(total, 0, flags[m])
    flags[m] = 0


@wp.kernel
def store_best_plan(plans: wp.array3d[float], cost: wp.array[float], plan_star: wp.array2d[float]):
    """``plan_star`` = the plan of the lowest finite cost (plan 0, the refined mean, on ties). Launch over (T, nu)."""
    t, i = wp.tid()
    best = int(0)
    lowest = cost[0]
    for m in range(1, plans.shape[0]):
        if wp.isfinite(cost[m]) and (not wp.isfinite(lowest) or cost[m] < lowest):
            lowest = cost[m]
            best = m
    plan_star[t, i] = plans[best, t, i]
