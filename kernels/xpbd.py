"""XPBD's position-delta application with the accumulators cleared in the same launch.

``apply_body_deltas_and_clear`` is Newton 1.8's ``newton._src.solvers.xpbd.kernels.apply_body_deltas``
(Apache-2.0, the same arithmetic line for line) plus two writes: it zeroes the body's delta and, where given,
its contact count once they are read. Newton's step zeroes both arrays with a memset before every constraint
solve instead; folding the clear into the kernel that consumes them removes three of the seven graph nodes of
every solver iteration (see :mod:`wmppi.fused_xpbd`). ``apply_contact_and_joint_deltas_and_clear`` applies the
contact and the joint deltas of one iteration in one launch, summed into one delta, for ``FusedXPBD``'s Jacobi
mode.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})  # never differentiated: forward code only


@wp.func
def apply_body_delta(
    tf: wp.transform,
    qd: wp.spatial_vector,
    com: wp.vec3,
    body_I: wp.mat33,
    inv_m: float,
    inv_I: wp.mat33,
    delta: wp.spatial_vector,
    weight: float,
    dt: float,
):
    """The pose and velocity of a body after a position delta: Newton 1.8's ``apply_body_deltas`` for one body,
    line for line (a static body, ``inv_m`` 0, keeps both)."""
    if inv_m == 0.0:
        return tf, qd
    v0 = wp.spatial_top(qd)
    w0 = wp.spatial_bottom(qd)

    p0 = wp.transform_get_translation(tf)
    q0 = wp.transform_get_rotation(tf)

    dp = wp.spatial_top(delta) * (inv_m * weight)
    dq = wp.spatial_bottom(delta) * weight

    wb = wp.quat_rotate_inv(q0, w0)
    dwb = inv_I * wp.quat_rotate_inv(q0, dq)
    # coriolis forces delta from dwb = (wb + dwb) I (wb + dwb) - wb I wb
    tb = wp.cross(dwb, body_I * (wb + dwb)) + wp.cross(wb, body_I * dwb)
    dw1 = wp.quat_rotate(q0, dwb - dt * inv_I * tb)

    q1 = q0 + 0.5 * wp.quat(dw1 * dt, 0.0) * q0
    q1 = wp.normalize(q1)

    x_com = p0 + wp.quat_rotate(q0, com)
    p1 = x_com + dp * dt
    p1 -= wp.quat_rotate(q1, com)

    v1 = v0 + dp
    w1 = w0 + dw1
    # as Newton: tiny velocities are snapped to zero
    if wp.length(v1) < 1e-4:
        v1 = wp.vec3(0.0)
    if wp.length(w1) < 1e-4:
        w1 = wp.vec3(0.0)
    return wp.transform(p1, q1), wp.spatial_vector(v1, w1)


@wp.func
def contact_weight(counts: wp.array[float], b: int) -> float:
    """``1 / n`` for a body that ``n`` > 0 contacts moved (1 without weighting, or with none)."""
    weight = 1.0
    if counts:
        n = counts[b]
        if n > 0.0:
            weight = 1.0 / n
    return weight


@wp.func
def take_delta(deltas: wp.array[wp.spatial_vector], tid: int) -> wp.spatial_vector:
    """A body's accumulated delta, cleared once read."""
    delta = deltas[tid]
    deltas[tid] = wp.spatial_vector()
    return delta


@wp.func
def take_weight(constraint_inv_weights: wp.array[float], tid: int) -> float:
    """:func:`contact_weight`, the count cleared once read."""
    weight = contact_weight(constraint_inv_weights, tid)
    if constraint_inv_weights:
        constraint_inv_weights[tid] = 0.0
    return weight


@wp.kernel
def apply_body_deltas_and_clear(
    q_in: wp.array[wp.transform],
    qd_in: wp.array[wp.spatial_vector],
    body_com: wp.array[wp.vec3],
    body_I: wp.array[wp.mat33],
    body_inv_m: wp.array[float],
    body_inv_I: wp.array[wp.mat33],
    deltas: wp.array[wp.spatial_vector],
    constraint_inv_weights: wp.array[float],
    dt: float,
    # outputs
    q_out: wp.array[wp.transform],
    qd_out: wp.array[wp.spatial_vector],
):
    tid = wp.tid()
    delta = take_delta(deltas, tid)
    weight = take_weight(constraint_inv_weights, tid)
    tf, qd = apply_body_delta(q_in[tid], qd_in[tid], body_com[tid], body_I[tid], body_inv_m[tid], body_inv_I[tid],
                              delta, weight, dt)
    q_out[tid] = tf
    qd_out[tid] = qd


@wp.kernel
def apply_contact_and_joint_deltas_and_clear(
    q_in: wp.array[wp.transform],
    qd_in: wp.array[wp.spatial_vector],
    body_com: wp.array[wp.vec3],
    body_I: wp.array[wp.mat33],
    body_inv_m: wp.array[float],
    body_inv_I: wp.array[wp.mat33],
    contact_deltas: wp.array[wp.spatial_vector],
    constraint_inv_weights: wp.array[float],
    joint_deltas: wp.array[wp.spatial_vector],
    mimic_deltas: wp.array[wp.spatial_vector],
    dt: float,
    # outputs
    q_out: wp.array[wp.transform],
    qd_out: wp.array[wp.spatial_vector],
):
    """One Jacobi step between XPBD's contact and joint blocks: the contact, joint and mimic solves all read
    ``q_in``; the contacts' delta weighted by their count (as Newton weights it), plus the joints' and the
    mimics' (``mimic_deltas`` may be empty), is applied once, from ``q_in``. ``dt`` is the substep [s]. Every delta
    and count is cleared once read."""
    tid = wp.tid()
    dc = take_delta(contact_deltas, tid)
    weight = take_weight(constraint_inv_weights, tid)
    dj = take_delta(joint_deltas, tid)
    if mimic_deltas:
        dj = dj + take_delta(mimic_deltas, tid)
    tf, qd = apply_body_delta(q_in[tid], qd_in[tid], body_com[tid], body_I[tid], body_inv_m[tid], body_inv_I[tid],
                              dc * weight + dj, 1.0, dt)
    q_out[tid] = tf
    qd_out[tid] = qd


@wp.func
def accumulate_weighted_contact_impulse_row(
    contact_count: wp.array[int],
    contact_impulse_iter: wp.array[wp.spatial_vector],
    contact_shape0: wp.array[int],
    contact_shape1: wp.array[int],
    shape_body: wp.array[int],
    constraint_inv_weight: wp.array[float],
    contact_impulse: wp.array[wp.spatial_vector],
    tid: int,
):
    """Newton 1.8's ``accumulate_weighted_contact_impulse`` for contact row ``tid`` (same arithmetic), zeroing
    the iteration's impulse once read."""
    count = contact_count[0]
    if tid >= count:
        return

    impulse = contact_impulse_iter[tid]
    contact_impulse_iter[tid] = wp.spatial_vector()

    weight = 1.0
    if constraint_inv_weight:
        n_a = 0.0
        n_b = 0.0
        shape_a = contact_shape0[tid]
        if shape_a >= 0:
            body_a = shape_body[shape_a]
            if body_a >= 0:
                n_a = constraint_inv_weight[body_a]
        shape_b = contact_shape1[tid]
        if shape_b >= 0:
            body_b = shape_body[shape_b]
            if body_b >= 0:
                n_b = constraint_inv_weight[body_b]
        n_sum = n_a + n_b
        if n_sum > 0.0:
            if n_a == 0.0:
                weight = 1.0 / n_b
            elif n_b == 0.0:
                weight = 1.0 / n_a
            else:
                weight = 2.0 / n_sum

    scaled = wp.spatial_vector(
        wp.spatial_top(impulse) * weight,
        wp.spatial_bottom(impulse) * weight,
    )
    wp.atomic_add(contact_impulse, tid, scaled)


@wp.kernel
def accumulate_weighted_contact_impulse_and_clear(
    contact_count: wp.array[int],
    contact_impulse_iter: wp.array[wp.spatial_vector],
    contact_shape0: wp.array[int],
    contact_shape1: wp.array[int],
    shape_body: wp.array[int],
    constraint_inv_weight: wp.array[float],
    # output (accumulated across iterations)
    contact_impulse: wp.array[wp.spatial_vector],
):
    """Newton 1.8's ``accumulate_weighted_contact_impulse`` (same arithmetic) that zeroes the iteration's impulse
    once read, so the next contact solve needs no memset. The contact solve adds only to ``tid < count``, the
    rows this kernel reads and clears, so the rows stay zero between iterations and between steps."""
    accumulate_weighted_contact_impulse_row(contact_count, contact_impulse_iter, contact_shape0, contact_shape1,
                                            shape_body, constraint_inv_weight, contact_impulse, wp.tid())
