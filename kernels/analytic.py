"""Analytic dynamics models as rollout kernels: MPPI needs no simulator.

Each kernel rolls out sample ``k`` over the horizon from one start state with explicit
(semi-implicit Euler) integration and writes the running cost of every step and a terminal cost.
"""

import warp as wp

__all__ = ["point_mass_states", "point_mass_costs", "rollout_unicycle", "rollout_integrator"]


@wp.kernel
def point_mass_states(
    controls: wp.array3d[float],
    start: wp.array[float],
    dt: float,
    states: wp.array2d[wp.vec4],
):
    """States of the planar double integrator after each step, in closed form. Launch over ``(K, T)``.

    ``v += a dt; p += v dt`` gives ``v_t = v_0 + dt sum_{s<=t} a_s`` and
    ``p_t = p_0 + dt (t + 1) v_0 + dt^2 sum_{s<=t} (t - s + 1) a_s``; ``states[k, t] = (p_t, v_t)``.
    The sums are stored linearly (Warp's adjoint of a dynamic loop is exact only then), so the rollout has
    exact tape gradients.
    """
    k, t = wp.tid()
    dv = wp.vec2(0.0, 0.0)
    dp = wp.vec2(0.0, 0.0)
    for s in range(t + 1):
        a_s = wp.vec2(controls[k, s, 0], controls[k, s, 1])
        dv += a_s
        dp += float(t - s + 1) * a_s
    c = dt * float(t + 1)
    dt2 = dt * dt
    states[k, t] = wp.vec4(start[0] + c * start[2] + dt2 * dp[0], start[1] + c * start[3] + dt2 * dp[1],
                           start[2] + dt * dv[0], start[3] + dt * dv[1])


@wp.kernel
def point_mass_costs(
    controls: wp.array3d[float],
    states: wp.array2d[wp.vec4],
    goal: wp.array[float],
    weights: wp.array[float],
    step_costs: wp.array2d[float],
    terminal_costs: wp.array[float],
):
    """Running cost ``w0 |p - goal|^2 + w1 |v|^2 + w2 |a|^2`` of each step, terminal cost
    ``w3 (|p - goal|^2 + |v|^2)``; ``weights = (w0, w1, w2, w3)``. Launch over ``(K, T)``."""
    k, t = wp.tid()
    x = states[k, t]
    e = wp.vec2(x[0] - goal[0], x[1] - goal[1])
    v = wp.vec2(x[2], x[3])
    a = wp.vec2(controls[k, t, 0], controls[k, t, 1])
    step_costs[k, t] = weights[0] * wp.dot(e, e) + weights[1] * wp.dot(v, v) + weights[2] * wp.dot(a, a)
    if t == controls.shape[1] - 1:
        terminal_costs[k] = weights[3] * (wp.dot(e, e) + wp.dot(v, v))


@wp.kernel
def rollout_unicycle(
    controls: wp.array3d[float],
    start: wp.array[float],
    goal: wp.array[float],
    weights: wp.array[float],
    dt: float,
    step_costs: wp.array2d[float],
    terminal_costs: wp.array[float],
):
    """Unicycle. State ``(x, y, theta)`` [m, m, rad], control ``(v, omega)`` [m/s, rad/s].

    ``x += v cos(theta) dt; y += v sin(theta) dt; theta += omega dt``; running cost
    ``w0 |p - goal_p|^2 + w1 (1 - cos(theta - goal_theta)) + w2 |u|^2``, terminal cost
    ``w3 (|p - goal_p|^2 + 1 - cos(theta - goal_theta))``; ``weights = (w0, w1, w2, w3)``.
    """
    k = wp.tid()
    x = start[0]
    y = start[1]
    theta = start[2]
    for t in range(controls.shape[1]):
        v = controls[k, t, 0]
        omega = controls[k, t, 1]
        x += v * wp.cos(theta) * dt
        y += v * wp.sin(theta) * dt
        theta += omega * dt
        ex = x - goal[0]
        ey = y - goal[1]
        yaw = 1.0 - wp.cos(theta - goal[2])
        step_costs[k, t] = weights[0] * (ex * ex + ey * ey) + weights[1] * yaw + weights[2] * (v * v + omega * omega)
    ex = x - goal[0]
    ey = y - goal[1]
    terminal_costs[k] = weights[3] * (ex * ex + ey * ey + 1.0 - wp.cos(theta - goal[2]))


@wp.kernel
def rollout_integrator(
    controls: wp.array3d[float],
    start: wp.array[float],
    goal: wp.array[float],
    weights: wp.array[float],
    dt: float,
    step_costs: wp.array2d[float],
    terminal_costs: wp.array[float],
):
    """Single integrator in ``nu`` dimensions: ``x += u dt``, any number of controls.

    Running cost ``w0 |x - goal|^2 + w2 |u|^2``, terminal cost ``w3 |x - goal|^2``; ``weights = (w0, w1, w2, w3)``,
    ``w1`` unused. ``start`` and ``goal`` have ``nu`` entries.
    """
    k = wp.tid()
    terminal = float(0.0)
    for i in range(controls.shape[2]):
        x = start[i]
        for t in range(controls.shape[1]):
            u = controls[k, t, i]
            x += u * dt
            e = x - goal[i]
            c = weights[0] * e * e + weights[2] * u * u
            if i == 0:
                step_costs[k, t] = c
            else:
                step_costs[k, t] = step_costs[k, t] + c
        e = x - goal[i]
        terminal += weights[3] * e * e
    terminal_costs[k] = terminal
