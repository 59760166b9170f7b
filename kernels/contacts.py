"""Contact stage: which world's named actors a row of the collision pipeline's contacts touches.

The measures over those rows (contact force, penetration) are ``kernels.costs.cost_contact``.
"""

import warp as wp

__all__ = ["group_contact_world"]


@wp.func
def group_contact_world(
    row: int,
    contact_count: wp.array[int],
    shape0: wp.array[int],
    shape1: wp.array[int],
    shape_world: wp.array[int],
    shape_groups: wp.array[int],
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
