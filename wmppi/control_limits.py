"""A robot's controls against its URDF when a task file is read: bounds taken from the URDF's limits where the file
leaves them out, warnings for a range wider than the URDF's limit and for an arm whose velocity drives carry its
weight, and the joints a pose starts the robot at.

The limits are read with :func:`wmppi.robot.read_joint_limits` (no kinematic chain is built); ``wmppi check`` uses
the same rules.
"""

from __future__ import annotations

import math
from pathlib import Path

__all__ = ["control_limit", "fill_control_bounds", "load_warnings", "check_pose_joints", "DRIVEN_TYPES"]

DRIVEN_TYPES = ("revolute", "continuous", "prismatic")
"""URDF joint types with a DOF; a control, ``initial_joints`` and a pose's ``joints`` name only these."""

_UNITS = {"revolute": ("rad", "rad/s", "N m"), "prismatic": ("m", "m/s", "N")}


def _fmt(value: float) -> str:
    return "inf" if math.isinf(value) else f"{value:g}"


def control_limit(limits, joint: str, mode: str) -> tuple[float, float, str] | None:
    """The URDF's bound on a control's command, ``(lower, upper, what)``: the position limits for a position
    control, +-the velocity or effort limit otherwise; None where the joint is not the URDF's or has no such limit.

    Args:
        limits: the URDF's joints (:func:`wmppi.robot.read_joint_limits`).
        joint: the control's joint.
        mode: the control's mode.
    """
    limit = limits.get(joint)
    if limit is None or limit.type not in DRIVEN_TYPES:
        return None
    pos, vel, eff = _UNITS["prismatic" if limit.type == "prismatic" else "revolute"]
    if mode == "position":
        if math.isinf(limit.lower) and math.isinf(limit.upper):
            return None
        return limit.lower, limit.upper, f"position limits [{pos}]"
    value = limit.velocity if mode == "velocity" else limit.effort
    if math.isinf(value) or value <= 0.0:
        return None
    return -value, value, f"{mode} limit [{vel if mode == 'velocity' else eff}]"


def _limits_of(urdf, folder: str):
    """The URDF's limits, or None where the file cannot be found or read (the task's checks report it)."""
    from wmppi.robot import read_joint_limits
    from wmppi.task import ROBOTS_DIR

    if not isinstance(urdf, str):
        return None
    for base in (Path(folder), ROBOTS_DIR):
        path = (base / urdf).resolve()
        if path.is_file():
            try:
                return read_joint_limits(path)
            except Exception:  # noqa: BLE001 - a broken URDF is reported by check_urdf, naming the field
                return None
    return None


def _raw_robots(data):
    robots = data.get("robots") if isinstance(data, dict) else None
    return [(i, r) for i, r in enumerate(robots) if isinstance(r, dict)] if isinstance(robots, list) else []


def fill_control_bounds(data: dict, *, folder: str) -> dict[str, str]:
    """Give each control of the raw task ``data`` that leaves out ``lower`` or ``upper`` the URDF's limit on its
    command (velocity, effort or position; see :func:`control_limit`), in place; a control on a base DOF, or on a
    joint without that limit, keeps the default (-1, 1).

    Returns:
        By control filled (``robots[i].controls[j]``), what it took: ``lower and upper from the URDF's ...``.
    """
    notes = {}
    for i, robot in _raw_robots(data):
        controls = robot.get("controls")
        if not isinstance(controls, list) or not any(isinstance(c, dict) and not {"lower", "upper"} <= set(c)
                                                     for c in controls):
            continue
        limits = _limits_of(robot.get("urdf"), folder)
        if limits is None:
            continue
        for j, c in enumerate(controls):
            if not isinstance(c, dict) or {"lower", "upper"} <= set(c):
                continue
            limit = control_limit(limits, c.get("joint"), c.get("mode", "velocity"))
            if limit is None:
                continue
            lo, hi, what = limit
            filled = [k for k in ("lower", "upper") if k not in c]
            controls[j] = c = dict(c, **{k: v for k, v in (("lower", lo), ("upper", hi)) if k in filled})
            notes[f"robots[{i}].controls[{j}]"] = f"{' and '.join(filled)} from the URDF's {what}"
    return notes


def load_warnings(task, data: dict) -> list[str]:
    """What reading ``task`` (from the raw ``data``) warns of: a control wider than the URDF's limit on its
    command, and an arm under velocity drives whose ``gravity_compensation`` the file does not set."""
    out = []
    raw = dict(_raw_robots(data))
    for i, robot in enumerate(task.robots):
        limits = _limits_of(robot.urdf, task.folder) or {}
        for j, c in enumerate(robot.controls):
            limit = control_limit(limits, c.joint, c.mode)
            if limit is not None:
                lo, hi, what = limit
                if c.lower < lo - 1e-9 or c.upper > hi + 1e-9:
                    out.append(f"{task.source}: field 'robots[{i}].controls[{j}]': the range "
                               f"[{_fmt(c.lower)}, {_fmt(c.upper)}] of {c.joint!r} is wider than the URDF's "
                               f"{what} [{_fmt(lo)}, {_fmt(hi)}]")
        arm = [c.joint for c in robot.controls if c.mode == "velocity" and c.joint in limits
               and limits[c.joint].type in DRIVEN_TYPES]
        if arm and "gravity_compensation" not in raw.get(i, {}):
            out.append(f"{task.source}: field 'robots[{i}].gravity_compensation': not set, so off, while "
                       f"{', '.join(map(repr, arm))} are velocity-driven: a velocity drive resists motion, not "
                       f"gravity, so the arm sags under its own weight; set it true to cancel gravity on the "
                       f"robot's bodies, as an arm's controller does, or false where the robot carries its weight")
    return out


def check_pose_joints(task) -> None:
    """Refuse a pose's ``joints`` naming what is not a driven URDF joint (the robot's ``initial_joints`` are
    checked by ``wmppi check`` and where the world is built)."""
    from wmppi.config import ConfigError

    limits = _limits_of(task.robot.urdf, task.folder)
    if limits is None:
        return
    driven = [name for name, lim in limits.items() if lim.type in DRIVEN_TYPES]
    urdf = Path(task.robot.urdf).name
    fields = [(f"poses.{p}.joints.{n}", n) for p, pose in task.poses.items() for n in pose.joints]
    for field, name in fields:
        if name not in driven:
            why = "a fixed joint, which has no DOF" if name in limits else "no such joint"
            raise ConfigError(f"{task.source}: field '{field}': {name!r} is not a driven joint of {urdf} ({why}; "
                              f"driven joints: {', '.join(driven) or 'none'})")
