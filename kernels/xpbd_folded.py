"""One launch per solver iteration of XPBD's summed Jacobi mode: the solves, with the previous application folded in.

The summed Jacobi mode (``FusedXPBD.summed_jacobi``) runs each solver iteration as the contact, joint and mimic
solves, all reading the same poses, then one launch that applies their summed deltas. The application is a node of
its own on a rollout's critical path, once per iteration. :func:`folded_jacobi_iteration` removes it: iteration
``i`` reads the poses that iteration ``i - 1`` read and the deltas it left (``FoldedBodies``), and every solve
applies a body's pending delta where it reads the body (``folded_body``: the same arithmetic as the application,
so the same poses), while the launch's body threads write those applied poses for iteration ``i + 1`` into the
other of two pose buffers. A launch with ``solve`` 0 ends the substep: it applies the last deltas. The deltas
live in three slots, so that an iteration adds to one, reads the previous one and clears the next; the contact
impulses (where contact forces are observed) in two, the previous iteration's being weighted and accumulated by
the next launch, once its counts are complete. Each thread has one role, by its index: a joint, a mimic
follower, a contact row or a body, in that order.
"""

import warp as wp

from wmppi.kernels.xpbd import (
    FoldedBodies,
    FoldedSlot,
    accumulate_weighted_contact_impulse_row,
    clear_body,
    folded_body,
)
from wmppi.kernels.xpbd_folded_solves import (
    solve_body_contact_folded,
    solve_body_joints_folded,
    solve_joint_mimics_folded,
)

# No adjoint: FusedXPBD steps a differentiable state through Newton's own kernels, never this one, and the adjoint
# of its one large kernel made the CUDA build 14 times as long (sm_90 with NVRTC on 2 CPU cores: 731.0 s with it,
# 53.5 s without; benchmarks/RESULTS.md), longer than a GPU visit's call could wait.
wp.set_module_options({"enable_backward": False})


@wp.kernel
def folded_jacobi_iteration(
    bodies: FoldedBodies,
    solve: int,
    joint_rows: int,
    mimic_rows: int,
    contact_rows: int,
    # the joints (Newton's solve_body_joints' inputs but the poses)
    body_flags: wp.array[wp.int32],
    joint_type: wp.array[int],
    joint_enabled: wp.array[bool],
    joint_parent: wp.array[int],
    joint_child: wp.array[int],
    joint_X_p: wp.array[wp.transform],
    joint_X_c: wp.array[wp.transform],
    joint_limit_lower: wp.array[float],
    joint_limit_upper: wp.array[float],
    joint_qd_start: wp.array[int],
    joint_target_q_start: wp.array[int],
    joint_dof_dim: wp.array2d[int],
    joint_axis: wp.array[wp.vec3],
    joint_target_q: wp.array[float],
    joint_target_qd: wp.array[float],
    joint_target_ke: wp.array[float],
    joint_target_kd: wp.array[float],
    joint_mimic_joint: wp.array[int],
    joint_mimic_coeffs: wp.array[wp.vec2],
    joint_linear_compliance: float,
    joint_angular_compliance: float,
    angular_relaxation: float,
    linear_relaxation: float,
    # the contacts (Newton's solve_body_contact_positions' inputs but the poses)
    shape_body: wp.array[int],
    contact_count: wp.array[int],
    contact_point0: wp.array[wp.vec3],
    contact_point1: wp.array[wp.vec3],
    contact_surface_velocity: wp.array[wp.vec3],
    contact_offset0: wp.array[wp.vec3],
    contact_offset1: wp.array[wp.vec3],
    contact_normal: wp.array[wp.vec3],
    contact_thickness0: wp.array[float],
    contact_thickness1: wp.array[float],
    contact_shape0: wp.array[int],
    contact_shape1: wp.array[int],
    shape_material_mu: wp.array[float],
    shape_material_mu_torsional: wp.array[float],
    shape_material_mu_rolling: wp.array[float],
    contact_relaxation: float,
    dt: float,
    no_impulse: wp.array[wp.spatial_vector],
    # outputs
    out: FoldedSlot,
    clear: FoldedSlot,
    impulses: wp.array[wp.spatial_vector],
    previous_impulses: wp.array[wp.spatial_vector],
    contact_impulse: wp.array[wp.spatial_vector],
    q_out: wp.array[wp.transform],
    qd_out: wp.array[wp.spatial_vector],
):
    """One solver iteration (``solve`` != 0) or the end of a substep (``solve`` 0), ``dt`` the substep [s].

    Threads ``[0, joint_rows)`` solve a joint into ``out.joint_deltas``, the next ``mimic_rows`` (0 or the joint
    count) a mimic follower into ``out.mimic_deltas``, the next ``contact_rows`` a contact row into
    ``out.contact_deltas``, ``out.counts`` and ``impulses``, after adding the previous iteration's impulse of
    that row (``previous_impulses``, weighted by ``bodies.deltas.counts``) to ``contact_impulse`` where that is
    given;
    each solve reads its bodies through ``folded_body``. The remaining threads, one a body, write the body's
    folded pose and velocity to ``q_out`` and ``qd_out`` (where ``bodies.pending``) and clear its rows of
    ``clear``; the last launch (``solve`` 0) also clears the deltas it applied (their counts too, unless the
    contact impulses still need them: the caller then zeroes them).
    """
    tid = wp.tid()
    if tid < joint_rows:
        if solve != 0:
            solve_body_joints_folded(
                bodies, bodies.com, bodies.inv_m, bodies.inv_I, joint_type, joint_enabled, joint_parent,
                joint_child, joint_X_p, joint_X_c, joint_limit_lower, joint_limit_upper, joint_qd_start,
                joint_target_q_start, joint_dof_dim, joint_axis, joint_target_q, joint_target_qd, joint_target_ke,
                joint_target_kd, joint_linear_compliance, joint_angular_compliance, angular_relaxation,
                linear_relaxation, dt, out.joint_deltas, no_impulse, tid)
        return
    tid -= joint_rows
    if tid < mimic_rows:
        if solve != 0:
            solve_joint_mimics_folded(
                bodies, bodies.com, bodies.inv_m, bodies.inv_I, joint_type, joint_enabled, joint_parent,
                joint_child, joint_X_p, joint_X_c, joint_qd_start, joint_dof_dim, joint_axis, joint_mimic_joint,
                joint_mimic_coeffs, angular_relaxation, linear_relaxation, dt, out.mimic_deltas, no_impulse, tid)
        return
    tid -= mimic_rows
    if tid < contact_rows:
        if bodies.pending != 0 and contact_impulse:
            accumulate_weighted_contact_impulse_row(contact_count, previous_impulses, contact_shape0, contact_shape1,
                                                    shape_body, bodies.deltas.counts, contact_impulse, tid)
        if solve != 0:
            surface_velocity = wp.vec3(0.0)
            if contact_surface_velocity:
                surface_velocity = contact_surface_velocity[tid]
            solve_body_contact_folded(
                bodies, body_flags, bodies.com, bodies.inv_m, bodies.inv_I, shape_body, contact_count,
                contact_point0, contact_point1, surface_velocity, contact_offset0, contact_offset1, contact_normal,
                contact_thickness0, contact_thickness1, contact_shape0, contact_shape1, shape_material_mu,
                shape_material_mu_torsional, shape_material_mu_rolling, contact_relaxation, dt, out.contact_deltas,
                out.counts, impulses, tid)
        return
    b = tid - contact_rows
    if bodies.pending != 0:
        tf, qd = folded_body(bodies, b, dt)
        q_out[b] = tf
        qd_out[b] = qd
        if solve == 0:  # the applied deltas: nothing reads them any more (the counts, unless impulses do)
            counts = 1
            if contact_impulse:
                counts = 0
            clear_body(bodies.deltas, b, counts)
    clear_body(clear, b, 1)
