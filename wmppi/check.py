"""``wmppi check TASK``: validate a task file completely without planning, and print what it describes.

Reads the task (every field), each robot's URDF with :mod:`wmppi.robot` (joints, limits, kinematic chains), checks
every joint and link the task names against it, then builds one world of the task and binds its objective, as a
planner would, so that every name the simulator and the cost terms resolve is resolved. No rollout runs.

Exit status: 0 when the file is good, 1 with the errors otherwise.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

__all__ = ["TaskCheck", "check_task", "not_driven_error", "joint_types", "add_parser", "run"]

_UNITS = {"revolute": ("rad", "rad/s", "N m"), "prismatic": ("m", "m/s", "N")}


@dataclasses.dataclass
class TaskCheck:
    """What :func:`check_task` found.

    Attributes:
        source: the task file.
        errors: what makes the file unusable, each naming the field.
        warnings: what is allowed but probably not meant.
        lines: the description of the task (robots, controls, objects, terms), for humans.
    """

    source: str
    errors: list[str] = dataclasses.field(default_factory=list)
    warnings: list[str] = dataclasses.field(default_factory=list)
    lines: list[str] = dataclasses.field(default_factory=list)

    @property
    def ok(self) -> bool:
        """No errors."""
        return not self.errors


def _fmt(value: float) -> str:
    return "inf" if math.isinf(value) else f"{value:g}"


def _joint_types(urdf: Path) -> dict[str, str]:
    root = ET.parse(urdf).getroot()
    return {j.get("name"): j.get("type") for j in root.findall("joint")}


def _leaves(urdf: Path) -> list[str]:
    root = ET.parse(urdf).getroot()
    parents = {j.find("parent").get("link") for j in root.findall("joint")}
    return [link.get("name") for link in root.findall("link") if link.get("name") not in parents]


def not_driven_error(source, field: str, joint: str, *, types: dict[str, str], driven, base: str) -> str:
    """The error for a control that names ``joint``, which is not a driven DOF of the robot: the one rule of
    ``wmppi check`` and of the simulator's world building.

    Args:
        source: the task file.
        field: the control's field (``robots[i].controls[j].joint``).
        joint: the name the control gives.
        types: the URDF's joints by name, their ``type`` attribute.
        driven: the URDF joints that have a DOF, in chain order.
        base: the robot's base kind.
    """
    from wmppi.actors import DIFFERENTIAL_COMMANDS, OMNI_DOFS

    why = "a fixed joint, which has no DOF" if types.get(joint) == "fixed" else \
        "not a joint of the URDF" if joint not in types else f"a {types[joint]} joint"
    base_dofs = {"omnidirectional": OMNI_DOFS, "differential": DIFFERENTIAL_COMMANDS}.get(base, ())
    return (f"{source}: field '{field}': {joint!r} is not a driven DOF ({why}); "
            f"driven joints of the URDF: {', '.join(driven) or 'none'}"
            + (f"; of the {base} base: {', '.join(base_dofs)}" if base_dofs else
               f"; base DOFs {', '.join(OMNI_DOFS)} need base: omnidirectional"))


def joint_types(urdf) -> dict[str, str]:
    """A URDF's joints by name: their ``type`` attribute (``revolute``, ``fixed``, ...)."""
    return _joint_types(Path(urdf))


def _check_robot(task, r: int, robot_config, report: TaskCheck, filled: dict[str, str]) -> None:
    from wmppi.actors import DIFFERENTIAL_COMMANDS, OMNI_DOFS
    from wmppi.control_limits import control_limit
    from wmppi.robot import RobotDescription, read_joint_limits

    path = task.resolve_urdf(robot_config.urdf)
    where = f"robots[{r}]"
    try:
        robot = RobotDescription.from_urdf(path)
    except ValueError as e:
        report.errors.append(f"{task.source}: field '{where}.urdf': {e}")
        return
    types = _joint_types(path)
    limits = read_joint_limits(path)
    out = report.lines
    out.append(f"robot {robot_config.name!r}: {path} (URDF robot {robot.name!r}), base {robot_config.base}, "
               f"root link {robot.root_link!r}")
    out.append(f"  joints ({robot.dof} actuated, chain order):")
    lower, upper = robot.joint_limits
    for i, name in enumerate(robot.joint_names):
        kind = "prismatic" if types.get(name) == "prismatic" else "revolute"
        pos, vel, eff = _UNITS[kind]
        out.append(f"    {name}: {types.get(name, kind)}, position [{_fmt(lower[i])}, {_fmt(upper[i])}] {pos}, "
                   f"velocity {_fmt(robot.velocity_limits[i])} {vel}, effort {_fmt(robot.effort_limits[i])} {eff}")
    fixed = sorted(n for n, t in types.items() if t == "fixed")
    if fixed:
        out.append(f"  fixed joints (no DOF): {', '.join(fixed)}")
    out.append("  kinematic chains:")
    for leaf in _leaves(path):
        chain = robot.chain(robot.root_link, leaf)
        out.append(f"    {robot.root_link} -> {leaf}: {', '.join(chain) if chain else '(no actuated joint)'}")
    # every joint and link the robot's section names
    driven = set(robot.joint_names)
    for i, c in enumerate(robot_config.controls):
        field = f"{where}.controls[{i}].joint"
        if c.joint in OMNI_DOFS or (robot_config.base == "differential" and c.joint in DIFFERENTIAL_COMMANDS):
            continue
        if c.joint not in driven:
            report.errors.append(not_driven_error(task.source, field, c.joint, types=types,
                                                  driven=robot.joint_names, base=robot_config.base))
    for name in robot_config.initial_joints:
        if name not in driven:
            report.errors.append(f"{task.source}: field '{where}.initial_joints.{name}': not a driven joint of "
                                 f"{path.name} (driven joints: {', '.join(robot.joint_names)})")
    if robot_config.differential is not None:
        d = robot_config.differential
        for field in ("left_wheel", "right_wheel"):
            if getattr(d, field) not in driven:
                report.errors.append(f"{task.source}: field '{where}.differential.{field}': "
                                     f"{getattr(d, field)!r} is not a driven joint of {path.name}")
        for caster in d.casters:
            if caster not in robot.link_names:
                report.errors.append(f"{task.source}: field '{where}.differential.casters': no link {caster!r} "
                                     f"in {path.name}")
    for link in robot_config.link_friction:
        if link not in robot.link_names:
            report.errors.append(f"{task.source}: field '{where}.link_friction.{link}': no link {link!r} in "
                                 f"{path.name} (links: {', '.join(robot.link_names)})")
    # the controls and their bounds
    out.append(f"  controls (nu = {len(robot_config.controls)}, the order of the control vector):")
    for i, c in enumerate(robot_config.controls):
        line = (f"    [{i}] {c.joint}: {c.mode}, [{_fmt(c.lower)}, {_fmt(c.upper)}], noise sigma {_fmt(c.noise_sigma)}"
                + (f", gain {_fmt(c.gain)}" if c.joint not in OMNI_DOFS else ""))
        limit = control_limit(limits, c.joint, c.mode)
        if limit is not None:
            lo, hi, what = limit
            line += f"; URDF {what}: [{_fmt(lo)}, {_fmt(hi)}]"
        if f"{where}.controls[{i}]" in filled:
            line += f" ({filled[f'{where}.controls[{i}]']}: the file does not set them)"
        out.append(line)


# the fields each term type reads besides type and weight (from wmppi.objective); a field set on a term that
# does not read it is a warning
_TERM_FIELDS = {
    "body_distance": {"actor", "target", "planar", "offset"},
    "goal_distance": {"actor", "planar", "offset"},
    "goal_yaw": {"actor", "yaw_symmetry", "radius"},
    "push_alignment": {"actor", "target", "radius", "offset"},
    "roll_pitch": {"actor", "reference_rpy"},
    "clearance": {"actor", "target", "planar", "radius", "offset"},
    "yaw_alignment": {"actor", "target", "yaw_symmetry"},
    "contact": {"actors", "margin"},
    "control_effort": set(),
    "joint_limits": {"margin"},
    "grasp_closure": {"actor", "target", "joints", "radius"},
}


def _check_term_fields(task, report: TaskCheck) -> None:
    import dataclasses as dc

    from wmppi.task import TermConfig

    defaults = {f.name: f.default for f in dc.fields(TermConfig) if f.name not in ("type", "weight")}
    for section, terms in (("objective", task.objective), ("terminal", task.terminal)):
        for i, term in enumerate(terms):
            reads = _TERM_FIELDS.get(term.type)
            if reads is None:
                continue
            for name, default in defaults.items():
                if name not in reads and getattr(term, name) != default:
                    report.warnings.append(f"{task.source}: field '{section}[{i}].{name}': a {term.type} term "
                                           f"does not read it (it reads {', '.join(sorted(reads)) or 'no field'})")


def _describe_task(task, report: TaskCheck) -> None:
    out = report.lines
    s = task.simulation
    out.insert(0, f"task {task.name!r}: {task.description}".rstrip(": "))
    out.insert(1, f"simulation: solver {s.solver}, dt {s.dt:g} s, {s.substeps} substeps"
                  + (f" ({s.rollout_substeps} in the rollouts)" if s.rollout_substeps else ""))
    out.append(f"objects ({len(task.objects)}):")
    for o in task.objects:
        kind = "goal marker" if o.goal_marker else "fixed obstacle" if o.fixed else f"free, {o.mass:g} kg"
        out.append(f"  {o.name}: {o.shape} {' x '.join(f'{v:g}' for v in o.size)} m, {kind}, friction {o.friction:g}")
    out.append(f"poses: {', '.join(task.poses)} (default {task.default_pose})")
    placed = [a.name for a in task.robots + task.objects if not getattr(a, "goal_marker", False)]
    for name, pose in task.poses.items():
        for actor in placed:
            if actor not in pose.actors:
                report.warnings.append(f"{task.source}: field 'poses.{name}.actors': no start pose for "
                                       f"{actor!r}: it starts at (0, 0, 0)")
    for section, terms in (("objective (running cost)", task.objective), ("terminal cost", task.terminal)):
        out.append(f"{section}: {len(terms)} term(s)")
        for t in terms:
            names = [f"{f}={getattr(t, f)}" for f in ("actor", "target") if getattr(t, f) is not None]
            if t.actors:
                names.append(f"actors={list(t.actors)}")
            if t.joints:
                names.append(f"joints={list(t.joints)}")
            out.append(f"  {t.type}: weight {t.weight:g}" + (f", {', '.join(names)}" if names else ""))
    c = task.mppi_config()
    out.append(f"mppi: K = {c.samples}, T = {c.horizon}, nu = {c.nu}, noise {c.noise}"
               + (" (scrambled)" if c.halton_scramble else "") + f", beta rule {c.beta_rule}, "
               f"eta band [{c.eta_lower:g}, {c.eta_upper:g}]")


def check_task(name_or_path, *, device: str = "cpu") -> TaskCheck:
    """Validate a task file completely, without planning; see the module docstring.

    Args:
        name_or_path: a shipped task's name or a task YAML file.
        device: the Warp device the one world is built on.
    """
    from wmppi.config import ConfigError
    from wmppi.task import load_task, task_path

    try:
        source = str(task_path(name_or_path))
    except ConfigError as e:
        return TaskCheck(str(name_or_path), errors=[str(e)])
    report = TaskCheck(source)
    try:
        with warnings.catch_warnings(record=True) as caught:  # what reading the file warns of
            warnings.simplefilter("always")
            task = load_task(source)
    except ConfigError as e:
        report.errors.append(str(e))
        return report
    report.warnings.extend(str(w.message) for w in caught if issubclass(w.category, UserWarning))
    from wmppi.control_limits import fill_control_bounds
    from wmppi.schema import load_yaml

    filled = fill_control_bounds(load_yaml(source), folder=task.folder)
    for r, robot in enumerate(task.robots):
        _check_robot(task, r, robot, report, filled)
    _describe_task(task, report)
    _check_term_fields(task, report)
    if report.errors:  # the simulator would stop at the first of them, less clearly
        return report
    import warp as wp

    from wmppi.sim_rollout import task_rollout

    try:  # one world, its objective bound: every name the simulator and the terms resolve
        rollout = task_rollout(task, 1, horizon=task.mppi_config().horizon, device=device)
        rollout.sim.body_index(task.success.actor, "success.actor")  # what the episode follows
        if task.success.forbidden_contacts:
            rollout.sim.contact_group(task.success.forbidden_contacts)
        report.lines.append(f"one world built: {rollout.sim.coords_per_world} coordinates, "
                            f"{rollout.sim.dofs_per_world} DOFs, {rollout.sim.bodies_per_world} bodies")
    except ConfigError as e:
        report.errors.append(str(e))
    except Exception as e:  # noqa: BLE001 - whatever building fails with is reported, not raised
        report.errors.append(f"{source}: building the task's world failed: {type(e).__name__}: {e}")
    finally:
        wp.synchronize()
    return report


def add_parser(sub) -> None:
    """The ``check`` subcommand's arguments."""
    p = sub.add_parser("check", help="validate a task file completely without planning, and describe it")
    p.add_argument("task", help="a shipped task (push_box) or a task YAML file")
    p.add_argument("--device", default="cpu", help="where the one world is built (default: cpu)")


def run(args) -> int:
    """``wmppi check``: print the description, the warnings and the errors; 0 when the file is good, else 1."""
    import warp as wp

    wp.config.log_level = wp.LOG_WARNING
    report = check_task(args.task, device=args.device)
    for line in report.lines:
        print(line)
    for w in report.warnings:
        print(f"warning: {w}")
    for e in report.errors:
        print(f"error: {e}", file=sys.stderr)
    if report.ok:
        print(f"ok: {report.source} is a valid task" + (f" ({len(report.warnings)} warning(s))" if report.warnings
                                                         else ""))
        return 0
    print(f"wmppi check: {report.source}: {len(report.errors)} error(s)", file=sys.stderr)
    return 1
