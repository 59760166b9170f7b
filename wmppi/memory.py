"""What K worlds of a task need in memory, against what the device has free, checked before they are built.

The estimate is a lower bound from the sizes of one world (bodies, shapes, joints, contact rows) times K, plus
the planner's per-sample arrays (K x T x nu); it is meant to refuse what cannot fit before a long build ends in an
allocation error, not to predict the exact use.
"""

from __future__ import annotations

__all__ = ["world_bytes", "free_memory", "check_memory"]

# bytes per item of one world, over the model, two states, the control and the builder's host lists (float32)
_PER_BODY = 400  # pose, velocity, force per state; mass, inertia and their inverses, centre of mass; nominal copies
_PER_SHAPE = 200  # transform, scale, material, flags, collision radius, groups
_PER_JOINT = 120  # type, parent, child, frames
_PER_COORD = 24  # joint_q in the model and two states
_PER_DOF = 80  # joint_qd per state, axis, gains, armature, limits, targets
_PER_CONTACT = 100  # a rigid contact row: shapes, points, normal, offsets, thickness, distance
_PER_SAMPLE_STEP_CONTROL = 16  # noise, perturbed controls, the update's weighted sum [float32]
_PER_SAMPLE_STEP = 8  # costs and the recorded trace


def world_bytes(*, bodies: int, shapes: int, joints: int, coords: int, dofs: int, contacts: int) -> int:
    """The memory one world takes at least [bytes]."""
    return (bodies * _PER_BODY + shapes * _PER_SHAPE + joints * _PER_JOINT + coords * _PER_COORD
            + dofs * _PER_DOF + contacts * _PER_CONTACT)


def free_memory(device) -> int | None:
    """Free memory of a Warp device [bytes]: the CUDA device's, or the host's available memory for the CPU
    (``/proc/meminfo``'s MemAvailable); None where it cannot be read."""
    if getattr(device, "is_cuda", False):
        return int(device.free_memory)
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


def _gib(n: int) -> str:
    return f"{n / 2**30:.3g} GiB"


def check_memory(task, world, world_count: int, device) -> None:
    """Refuse K = ``world_count`` worlds of ``task`` (``world`` is one world's ``newton.ModelBuilder``) with a
    ConfigError naming ``mppi.samples`` where the estimate exceeds what ``device`` has free."""
    from wmppi.config import ConfigError, MPPIConfig

    free = free_memory(device)
    if free is None:
        return
    contacts = task.simulation.contacts_per_world or world.shape_count  # at least one row per shape on the ground
    per_world = world_bytes(bodies=world.body_count, shapes=world.shape_count, joints=world.joint_count,
                            coords=world.joint_coord_count, dofs=world.joint_dof_count, contacts=contacts)
    horizon = int(task.mppi.get("horizon", MPPIConfig.horizon))
    nu = len(task.robot.controls)
    per_sample = horizon * (nu * _PER_SAMPLE_STEP_CONTROL + _PER_SAMPLE_STEP)
    need = world_count * (per_world + per_sample)
    if need > free:
        raise ConfigError(
            f"{task.source}: field 'mppi.samples': {world_count} worlds need at least {_gib(need)} "
            f"on {device} "
            f"({(per_world + per_sample) / 1024:.3g} KiB per world: {world.body_count} bodies, "
            f"{world.shape_count} shapes, "
            f"{world.joint_count} joints, {contacts} contact rows, T = {horizon} x nu = {nu}), but only "
            f"{_gib(free)} is free; at most about {free // (per_world + per_sample)} worlds fit")
