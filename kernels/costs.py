"""Cost stage: reusable per-world cost terms, each adding ``weight * term`` to ``costs[w, column]``.

Terms add with ``wp.atomic_add``, whose adjoint is exact (an in-place ``a[i] = a[i] + x`` would count the
adjoint twice), so every term can be recorded on a ``wp.Tape`` for gradient refinement.

Bodies are addressed per world: body ``b`` of world ``w`` is ``body_q[w * bodies_per_world + b]``.
Poses are Newton's ``transformf`` (position, quaternion xyzw). ``costs`` is the ``(K, T)`` running-cost array
(``column`` the step) or a ``(K, 1)`` view of the terminal costs.
"""

import warp as wp

__all__ = [
    "yaw_of",
    "wrap_symmetric",
    "cost_body_distance",
    "cost_goal_distance",
    "cost_goal_yaw",
    "cost_push_alignment",
    "cost_roll_pitch",
    "cost_contact",
    "cost_control_effort",
    "cost_joint_limits",
    "cost_grasp_closure",
]


@wp.func
def yaw_of(q: wp.quat) -> float:
    """Yaw (rotation about world Z) of an xyzw quaternion [rad]."""
    return wp.atan2(2.0 * (q[3] * q[2] + q[0] * q[1]), 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2]))


@wp.func
def wrap_symmetric(angle: float, symmetry: int) -> float:
    """``angle`` wrapped to ``[-pi / symmetry, pi / symmetry)``: the error of a shape with that rotational symmetry."""
    period = 2.0 * wp.pi / float(symmetry)
    a = angle + 0.5 * period
    return a - period * wp.floor(a / period) - 0.5 * period


@wp.kernel
def cost_body_distance(
    body_q: wp.array(dtype=wp.transform),
    bodies_per_world: int,
    body_a: int,
    body_b: int,
    planar: int,
    weight: float,
    column: int,
    costs: wp.array2d(dtype=float),
):
    """``weight * |p_a - p_b|`` [m]: the distance between two bodies (in x-y when ``planar``)."""
    w = wp.tid()
    d = wp.transform_get_translation(body_q[w * bodies_per_world + body_a]) - wp.transform_get_translation(
        body_q[w * bodies_per_world + body_b])
    if planar != 0:
        d = wp.vec3(d[0], d[1], 0.0)
    wp.atomic_add(costs, w, column, weight * wp.length(d))


@wp.kernel
def cost_goal_distance(
    body_q: wp.array(dtype=wp.transform),
    bodies_per_world: int,
    body: int,
    goal: wp.array(dtype=wp.vec3),
    planar: int,
    weight: float,
    column: int,
    costs: wp.array2d(dtype=float),
):
    """``weight * |p - goal|`` [m] (in x-y when ``planar``); ``goal[0]`` is the goal position."""
    w = wp.tid()
    d = wp.transform_get_translation(body_q[w * bodies_per_world + body]) - goal[0]
    if planar != 0:
        d = wp.vec3(d[0], d[1], 0.0)
    wp.atomic_add(costs, w, column, weight * wp.length(d))


@wp.kernel
def cost_goal_yaw(
    body_q: wp.array(dtype=wp.transform),
    bodies_per_world: int,
    body: int,
    goal_yaw: wp.array(dtype=float),
    symmetry: int,
    weight: float,
    column: int,
    costs: wp.array2d(dtype=float),
):
    """``weight * |wrap(yaw - goal_yaw)|`` [rad], wrapped by the body's rotational ``symmetry`` about Z."""
    w = wp.tid()
    yaw = yaw_of(wp.transform_get_rotation(body_q[w * bodies_per_world + body]))
    wp.atomic_add(costs, w, column, weight * wp.abs(wrap_symmetric(yaw - goal_yaw[0], symmetry)))


@wp.kernel
def cost_push_alignment(
    body_q: wp.array(dtype=wp.transform),
    bodies_per_world: int,
    robot: int,
    body: int,
    goal: wp.array(dtype=wp.vec3),
    weight: float,
    column: int,
    costs: wp.array2d(dtype=float),
):
    """``weight * (cos(theta) + 1)``, theta the x-y angle between object->robot and object->goal (eq. 1).

    Zero when the robot is right behind the object, on the far side from the goal.
    """
    w = wp.tid()
    po = wp.transform_get_translation(body_q[w * bodies_per_world + body])
    pr = wp.transform_get_translation(body_q[w * bodies_per_world + robot])
    a = wp.vec2(pr[0] - po[0], pr[1] - po[1])
    b = wp.vec2(goal[0][0] - po[0], goal[0][1] - po[1])
    c = wp.dot(a, b) / (wp.length(a) * wp.length(b) + 1.0e-6)
    wp.atomic_add(costs, w, column, weight * (c + 1.0))


@wp.kernel
def cost_roll_pitch(
    body_q: wp.array(dtype=wp.transform),
    bodies_per_world: int,
    body: int,
    reference: wp.quat,
    weight: float,
    column: int,
    costs: wp.array2d(dtype=float),
):
    """``weight * |(roll, pitch)|`` [rad] of the body's rotation relative to ``reference`` (body frame)."""
    w = wp.tid()
    q = wp.transform_get_rotation(body_q[w * bodies_per_world + body]) * wp.quat_inverse(reference)
    roll = wp.atan2(2.0 * (q[3] * q[0] + q[1] * q[2]), 1.0 - 2.0 * (q[0] * q[0] + q[1] * q[1]))
    pitch = wp.asin(wp.clamp(2.0 * (q[3] * q[1] - q[2] * q[0]), -1.0, 1.0))
    wp.atomic_add(costs, w, column, weight * wp.length(wp.vec2(roll, pitch)))


@wp.kernel
def cost_contact(measure: wp.array(dtype=float), weight: float, column: int, costs: wp.array2d(dtype=float)):
    """``weight * measure[w]``: a per-world contact measure (force [N] or penetration [m])."""
    w = wp.tid()
    wp.atomic_add(costs, w, column, weight * measure[w])


@wp.kernel
def cost_control_effort(
    controls: wp.array3d(dtype=float),
    step: int,
    scale: wp.array(dtype=float),
    weight: float,
    column: int,
    costs: wp.array2d(dtype=float),
):
    """``weight * sum_c scale[c] * u_c^2`` of the controls of ``step``."""
    w = wp.tid()
    acc = float(0.0)
    for c in range(controls.shape[2]):
        u = controls[w, step, c]
        acc += scale[c] * u * u
    wp.atomic_add(costs, w, column, weight * acc)


@wp.kernel
def cost_joint_limits(
    joint_q: wp.array(dtype=float),
    coords_per_world: int,
    coords: wp.array(dtype=int),
    lower: wp.array(dtype=float),
    upper: wp.array(dtype=float),
    margin: float,
    weight: float,
    column: int,
    costs: wp.array2d(dtype=float),
):
    """``weight * sum_j (max(0, lower_j + margin - q_j)^2 + max(0, q_j - upper_j + margin)^2)`` [rad^2 or m^2]."""
    w = wp.tid()
    acc = float(0.0)
    for j in range(coords.shape[0]):
        q = joint_q[w * coords_per_world + coords[j]]
        lo = wp.max(0.0, lower[j] + margin - q)
        hi = wp.max(0.0, q - upper[j] + margin)
        acc += lo * lo + hi * hi
    wp.atomic_add(costs, w, column, weight * acc)


@wp.kernel
def cost_grasp_closure(
    body_q: wp.array(dtype=wp.transform),
    bodies_per_world: int,
    body_a: int,
    body_b: int,
    joint_q: wp.array(dtype=float),
    coords_per_world: int,
    coords: wp.array(dtype=int),
    lower: wp.array(dtype=float),
    opening: wp.array(dtype=float),
    radius: float,
    weight: float,
    column: int,
    costs: wp.array2d(dtype=float),
):
    """``weight * ((1 - s) * max_j c_j^2 - s * min_j c_j)``: away from the object the gripper is held at its
    opening; near it, closing pays once every finger closes.

    ``c_j = (opening_j - q_j) / (opening_j - lower_j)`` is the closure of finger coordinate ``j`` (0 at the
    opening, 1 shut, negative when opened wider); ``s = exp(-(|p_a - p_b| / radius)^2)`` the proximity of the
    end-effector point ``a`` to the object ``b``. A gripper at its opening costs nothing anywhere, so the term
    never repels the hand from the object; near it only the least closed finger counts, so one finger pushing
    the object alone earns nothing. The hold term is quadratic so that the fingers' sampling noise, away from
    the object, does not outweigh the other terms.
    """
    w = wp.tid()
    d = wp.length(wp.transform_get_translation(body_q[w * bodies_per_world + body_a]) - wp.transform_get_translation(
        body_q[w * bodies_per_world + body_b]))
    s = wp.exp(-(d * d) / (radius * radius))
    least = float(1.0)
    most = float(0.0)
    for j in range(coords.shape[0]):
        q = joint_q[w * coords_per_world + coords[j]]
        c = wp.min((opening[j] - q) / (opening[j] - lower[j]), 1.0)
        least = wp.min(least, c)
        most = wp.max(most, c * c)
    wp.atomic_add(costs, w, column, weight * ((1.0 - s) * most - s * least))
