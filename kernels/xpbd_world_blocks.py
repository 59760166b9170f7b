"""All the solver iterations of one substep of XPBD's summed Jacobi mode in one launch: a block of threads a world.

The summed Jacobi mode (``FusedXPBD.summed_jacobi``) runs each solver iteration as the contact, joint and mimic
solves, all reading the same poses, then one application of their summed deltas: two dependent launches per
iteration, each a few microseconds of a GPU's launch latency for little arithmetic. Worlds never share a body,
so the iterations of different worlds need no launch boundary between them, only the iterations of one world.
:func:`world_block_iterations` gives each world one block of ``lanes`` threads and runs all the iterations of a
substep inside it, its phases (solve, apply, clear) separated by the block's barrier: the arithmetic of the
summed application, one launch a substep. On a CPU ``lanes`` is 1 and the barrier is nothing: one thread runs a
world's iterations in the order the separate launches would (the same poses bit for bit).

A world's contact rows come from :func:`group_contacts_by_world`, run after each collision: the rows of each
world in a list of ``capacity`` slots. A world with more rows than that keeps its count, and its block then
reads every row, solving those of its world (slow, rare, and still right).
"""

import warp as wp

from wmppi.kernels.xpbd import (
    FoldedBodies,
    FoldedSlot,
    accumulate_weighted_contact_impulse_row,
    apply_body_delta,
    clear_body,
    summed_delta,
)
from wmppi.kernels.xpbd_folded_solves import (
    solve_body_contact_folded,
    solve_body_joints_folded,
    solve_joint_mimics_folded,
)

# threads a world on a CUDA device (one warp), which share its joints, mimic rows and contact rows: pick's 14 + 14
# and a few contacts take one round, more than 32 items take two
LANES = 32

# No adjoint (as the folded module: FusedXPBD steps a differentiable state through Newton's kernels). The module's
# block_dim is the launches' (WorldBlockIterations passes LANES), so that a kernel cache built ahead of time for
# the module's options holds the build they load.
wp.set_module_options({"enable_backward": False, "block_dim": LANES})


@wp.func_native("""
#if defined(__CUDA_ARCH__)
__syncthreads();
#endif
""")
def block_barrier(): ...


@wp.func
def contact_world(shape_world: wp.array[wp.int32], contact_shape0: wp.array[int], contact_shape1: wp.array[int],
                  row: int) -> int:
    """The world of contact row ``row``: its shapes' (a global shape, world -1, takes the other's; -1 if both are
    global, a contact that moves no body of a world)."""
    w = -1
    s0 = contact_shape0[row]
    s1 = contact_shape1[row]
    if s0 >= 0:
        w = wp.max(w, int(shape_world[s0]))
    if s1 >= 0:
        w = wp.max(w, int(shape_world[s1]))
    return w


@wp.kernel
def group_contacts_by_world(
    contact_count: wp.array[int],
    contact_shape0: wp.array[int],
    contact_shape1: wp.array[int],
    shape_world: wp.array[wp.int32],
    capacity: int,
    # outputs (world_counts zero on entry; world_block_iterations clears it)
    world_counts: wp.array[int],
    world_rows: wp.array2d[int],
):
    """Row ``tid``'s index into its world's list (``world_rows[w]``, ``capacity`` slots); ``world_counts[w]``
    counts the world's rows, past ``capacity`` too."""
    row = wp.tid()
    if row >= contact_count[0]:
        return
    w = contact_world(shape_world, contact_shape0, contact_shape1, row)
    if w < 0:
        return
    slot = wp.atomic_add(world_counts, w, 1)
    if slot < capacity:
        world_rows[w, slot] = row


@wp.func
def world_contact_row(
    w: int,
    c: int,
    listed: int,
    capacity: int,
    world_rows: wp.array2d[int],
    shape_world: wp.array[wp.int32],
    contact_shape0: wp.array[int],
    contact_shape1: wp.array[int],
) -> int:
    """The ``c``-th contact item of world ``w``: its ``c``-th listed row, or, where the world has more rows than
    the list holds (``listed`` > ``capacity``), row ``c`` of all rows if it is the world's, else -1."""
    if listed <= capacity:
        return world_rows[w, c]
    if contact_world(shape_world, contact_shape0, contact_shape1, c) == w:
        return c
    return -1


@wp.kernel
def world_block_iterations(
    bodies: FoldedBodies,
    iterations: int,
    lanes: int,
    body_world_start: wp.array[wp.int32],
    joint_world_start: wp.array[wp.int32],
    mimics: int,
    buffer_rows: int,
    capacity: int,
    world_counts: wp.array[int],
    world_rows: wp.array2d[int],
    shape_world: wp.array[wp.int32],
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
    deltas: FoldedSlot,
    impulses: wp.array[wp.spatial_vector],
    contact_impulse: wp.array[wp.spatial_vector],
):
    """``iterations`` summed Jacobi iterations of world ``tid / lanes`` on ``bodies.q`` and ``bodies.qd`` (in
    place; ``bodies.pending`` 0), ``dt`` the substep [s]; ``buffer_rows`` is the contact buffer's size.

    Each iteration: the block's threads share the world's joints, mimic followers (``mimics`` != 0) and contact
    rows (``world_contact_row``) and solve them into ``deltas``, ``impulses`` and the contact counts; then they
    add the iteration's weighted impulses to ``contact_impulse`` (where given) and apply each body's summed
    delta (``summed_delta``, ``apply_body_delta``), clearing it; then they clear the counts. Every delta, count
    and impulse is zero again when the launch ends, and so is the world's ``world_counts`` entry.
    """
    tid = wp.tid()
    w = tid // lanes
    lane = tid - w * lanes
    b0 = int(body_world_start[w])
    nb = int(body_world_start[w + 1]) - b0
    j0 = int(joint_world_start[w])
    nj = int(joint_world_start[w + 1]) - j0
    nm = 0
    if mimics != 0:
        nm = nj
    listed = world_counts[w]
    nc = listed
    if listed > capacity:  # the list overflowed: every row, each checked for its world
        nc = wp.min(contact_count[0], buffer_rows)
    items = nj + nm + nc
    for _ in range(iterations):
        i = lane
        while i < items:
            if i < nj:
                solve_body_joints_folded(
                    bodies, bodies.com, bodies.inv_m, bodies.inv_I, joint_type, joint_enabled, joint_parent,
                    joint_child, joint_X_p, joint_X_c, joint_limit_lower, joint_limit_upper, joint_qd_start,
                    joint_target_q_start, joint_dof_dim, joint_axis, joint_target_q, joint_target_qd,
                    joint_target_ke, joint_target_kd, joint_linear_compliance, joint_angular_compliance,
                    angular_relaxation, linear_relaxation, dt, deltas.joint_deltas, no_impulse, j0 + i)
            elif i < nj + nm:
                solve_joint_mimics_folded(
                    bodies, bodies.com, bodies.inv_m, bodies.inv_I, joint_type, joint_enabled, joint_parent,
                    joint_child, joint_X_p, joint_X_c, joint_qd_start, joint_dof_dim, joint_axis,
                    joint_mimic_joint, joint_mimic_coeffs, angular_relaxation, linear_relaxation, dt,
                    deltas.mimic_deltas, no_impulse, j0 + i - nj)
            else:
                row = world_contact_row(w, i - nj - nm, listed, capacity, world_rows, shape_world, contact_shape0,
                                        contact_shape1)
                if row >= 0:
                    surface_velocity = wp.vec3(0.0)
                    if contact_surface_velocity:
                        surface_velocity = contact_surface_velocity[row]
                    solve_body_contact_folded(
                        bodies, body_flags, bodies.com, bodies.inv_m, bodies.inv_I, shape_body, contact_count,
                        contact_point0, contact_point1, surface_velocity, contact_offset0, contact_offset1,
                        contact_normal, contact_thickness0, contact_thickness1, contact_shape0, contact_shape1,
                        shape_material_mu, shape_material_mu_torsional, shape_material_mu_rolling,
                        contact_relaxation, dt, deltas.contact_deltas, deltas.counts, impulses, row)
            i += lanes
        block_barrier()
        if contact_impulse:  # the iteration's impulses, weighted by the counts (all complete now)
            c = lane
            while c < nc:
                row = world_contact_row(w, c, listed, capacity, world_rows, shape_world, contact_shape0,
                                        contact_shape1)
                if row >= 0:
                    accumulate_weighted_contact_impulse_row(contact_count, impulses, contact_shape0,
                                                            contact_shape1, shape_body, deltas.counts,
                                                            contact_impulse, row)
                c += lanes
        i = lane
        while i < nb:
            b = b0 + i
            tf, qd = apply_body_delta(bodies.q[b], bodies.qd[b], bodies.com[b], bodies.inertia[b], bodies.inv_m[b],
                                      bodies.inv_I[b], summed_delta(deltas, b), 1.0, dt)
            bodies.q[b] = tf
            bodies.qd[b] = qd
            clear_body(deltas, b, 0)  # the counts once every impulse has read them
            i += lanes
        block_barrier()
        i = lane
        while i < nb:
            if deltas.counts:
                deltas.counts[b0 + i] = 0.0
            i += lanes
        block_barrier()
    if lane == 0:
        world_counts[w] = 0
