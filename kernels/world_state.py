"""Simulator stage: reset K worlds to one observed state, and write the sampled controls of a step.

Worlds are homogeneous replicas laid out contiguously (``replicate``), so entry ``i`` of world ``w`` of a
per-world block of size ``n`` is ``w * n + i``.
"""

import warp as wp

__all__ = ["broadcast_joint_state", "apply_controls", "compensate_gravity", "CONTROL_VELOCITY", "CONTROL_EFFORT",
           "CONTROL_POSITION"]

# what an actuator row of ``apply_controls`` writes (``rows_mode``)
CONTROL_VELOCITY = wp.constant(0)  # the DOF's velocity target
CONTROL_EFFORT = wp.constant(1)  # the DOF's joint force
CONTROL_POSITION = wp.constant(2)  # the coordinate's position target


@wp.kernel
def broadcast_joint_state(
    observed_q: wp.array[float],
    observed_qd: wp.array[float],
    coord_offsets: wp.array2d[float],
    coords_per_world: int,
    dofs_per_world: int,
    joint_q: wp.array[float],
    joint_qd: wp.array[float],
):
    """``joint_q[w, i] = observed_q[i] + coord_offsets[w, i]`` and ``joint_qd[w, i] = observed_qd[i]``.

    ``coord_offsets`` lifts randomized objects so they rest on the ground with their own size (zero elsewhere).
    Launch over ``(K, max(coords_per_world, dofs_per_world))``; follow with ``newton.eval_fk`` for the bodies.
    """
    w, i = wp.tid()
    if i < coords_per_world:
        joint_q[w * coords_per_world + i] = observed_q[i] + coord_offsets[w, i]
    if i < dofs_per_world:
        joint_qd[w * dofs_per_world + i] = observed_qd[i]


@wp.kernel
def apply_controls(
    controls: wp.array3d[float],
    step: int,
    rows_dof: wp.array[int],
    rows_mode: wp.array[int],
    rows_map: wp.array2d[float],
    dofs_per_world: int,
    coords_per_world: int,
    rows_coord: wp.array[int],
    target_qd: wp.array[float],
    joint_f: wp.array[float],
    target_q: wp.array[float],
):
    """Actuator row ``r`` of world ``w`` gets ``sum_c rows_map[r, c] * controls[w, step, c]``.

    Each row drives one DOF (``rows_dof``, index in the world's DOFs; ``rows_coord`` for position targets) in
    ``rows_mode``: a velocity target, an effort, or a position target. The map is the identity for direct
    joint control and holds the wheel mapping of a differential drive. Launch over ``(K, rows)``.
    """
    w, r = wp.tid()
    value = float(0.0)
    for c in range(controls.shape[2]):
        value += rows_map[r, c] * controls[w, step, c]
    mode = rows_mode[r]
    if mode == CONTROL_VELOCITY:
        target_qd[w * dofs_per_world + rows_dof[r]] = value
    elif mode == CONTROL_EFFORT:
        joint_f[w * dofs_per_world + rows_dof[r]] = value
    else:  # CONTROL_POSITION
        target_q[w * coords_per_world + rows_coord[r]] = value


@wp.kernel
def compensate_gravity(
    bodies: wp.array[int],
    bodies_per_world: int,
    body_mass: wp.array[float],
    gravity: wp.vec3,
    body_f: wp.array[wp.spatial_vector],
):
    """``body_f = (-m g, 0)`` on the listed bodies of every world: their weight cancelled. Launch over (K, bodies).

    It assigns rather than adds (the same value on a cleared ``body_f``), so a rollout whose solver never writes
    ``body_f`` need not clear it every substep. The listed bodies must be distinct."""
    w, j = wp.tid()
    b = w * bodies_per_world + bodies[j]
    body_f[b] = wp.spatial_vector(-body_mass[b] * gravity, wp.vec3(0.0))
