"""Newton's XPBD joint solve split into rows: its arithmetic, in more and shorter GPU threads.

Newton's ``solve_body_joints`` solves a joint's three linear and three angular constraint rows in one thread. Every
row reads the poses the iteration started from and adds to the joint's two bodies, so the rows are independent:
:func:`solve_body_joint_rows` runs them in ``parts`` threads per joint (1: one thread, the rows in Newton's order
and sum, so bit for bit Newton's deltas; 2: the linear and the angular rows apart; 3: two rows a thread; 6: a row
a thread), each adding its rows' deltas to the bodies atomically. Fewer rows a thread make a shorter dependent
chain: a GPU's joint solve is latency-bound (14,336 threads at pick's K = 1024).

The prologue (poses, joint frames, targets and limits, the swing-twist decomposition) is recomputed by each thread
that needs it, expression for expression as Newton 1.8 writes it (``newton/_src/solvers/xpbd/kernels.py``), so
the deltas differ from Newton's only in the order in which the rows' floating-point sums meet.
"""

import warp as wp
from newton._src.math import vec_max, vec_min
from newton._src.sim import JointType
from newton._src.sim.articulation import eval_angular_coordinates
from newton._src.solvers.xpbd.kernels import (
    compute_angular_correction,
    compute_positional_correction,
    update_joint_axis_limits,
    update_joint_axis_weighted_target,
)

PARTS = (1, 2, 3, 6)
"""The threads per joint that :func:`solve_body_joint_rows` supports (a divisor of the six rows)."""


@wp.func
def axis_targets_and_limits(
    joint_axis: wp.array[wp.vec3],
    joint_limit_lower: wp.array[float],
    joint_limit_upper: wp.array[float],
    joint_target_q: wp.array[float],
    joint_target_qd: wp.array[float],
    joint_target_ke: wp.array[float],
    joint_target_kd: wp.array[float],
    axis_start: int,
    target_start: int,
    count: int,
):
    """The per-axis limits, position target and stiffness, velocity target and damping of ``count`` (<= 3) axes
    from ``axis_start``: (lower, upper, target_pos, stiffness, target_vel, damping), each a vec3."""
    axis_limits = wp.spatial_vector(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    axis_target_pos_ke = wp.spatial_vector()
    axis_target_vel_kd = wp.spatial_vector()
    for k in range(3):
        if k < count:
            axis_idx = axis_start + k
            axis = joint_axis[axis_idx]
            if k == 0:
                lo_temp = axis * joint_limit_lower[axis_idx]
                up_temp = axis * joint_limit_upper[axis_idx]
                axis_limits = wp.spatial_vector(vec_min(lo_temp, up_temp), vec_max(lo_temp, up_temp))
            else:
                axis_limits = update_joint_axis_limits(
                    axis, joint_limit_lower[axis_idx], joint_limit_upper[axis_idx], axis_limits
                )
            ke = joint_target_ke[axis_idx]
            kd = joint_target_kd[axis_idx]
            target_pos = joint_target_q[target_start + k]
            target_vel = joint_target_qd[axis_idx]
            if ke > 0.0:
                axis_target_pos_ke = update_joint_axis_weighted_target(axis, target_pos, ke, axis_target_pos_ke)
            if kd > 0.0:
                axis_target_vel_kd = update_joint_axis_weighted_target(axis, target_vel, kd, axis_target_vel_kd)
    axis_target_pos = wp.spatial_top(axis_target_pos_ke)
    axis_stiffness = wp.spatial_bottom(axis_target_pos_ke)
    axis_target_vel = wp.spatial_top(axis_target_vel_kd)
    axis_damping = wp.spatial_bottom(axis_target_vel_kd)
    for i in range(3):
        if axis_stiffness[i] > 0.0:
            axis_target_pos[i] /= axis_stiffness[i]
    for i in range(3):
        if axis_damping[i] > 0.0:
            axis_target_vel[i] /= axis_damping[i]
    return (wp.spatial_top(axis_limits), wp.spatial_bottom(axis_limits), axis_target_pos, axis_stiffness,
            axis_target_vel, axis_damping)


@wp.func
def row_error(e: float, lower: float, upper: float, target_pos: float, stiffness: float, damping_in: float,
              compliance_in: float):
    """A row's position error, compliance and damping: its limits first, then its drive (Newton's rule)."""
    err = 0.0
    compliance = compliance_in
    damping = 0.0
    if e < lower:
        err = e - lower
    elif e > upper:
        err = e - upper
    else:
        target = wp.clamp(target_pos, lower, upper)
        if stiffness > 0.0:
            err = e - target
            compliance = 1.0 / stiffness
            damping = damping_in
        elif damping_in > 0.0:
            damping = damping_in
            compliance = 1.0 / damping_in
    return err, compliance, damping


@wp.kernel
def solve_body_joint_rows(
    body_q: wp.array[wp.transform],
    body_qd: wp.array[wp.spatial_vector],
    body_com: wp.array[wp.vec3],
    body_inv_m: wp.array[float],
    body_inv_I: wp.array[wp.mat33],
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
    joint_linear_compliance: float,
    joint_angular_compliance: float,
    angular_relaxation: float,
    linear_relaxation: float,
    dt: float,
    parts: int,
    deltas: wp.array[wp.spatial_vector],
):
    """Launched over ``(parts, joint_count)``: thread ``(part, joint)`` solves the joint's rows
    ``[6 part / parts, 6 (part + 1) / parts)`` (0 to 2 linear, 3 to 5 angular) and adds their deltas."""
    part, tid = wp.tid()
    type = joint_type[tid]
    if not joint_enabled[tid]:
        return
    if type == JointType.FREE or type == JointType.ROD:
        return
    row_begin = 6 * part // parts
    row_end = 6 * (part + 1) // parts
    id_c = joint_child[tid]
    id_p = joint_parent[tid]
    X_pj = joint_X_p[tid]
    X_cj = joint_X_c[tid]

    X_wp = X_pj
    m_inv_p = 0.0
    I_inv_p = wp.mat33(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    pose_p = X_pj
    com_p = wp.vec3(0.0)
    vel_p = wp.vec3(0.0)
    omega_p = wp.vec3(0.0)
    if id_p >= 0:
        pose_p = body_q[id_p]
        X_wp = pose_p * X_wp
        com_p = body_com[id_p]
        m_inv_p = body_inv_m[id_p]
        I_inv_p = body_inv_I[id_p]
        vel_p = wp.spatial_top(body_qd[id_p])
        omega_p = wp.spatial_bottom(body_qd[id_p])
    pose_c = body_q[id_c]
    X_wc = pose_c * X_cj
    com_c = body_com[id_c]
    m_inv_c = body_inv_m[id_c]
    I_inv_c = body_inv_I[id_c]
    vel_c = wp.spatial_top(body_qd[id_c])
    omega_c = wp.spatial_bottom(body_qd[id_c])
    if m_inv_p == 0.0 and m_inv_c == 0.0:
        return

    lin_delta_p = wp.vec3(0.0)
    ang_delta_p = wp.vec3(0.0)
    lin_delta_c = wp.vec3(0.0)
    ang_delta_c = wp.vec3(0.0)

    rel_pose = wp.transform_inverse(X_wp) * X_wc
    rel_p = wp.transform_get_translation(rel_pose)
    x_p = wp.transform_get_translation(X_wp)
    x_c = wp.transform_get_translation(X_wc)
    axis_start = joint_qd_start[tid]
    target_axis_start = joint_target_q_start[tid]
    lin_axis_count = joint_dof_dim[tid, 0]
    ang_axis_count = joint_dof_dim[tid, 1]
    world_com_p = wp.transform_point(pose_p, com_p)
    world_com_c = wp.transform_point(pose_c, com_c)

    if row_begin < 3:  # the linear rows
        if type == JointType.DISTANCE:  # one row, solved by the thread that holds row 0
            r_p = x_p - world_com_p
            r_c = x_c - world_com_c
            lower = joint_limit_lower[axis_start]
            upper = joint_limit_upper[axis_start]
            anchor_delta = x_c - x_p
            d = wp.length(anchor_delta)
            err = 0.0
            if lower >= 0.0 and d < lower:
                err = d - lower
            elif upper >= 0.0 and d > upper:
                err = d - upper
            if row_begin == 0 and not (lower < 0.0 and upper < 0.0) and wp.abs(err) > 1e-9:
                linear_c = wp.vec3(0.0)
                if d > 1e-9:
                    linear_c = anchor_delta / d
                else:
                    com_delta = world_com_c - world_com_p
                    if wp.length_sq(com_delta) > 1e-18:
                        linear_c = wp.normalize(com_delta)
                    else:
                        linear_c = wp.transform_vector(X_wp, wp.vec3(1.0, 0.0, 0.0))
                linear_p = -linear_c
                angular_p = -wp.cross(r_p, linear_c)
                angular_c = wp.cross(r_c, linear_c)
                derr = (wp.dot(linear_p, vel_p) + wp.dot(linear_c, vel_c) + wp.dot(angular_p, omega_p)
                        + wp.dot(angular_c, omega_c))
                compliance = joint_linear_compliance
                ke = joint_target_ke[axis_start]
                if ke > 0.0:
                    compliance = 1.0 / ke
                damping = joint_target_kd[axis_start]
                d_lambda = compute_positional_correction(err, derr, pose_p, pose_c, m_inv_p, m_inv_c, I_inv_p,
                                                         I_inv_c, linear_p, linear_c, angular_p, angular_c, 0.0,
                                                         compliance, damping, dt)
                lin_delta_p += linear_p * (d_lambda * linear_relaxation)
                ang_delta_p += angular_p * (d_lambda * angular_relaxation)
                lin_delta_c += linear_c * (d_lambda * linear_relaxation)
                ang_delta_c += angular_c * (d_lambda * angular_relaxation)
        else:
            lower3, upper3, target_pos3, stiffness3, target_vel3, damping3 = axis_targets_and_limits(
                joint_axis, joint_limit_lower, joint_limit_upper, joint_target_q, joint_target_qd, joint_target_ke,
                joint_target_kd, axis_start, target_axis_start, lin_axis_count)
            # the admissible point: limits project to their boundary, a position drive to its target
            projected_rel_p = rel_p
            for dim in range(3):
                if rel_p[dim] < lower3[dim]:
                    projected_rel_p[dim] = lower3[dim]
                elif rel_p[dim] > upper3[dim]:
                    projected_rel_p[dim] = upper3[dim]
                elif stiffness3[dim] > 0.0:
                    projected_rel_p[dim] = wp.clamp(target_pos3[dim], lower3[dim], upper3[dim])
            frame_p = wp.quat_to_matrix(wp.transform_get_rotation(X_wp))
            r_p = wp.transform_point(X_wp, projected_rel_p) - world_com_p
            r_c = x_c - world_com_c
            for dim in range(3):
                if dim >= row_begin and dim < row_end:
                    e = rel_p[dim]
                    linear_c = wp.vec3(frame_p[0, dim], frame_p[1, dim], frame_p[2, dim])
                    linear_p = -linear_c
                    angular_p = -wp.cross(r_p, linear_c)
                    angular_c = wp.cross(r_c, linear_c)
                    derr = (wp.dot(linear_p, vel_p) + wp.dot(linear_c, vel_c) + wp.dot(angular_p, omega_p)
                            + wp.dot(angular_c, omega_c))
                    derr_rel = derr - target_vel3[dim]
                    err, compliance, damping = row_error(e, lower3[dim], upper3[dim], target_pos3[dim],
                                                         stiffness3[dim], damping3[dim], joint_linear_compliance)
                    if wp.abs(err) > 1e-9 or wp.abs(derr_rel) > 1e-9:
                        d_lambda = compute_positional_correction(err, derr_rel, pose_p, pose_c, m_inv_p, m_inv_c,
                                                                 I_inv_p, I_inv_c, linear_p, linear_c, angular_p,
                                                                 angular_c, 0.0, compliance, damping, dt)
                        lin_delta_p += linear_p * (d_lambda * linear_relaxation)
                        ang_delta_p += angular_p * (d_lambda * angular_relaxation)
                        lin_delta_c += linear_c * (d_lambda * linear_relaxation)
                        ang_delta_c += angular_c * (d_lambda * angular_relaxation)

    if row_end > 3:  # the angular rows
        ang_start = axis_start + lin_axis_count
        ang_target_start = target_axis_start + lin_axis_count
        if type == JointType.D6 and ang_axis_count >= 2:  # the intrinsic-Euler coordinates of eval_fk
            angles, covectors = eval_angular_coordinates(joint_axis, ang_start, ang_axis_count,
                                                         wp.transform_get_rotation(X_wp),
                                                         wp.transform_get_rotation(X_wc))
            omega_rel = omega_c - omega_p
            for dim in range(3):
                if dim + 3 >= row_begin and dim + 3 < row_end:
                    e = angles[dim]
                    angular_c = covectors[dim]
                    angular_p = -angular_c
                    derr = wp.dot(angular_c, omega_rel)
                    lower = 0.0
                    upper = 0.0
                    ke = 0.0
                    kd = 0.0
                    target_pos = 0.0
                    target_vel = 0.0
                    if dim < ang_axis_count:
                        lower = joint_limit_lower[ang_start + dim]
                        upper = joint_limit_upper[ang_start + dim]
                        ke = joint_target_ke[ang_start + dim]
                        kd = joint_target_kd[ang_start + dim]
                        target_pos = joint_target_q[ang_target_start + dim]
                        target_vel = joint_target_qd[ang_start + dim]
                    err, compliance, damping = row_error(e, lower, upper, target_pos, ke, kd,
                                                         joint_angular_compliance)
                    d_lambda = compute_angular_correction(err, derr - target_vel, pose_p, pose_c, I_inv_p, I_inv_c,
                                                          angular_p, angular_c, 0.0, compliance, damping,
                                                          dt) * angular_relaxation
                    ang_delta_p += angular_p * d_lambda
                    ang_delta_c += angular_c * d_lambda
        elif (type == JointType.FIXED or type == JointType.PRISMATIC or type == JointType.REVOLUTE
              or type == JointType.D6):  # the swing-twist decomposition
            q_p = wp.transform_get_rotation(X_wp)
            q_c = wp.transform_get_rotation(X_wc)
            if wp.dot(q_p, q_c) < 0.0:
                q_c *= -1.0
            rel_q = wp.quat_inverse(q_p) * q_c
            qtwist = wp.normalize(wp.quat(rel_q[0], 0.0, 0.0, rel_q[3]))
            qswing = rel_q * wp.quat_inverse(qtwist)
            s = wp.sqrt(rel_q[0] * rel_q[0] + rel_q[3] * rel_q[3])
            invs = 1.0 / s
            invscube = invs * invs * invs
            err_0 = 2.0 * wp.asin(wp.clamp(qtwist[0], -1.0, 1.0))
            err_1 = qswing[1]
            err_2 = qswing[2]
            grad_0 = wp.quat(invs - rel_q[0] * rel_q[0] * invscube, 0.0, 0.0, -(rel_q[3] * rel_q[0]) * invscube)
            grad_1 = wp.quat(
                -rel_q[3] * (rel_q[3] * rel_q[2] + rel_q[0] * rel_q[1]) * invscube,
                rel_q[3] * invs,
                -rel_q[0] * invs,
                rel_q[0] * (rel_q[3] * rel_q[2] + rel_q[0] * rel_q[1]) * invscube,
            )
            grad_2 = wp.quat(
                rel_q[3] * (rel_q[3] * rel_q[1] - rel_q[0] * rel_q[2]) * invscube,
                rel_q[0] * invs,
                rel_q[3] * invs,
                rel_q[0] * (rel_q[2] * rel_q[0] - rel_q[3] * rel_q[1]) * invscube,
            )
            grad_0 *= 2.0 / wp.abs(qtwist[3])
            swing_sq = qswing[3] * qswing[3]
            angularEps = 1.0e-4
            if swing_sq + angularEps < 1.0:
                d = wp.sqrt(1.0 - qswing[3] * qswing[3])
                theta = 2.0 * wp.acos(wp.clamp(qswing[3], -1.0, 1.0))
                scale = theta / d
                err_1 *= scale
                err_2 *= scale
                grad_1 *= scale
                grad_2 *= scale
            errs = wp.vec3(err_0, err_1, err_2)
            grad_x = wp.vec3(grad_0[0], grad_1[0], grad_2[0])
            grad_y = wp.vec3(grad_0[1], grad_1[1], grad_2[1])
            grad_z = wp.vec3(grad_0[2], grad_1[2], grad_2[2])
            grad_w = wp.vec3(grad_0[3], grad_1[3], grad_2[3])
            lower3, upper3, target_pos3, stiffness3, target_vel3, damping3 = axis_targets_and_limits(
                joint_axis, joint_limit_lower, joint_limit_upper, joint_target_q, joint_target_qd, joint_target_ke,
                joint_target_kd, ang_start, ang_target_start, ang_axis_count)
            for dim in range(3):
                if dim + 3 >= row_begin and dim + 3 < row_end:
                    e = errs[dim]
                    grad = wp.quat(grad_x[dim], grad_y[dim], grad_z[dim], grad_w[dim])
                    quat_c = 0.5 * q_p * grad * wp.quat_inverse(q_c)
                    angular_c = wp.vec3(quat_c[0], quat_c[1], quat_c[2])
                    angular_p = -angular_c
                    derr = wp.dot(angular_p, omega_p) + wp.dot(angular_c, omega_c)
                    angular_c_len = wp.length(angular_c)
                    derr_rel = derr - target_vel3[dim] * angular_c_len
                    err, compliance, damping = row_error(e, lower3[dim], upper3[dim], target_pos3[dim],
                                                         stiffness3[dim], damping3[dim], joint_angular_compliance)
                    d_lambda = compute_angular_correction(err, derr_rel, pose_p, pose_c, I_inv_p, I_inv_c,
                                                          angular_p, angular_c, 0.0, compliance, damping,
                                                          dt) * angular_relaxation
                    ang_delta_p += angular_p * d_lambda
                    ang_delta_c += angular_c * d_lambda

    if id_p >= 0:
        wp.atomic_add(deltas, id_p, wp.spatial_vector(lin_delta_p, ang_delta_p))
    if id_c >= 0:
        wp.atomic_add(deltas, id_c, wp.spatial_vector(lin_delta_c, ang_delta_c))
