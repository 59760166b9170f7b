"""Cost stage: per-world cost terms, each adding ``weight * term`` to ``costs[w, column]``.

Every weight is read from a device array (``weights[weight_index]``, or the pose terms' ``weights[i]``), never a
scalar launch argument: the host changes a weight between iterations and a captured graph uses it at once.

The pose terms of an objective run in one launch per step (:func:`cost_pose_terms`); each contact term is one
launch over the contact rows (:func:`cost_contact`) after Newton's contact kinematics.

Terms add with ``wp.atomic_add``, whose adjoint is exact (an in-place ``a[i] = a[i] + x`` would count the
adjoint twice), so every term can be recorded on a ``wp.Tape`` for gradient refinement.

Bodies are addressed per world: body ``b`` of world ``w`` is ``body_q[w * bodies_per_world + b]``.
Poses are Newton's ``transformf`` (position, quaternion xyzw). ``costs`` is the ``(K, T)`` running-cost array
(``column`` the step) or a ``(K, 1)`` view of the terminal costs.
"""

import warp as wp

from wmppi.kernels.contacts import group_contact_world

__all__ = [
    "yaw_of",
    "wrap_symmetric",
    "BODY_DISTANCE",
    "GOAL_DISTANCE",
    "GOAL_YAW",
    "PUSH_ALIGNMENT",
    "ROLL_PITCH",
    "YAW_ALIGNMENT",
    "CLEARANCE",
    "cost_pose_terms",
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


# pose term kinds of :func:`cost_pose_terms` (a row of its ``terms`` table: kind, body, target, option)
BODY_DISTANCE = wp.constant(0)
GOAL_DISTANCE = wp.constant(1)
GOAL_YAW = wp.constant(2)
PUSH_ALIGNMENT = wp.constant(3)
ROLL_PITCH = wp.constant(4)
YAW_ALIGNMENT = wp.constant(5)
CLEARANCE = wp.constant(6)


@wp.func
def planar_length(d: wp.vec3, planar: int) -> float:
    """``|d|``, or ``|(d_x, d_y)|`` when ``planar``."""
    if planar != 0:
        return wp.length(wp.vec2(d[0], d[1]))
    return wp.length(d)


@wp.func
def push_alignment(p_object: wp.vec3, p_robot: wp.vec3, goal: wp.vec3, fade_radius: float) -> float:
    """``(cos(theta) + 1) * min(1, (r / fade_radius)^2)``, theta the x-y angle between object->robot and
    object->goal (eq. 1 of the paper), r the object's x-y distance to the goal [m].

    Zero when the robot is right behind the object, on the far side from the goal. The direction to the goal
    turns ever faster as the object nears it (the term's slope grows like 1/r); ``fade_radius`` > 0 fades the
    term out within that distance, so that it cannot outweigh the goal term there. 0 keeps the paper's term.
    """
    a = wp.vec2(p_robot[0] - p_object[0], p_robot[1] - p_object[1])
    b = wp.vec2(goal[0] - p_object[0], goal[1] - p_object[1])
    value = wp.dot(a, b) / (wp.length(a) * wp.length(b) + 1.0e-6) + 1.0
    if fade_radius > 0.0:
        s = wp.min(wp.length(b) / fade_radius, 1.0)
        value = value * s * s
    return value


@wp.func
def roll_pitch(q_body: wp.quat, reference: wp.quat) -> float:
    """``|(roll, pitch)|`` [rad] of the rotation ``q_body * reference^-1`` (the error in the world frame)."""
    q = q_body * wp.quat_inverse(reference)
    roll = wp.atan2(2.0 * (q[3] * q[0] + q[1] * q[2]), 1.0 - 2.0 * (q[0] * q[0] + q[1] * q[1]))
    pitch = wp.asin(wp.clamp(2.0 * (q[3] * q[1] - q[2] * q[0]), -1.0, 1.0))
    return wp.length(wp.vec2(roll, pitch))


@wp.func
def pose_term(kind: int, x_body: wp.transform, offset: wp.vec3, x_target: wp.transform, option: int,
              reference: wp.quat, goal: wp.vec3, goal_yaw: float, scale: float) -> float:
    """One unweighted pose term (see :func:`cost_pose_terms`); ``offset`` is the body's point it measures from."""
    p = wp.transform_point(x_body, offset)
    if kind == BODY_DISTANCE:
        return planar_length(p - wp.transform_get_translation(x_target), option)
    if kind == GOAL_DISTANCE:
        return planar_length(p - goal, option)
    if kind == GOAL_YAW or kind == YAW_ALIGNMENT:  # the yaw error to the goal's yaw or to the target's
        reference_yaw = float(goal_yaw)
        if kind == YAW_ALIGNMENT:
            reference_yaw = yaw_of(wp.transform_get_rotation(x_target))
        error = wp.abs(wrap_symmetric(yaw_of(wp.transform_get_rotation(x_body)) - reference_yaw, option))
        if kind == GOAL_YAW and scale > 0.0:  # faded in: full within ``scale`` of the goal (x-y), (scale / r)^2 beyond
            r = planar_length(p - goal, 1)
            if r > scale:
                error *= (scale / r) * (scale / r)
        return error
    if kind == PUSH_ALIGNMENT:
        return push_alignment(p, wp.transform_get_translation(x_target), goal, scale)
    if kind == CLEARANCE:  # how far the body is inside ``scale`` of the target
        return wp.max(scale - planar_length(p - wp.transform_get_translation(x_target), option), 0.0)
    return roll_pitch(wp.transform_get_rotation(x_body), reference)


@wp.kernel
def cost_pose_terms(
    body_q: wp.array[wp.transform],
    bodies_per_world: int,
    terms: wp.array[wp.vec4i],
    weights: wp.array[float],
    references: wp.array[wp.quat],
    scales: wp.array[float],
    offsets: wp.array[wp.vec3],
    fixed_targets: wp.array[wp.transform],
    goal: wp.array[wp.vec3],
    goal_yaw: wp.array[float],
    column: int,
    costs: wp.array2d[float],
):
    """Every pose term of an objective in one launch: ``costs[w, column] += sum_i weights[i] * term_i``.

    Row ``i`` of ``terms`` is (kind, body, target, option), bodies indexed within a world; a target of -1 is a
    fixed actor (an obstacle), whose pose is ``fixed_targets[i]``. The body's position is the point
    ``offsets[i]`` of its frame [m] (its origin when zero):

    - ``BODY_DISTANCE``: ``|p_body - p_target|`` [m], in x-y when ``option`` is 1;
    - ``GOAL_DISTANCE``: ``|p_body - goal|`` [m], in x-y when ``option`` is 1;
    - ``GOAL_YAW``: ``|yaw_body - goal_yaw|`` [rad], wrapped by the body's rotational symmetry ``option``, and
      when ``scales[i]`` > 0 faded in towards the goal: times ``min(1, (scales[i] / r)^2)``, r the x-y distance;
    - ``PUSH_ALIGNMENT``: ``cos(theta) + 1`` with theta between object (body) -> robot (target) and
      object -> goal, in x-y, faded out within ``scales[i]`` [m] of the goal when that is > 0;
    - ``ROLL_PITCH``: ``|(roll, pitch)|`` [rad] of the body relative to ``references[i]``;
    - ``CLEARANCE``: ``max(0, scales[i] - |p_body - p_target|)`` [m], in x-y when ``option`` is 1;
    - ``YAW_ALIGNMENT``: ``|yaw_body - yaw_target|`` [rad], wrapped by the target's rotational symmetry
      ``option`` (yaw: the heading of a body's x axis, so a gripper pointing down keeps its yaw).

    ``goal[0]`` and ``goal_yaw[0]`` are the goal position [m] and yaw [rad].
    """
    w = wp.tid()
    first = w * bodies_per_world
    for i in range(terms.shape[0]):
        t = terms[i]
        x_target = fixed_targets[i]
        if t[2] >= 0:
            x_target = body_q[first + t[2]]
        c = pose_term(t[0], body_q[first + t[1]], offsets[i], x_target, t[3], references[i], goal[0], goal_yaw[0],
                      scales[i])
        wp.atomic_add(costs, w, column, weights[i] * c)


@wp.kernel
def cost_contact(
    contact_count: wp.array[int],
    shape0: wp.array[int],
    shape1: wp.array[int],
    distance: wp.array[float],
    contact_f: wp.array[wp.spatial_vector],
    shape_world: wp.array[int],
    shape_groups: wp.array[int],
    group_bit: int,
    margin: float,
    stiffness: float,
    weights: wp.array[float],
    weight_index: int,
    column: int,
    costs: wp.array2d[float],
):
    """``weight * (|f_i| + stiffness * max(0, margin - d_i))`` of every contact row touching the group [N].

    One thread per contact row; rows of the ground and of other shapes add nothing (see
    ``contacts.group_contact_world``). ``contact_f`` is the solver's contact-force observable, or an empty
    array for a solver without one; ``distance`` the rows' signed gaps (``newton.eval_rigid_contact_kinematics``).
    """
    i = wp.tid()
    w = group_contact_world(i, contact_count, shape0, shape1, shape_world, shape_groups, group_bit)
    if w < 0:
        return
    value = stiffness * wp.max(0.0, margin - distance[i])
    if contact_f.shape[0] > 0:
        value += wp.length(wp.spatial_top(contact_f[i]))
    wp.atomic_add(costs, w, column, weights[weight_index] * value)


@wp.kernel
def cost_control_effort(
    controls: wp.array3d[float],
    step: int,
    scale: wp.array[float],
    weights: wp.array[float],
    weight_index: int,
    column: int,
    costs: wp.array2d[float],
):
    """``weight * sum_c scale[c] * u_c^2`` of the controls of ``step``."""
    w = wp.tid()
    acc = float(0.0)
    for c in range(controls.shape[2]):
        u = controls[w, step, c]
        acc += scale[c] * u * u
    wp.atomic_add(costs, w, column, weights[weight_index] * acc)


@wp.kernel
def cost_joint_limits(
    joint_q: wp.array[float],
    coords_per_world: int,
    coords: wp.array[int],
    lower: wp.array[float],
    upper: wp.array[float],
    weights: wp.array[float],
    weight_index: int,
    column: int,
    costs: wp.array2d[float],
):
    """``weight * sum_j (max(0, lower_j - q_j)^2 + max(0, q_j - upper_j)^2)`` [rad^2 or m^2].

    ``lower`` and ``upper`` are the limits as the objective wants them (a margin already applied on the host).
    """
    w = wp.tid()
    acc = float(0.0)
    for j in range(coords.shape[0]):
        q = joint_q[w * coords_per_world + coords[j]]
        lo = wp.max(0.0, lower[j] - q)
        hi = wp.max(0.0, q - upper[j])
        acc += lo * lo + hi * hi
    wp.atomic_add(costs, w, column, weights[weight_index] * acc)


@wp.kernel
def cost_grasp_closure(
    body_q: wp.array[wp.transform],
    bodies_per_world: int,
    body_a: int,
    body_b: int,
    joint_q: wp.array[float],
    coords_per_world: int,
    coords: wp.array[int],
    lower: wp.array[float],
    opening: wp.array[float],
    radius: float,
    weights: wp.array[float],
    weight_index: int,
    column: int,
    costs: wp.array2d[float],
):
    """``weight * ((1 - s) * max_j c_j^2 - s * max(0, min_j c_j))``: away from the object the gripper is held at its
    opening; near it, closing pays once every finger closes.

    ``c_j = (opening_j - q_j) / (opening_j - lower_j)`` is the closure of finger coordinate ``j`` (0 at the
    opening, 1 shut, negative when opened wider); ``s = exp(-(|p_a - p_b| / radius)^2)`` the proximity of the
    end-effector point ``a`` to the object ``b``. A gripper at or beyond its opening costs nothing near the object,
    so the term never repels the hand from it (a gripper held wider than its opening made the approach cost
    ``weight * s * |c|`` and the hand hovered above the cube); near it only the least closed finger counts, so one
    finger pushing the object alone earns nothing. The hold term is quadratic so that the fingers' sampling noise,
    away from the object, does not outweigh the other terms.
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
        least = wp.min(least, wp.max(c, 0.0))  # opened wider than the opening earns and costs nothing near it
        most = wp.max(most, c * c)
    wp.atomic_add(costs, w, column, weights[weight_index] * ((1.0 - s) * most - s * least))
