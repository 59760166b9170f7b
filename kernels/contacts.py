"""Contact stage: per-world contact measures on named actors, from the collision pipeline's contact rows."""

import warp as wp

__all__ = ["contact_penetration", "contact_force_magnitude", "group_contact_world"]


@wp.func
def group_contact_world(
    row: int,
    contact_count: wp.array(dtype=int),
    shape0: wp.array(dtype=int),
    shape1: wp.array(dtype=int),
    shape_world: wp.array(dtype=int),
    shape_groups: wp.array(dtype=int),
    group_bit: int,
) -> int:
    """The world of contact row ``row`` if it is live, touches a shape of the group and not the ground; else -1."""
    if row >= contact_count[0]:
        return -1
    s0 = shape0[row]
    s1 = shape1[row]
    if s0 < 0 or s1 < 0:
        return -1
    g0 = shape_groups[s0]
    g1 = shape_groups[s1]
    if g0 == -1 or g1 == -1:
        return -1
    if ((g0 | g1) & group_bit) == 0:
        return -1
    w = shape_world[s0]
    if w < 0:
        w = shape_world[s1]
    return w


@wp.kernel
def contact_penetration(
    contact_count: wp.array(dtype=int),
    shape0: wp.array(dtype=int),
    shape1: wp.array(dtype=int),
    distance: wp.array(dtype=float),
    shape_world: wp.array(dtype=int),
    shape_groups: wp.array(dtype=int),
    group_bit: int,
    margin: float,
    stiffness: float,
    out: wp.array(dtype=float),
):
    """``out[w] += stiffness * max(0, margin - d)`` over contact rows of world ``w`` touching a shape of a group.

    ``distance`` is the signed gap of each row (``newton.eval_rigid_contact_kinematics``; negative is
    penetration). ``shape_groups[s]`` is a bit mask of the groups shape ``s`` belongs to (an actor's shapes form
    a group of each cost term or check that names the actor), or -1 for the ground: contacts with the ground
    do not count. With ``stiffness`` the penalty contact stiffness [N/m] this is the normal
    contact force of a penalty solver [N]; with ``stiffness = 1`` the penetration depth [m]. Speculative
    rows (positive gap beyond ``margin``) add nothing, so it is zero when the shapes are apart.
    """
    i = wp.tid()
    w = group_contact_world(i, contact_count, shape0, shape1, shape_world, shape_groups, group_bit)
    if w < 0:
        return
    p = margin - distance[i]
    if p > 0.0:
        wp.atomic_add(out, w, stiffness * p)


@wp.kernel
def contact_force_magnitude(
    contact_count: wp.array(dtype=int),
    shape0: wp.array(dtype=int),
    shape1: wp.array(dtype=int),
    contact_f: wp.array(dtype=wp.spatial_vector),
    shape_world: wp.array(dtype=int),
    shape_groups: wp.array(dtype=int),
    group_bit: int,
    scale: float,
    out: wp.array(dtype=float),
):
    """``out[w] += scale * |f_i|`` over contact rows of world ``w`` touching a shape of the group (not the ground).

    ``contact_f`` is the solver's contact-force observable (``ObservableKind.CONTACT_F``, the wrench on
    shape 0's body, force first) [N].
    """
    i = wp.tid()
    w = group_contact_world(i, contact_count, shape0, shape1, shape_world, shape_groups, group_bit)
    if w < 0:
        return
    wp.atomic_add(out, w, scale * wp.length(wp.spatial_top(contact_f[i])))
