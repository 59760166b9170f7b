"""Trace stage: record the paths of chosen bodies in every rollout, and gather the ones a viewer draws.

Worlds are homogeneous replicas laid out contiguously, so body ``i`` of world ``w`` is ``w * bodies_per_world + i``.
"""

import warp as wp

__all__ = ["record_positions", "gather_traces", "best_and_weighted_paths"]


@wp.kernel
def record_positions(
    body_q: wp.array(dtype=wp.transform),
    bodies_per_world: int,
    bodies: wp.array(dtype=int),
    step: int,
    traces: wp.array3d(dtype=wp.vec3),
):
    """``traces[b, w, step]`` = position of body ``bodies[b]`` in world ``w`` [m]. Launch over ``(B, K)``."""
    b, w = wp.tid()
    traces[b, w, step] = wp.transform_get_translation(body_q[w * bodies_per_world + bodies[b]])


@wp.kernel
def gather_traces(
    traces: wp.array3d(dtype=wp.vec3),
    samples: wp.array(dtype=int),
    costs: wp.array(dtype=float),
    out_paths: wp.array3d(dtype=wp.vec3),
    out_costs: wp.array(dtype=float),
):
    """``out_paths[b, n, t] = traces[b, samples[n], t]`` and ``out_costs[n] = costs[samples[n]]``.

    Launch over ``(B, N, T)``.
    """
    b, n, t = wp.tid()
    k = samples[n]
    out_paths[b, n, t] = traces[b, k, t]
    if b == 0 and t == 0:
        out_costs[n] = costs[k]


@wp.kernel
def best_and_weighted_paths(
    traces: wp.array3d(dtype=wp.vec3),
    weights: wp.array(dtype=float),
    counts: wp.array(dtype=int),
    best_slot: int,
    out_best: wp.array2d(dtype=wp.vec3),
    out_weighted: wp.array2d(dtype=wp.vec3),
):
    """The lowest-cost rollout's path (sample ``counts[best_slot]``; zeros if none) and the weighted mean path
    ``sum_k w_k p_k(t)`` (what the update's weights average to). Launch over ``(B, T)``."""
    b, t = wp.tid()
    best = counts[best_slot]
    if best >= 0:
        out_best[b, t] = traces[b, best, t]
    else:
        out_best[b, t] = wp.vec3(0.0)
    acc = wp.vec3(0.0)
    for k in range(traces.shape[1]):
        w = weights[k]
        if w > 0.0:
            acc += w * traces[b, k, t]
    out_weighted[b, t] = acc
