"""Task configuration: simulation, actors, problem poses, objective, MPPI options and success, from one YAML file."""

from __future__ import annotations

import dataclasses
import math
import warnings
from pathlib import Path
from typing import Any

from wmppi.actors import ObjectConfig, RobotConfig
from wmppi.config import LIVE, ConfigError, MPPIConfig
from wmppi.layouts import LayoutConfig
from wmppi.refine_config import RefineConfig
from wmppi.schema import check, from_mapping, load_yaml
from wmppi.simulation_config import SimulationConfig

__all__ = ["PoseConfig", "TermConfig", "SuccessConfig", "TaskConfig", "load_task", "task_path", "TASKS_DIR",
           "ROBOTS_DIR", "wrap_angle"]

TASKS_DIR = Path(__file__).resolve().parent.parent / "tasks"
ROBOTS_DIR = Path(__file__).resolve().parent.parent / "robots"
try:  # installed: the task and robot folders are the packages wmppi.tasks and wmppi.robots
    import wmppi.robots as _robots
    import wmppi.tasks as _tasks

    TASKS_DIR = Path(_tasks.__file__).resolve().parent
    ROBOTS_DIR = Path(_robots.__file__).resolve().parent
except ImportError:  # pragma: no cover - a source checkout without installation
    pass


@dataclasses.dataclass(frozen=True, kw_only=True)
class PoseConfig:
    """One problem configuration: planar poses ``(x [m], y [m], yaw [rad])`` of actors and of the goal.

    Attributes:
        actors: start pose of each actor placed by this pose (robots, objects, obstacles), by name.
        goal: the goal pose.
        goal_height: height of the goal [m] (for 3D goals).
        heights: height of an object's bottom above the ground at the start [m], by name (0: on the ground;
            for an object on a table, the table's height).
        joints: start positions of the robot's URDF joints in this pose [rad or m], by name, over the robot's
            ``initial_joints``.
    """

    actors: dict[str, tuple[float, float, float]]
    goal: tuple[float, float, float]
    goal_height: float = 0.0
    heights: dict[str, float] = dataclasses.field(default_factory=dict)
    joints: dict[str, float] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(frozen=True, kw_only=True)
class TermConfig:
    """One weighted cost term of the objective; which fields a type needs is checked by the objective.

    Attributes:
        type: the term (see :data:`wmppi.objective.TERMS`).
        weight: its weight (live: a running planner takes it, :data:`wmppi.config.LIVE`).
        actor: the actor the term is about.
        target: the other actor (distance, alignment and clearance terms); body_distance, clearance and
            yaw_alignment may name a fixed actor (an obstacle).
        actors: the actors whose contacts are penalised.
        yaw_symmetry: order of the rotational symmetry about Z (4 for a square box) of the actor (goal_yaw) or
            of the target (yaw_alignment): yaw errors are taken modulo ``2 pi / yaw_symmetry``.
        margin: safety distance of the contact penalty [m], or of the joint-limit term on revolute joints [rad]
            (prismatic limits are kept as they are).
        planar: measure distances in x-y only.
        reference_rpy: reference orientation (roll, pitch, yaw) [rad] of the roll-pitch term.
        joints: the robot joints of the grasp-closure term (the gripper's fingers).
        radius: the distance scale [m] of the grasp-closure term's proximity weight, the distance to the goal
            [m] within which the push-alignment term fades out and beyond which the goal-yaw term fades (0:
            they do not), and the clearance term's distance [m].
        offset: the point of the actor's body frame [m] that a distance, alignment or clearance term measures
            from, instead of the body's origin (the front face of a base, a tool point); it turns with the body.
    """

    type: str
    weight: float = dataclasses.field(default=1.0, metadata=LIVE)
    actor: str | None = None
    target: str | None = None
    actors: tuple[str, ...] = ()
    yaw_symmetry: int = 1
    margin: float = 0.0
    planar: bool = False
    reference_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    joints: tuple[str, ...] = ()
    radius: float = 0.0
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclasses.dataclass(frozen=True, kw_only=True)
class SuccessConfig:
    """When an episode has succeeded.

    Attributes:
        actor: the object that must reach the goal.
        position_tolerance: distance in x-y to the goal [m].
        yaw_tolerance: yaw error [rad]; None: not checked.
        yaw_symmetry: as in :class:`TermConfig`.
        forbidden_contacts: actors the robot and the object must not touch during the episode.
        max_time: simulated time after which the episode fails [s].
        hold_time: how long the criterion must hold without a break [s]; the time to goal is when it began. A
            carried object that merely passes the goal (thrown or dropped through it) does not succeed.
    """

    actor: str
    position_tolerance: float = 0.05
    yaw_tolerance: float | None = None
    yaw_symmetry: int = 1
    forbidden_contacts: tuple[str, ...] = ()
    max_time: float = 30.0
    hold_time: float = 0.0

    def validate(self, source, path):
        check(self.position_tolerance > 0.0, source, f"{path}.position_tolerance",
              f"must be > 0 [m], got {self.position_tolerance}")
        check(self.yaw_tolerance is None or self.yaw_tolerance > 0.0, source, f"{path}.yaw_tolerance",
              f"must be > 0 [rad], got {self.yaw_tolerance}")
        check(self.yaw_symmetry >= 1, source, f"{path}.yaw_symmetry", f"must be >= 1, got {self.yaw_symmetry}")
        check(self.max_time > 0.0, source, f"{path}.max_time", f"must be > 0 [s], got {self.max_time}")
        check(0.0 <= self.hold_time < self.max_time, source, f"{path}.hold_time",
              f"must be >= 0 and < max_time={self.max_time} [s], got {self.hold_time}")


@dataclasses.dataclass(frozen=True, kw_only=True)
class TaskConfig:
    """A whole task, as read from ``tasks/NAME.yaml``.

    Attributes:
        name: the task's name.
        description: a sentence for humans.
        simulation: the simulator.
        robots: the robot (one, the controlled one).
        objects: the objects, obstacles and the goal marker.
        poses: the problem configurations by name.
        default_pose: the pose used when none is named.
        objective: the running-cost terms.
        terminal: the terminal-cost terms.
        discount: ``gamma`` of the running cost, in (0, 1] (live).
        mppi: MPPI options (:class:`~wmppi.config.MPPIConfig` fields; ``nu``, ``noise_sigma`` and the limits come
            from the robot's controls).
        refine: gradient refinement options (:class:`~wmppi.refine_config.RefineConfig` fields); off by default.
        world_randomization: randomize the simulated world as its actors' ``randomize`` sections say.
        success: the success criterion.
        notes: why the defaults are what they are.
        layouts: the distribution of random layouts (:mod:`wmppi.layouts`); None: the task declares none.
        tune: the search space's changes for ``wmppi tune`` (fix, bound, add: :mod:`wmppi.tune.space`).
    """

    name: str
    description: str = ""
    simulation: SimulationConfig = SimulationConfig()
    robots: tuple[RobotConfig, ...]
    objects: tuple[ObjectConfig, ...] = ()
    poses: dict[str, PoseConfig]
    default_pose: str = "1"
    objective: tuple[TermConfig, ...]
    terminal: tuple[TermConfig, ...] = ()
    discount: float = dataclasses.field(default=1.0, metadata=LIVE)
    mppi: dict[str, Any] = dataclasses.field(default_factory=dict)
    refine: dict[str, Any] = dataclasses.field(default_factory=dict)
    world_randomization: bool = True
    success: SuccessConfig
    notes: str = ""
    # layouts and tuning
    layouts: LayoutConfig | None = None
    tune: dict[str, Any] = dataclasses.field(default_factory=dict)
    source: str = ""
    folder: str = ""

    def validate(self, source, path):
        check(len(self.robots) == 1, source, "robots", f"must hold exactly one robot, got {len(self.robots)}")
        names = [a.name for a in self.robots] + [o.name for o in self.objects]
        check(len(set(names)) == len(names), source, "objects", f"actor names must be unique, got {names}")
        check(self.default_pose in self.poses, source, "default_pose",
              f"{self.default_pose!r} is not among the poses {list(self.poses)}")
        for pose_name, pose in self.poses.items():
            for actor in pose.actors:
                check(actor in names, source, f"poses.{pose_name}.actors.{actor}", f"unknown actor (actors: {names})")
            check(pose.goal_height >= 0.0, source, f"poses.{pose_name}.goal_height",
                  f"must be >= 0 [m], got {pose.goal_height}")
            for actor, h in pose.heights.items():
                check(actor in names, source, f"poses.{pose_name}.heights.{actor}", f"unknown actor (actors: {names})")
                check(h >= 0.0, source, f"poses.{pose_name}.heights.{actor}", f"must be >= 0 [m], got {h}")
        check(len(self.objective) > 0, source, "objective",
              "must list at least one cost term (with none, every sample costs the same and the planner only "
              "drifts)")
        check(any(t.weight != 0.0 for t in self.objective + self.terminal), source, "objective",
              "every term has weight 0: the cost is zero for every sample")
        term_types = _term_types()
        for section, terms in (("objective", self.objective), ("terminal", self.terminal)):
            for i, term in enumerate(terms):
                check(term.type in term_types, source, f"{section}[{i}].type",
                      f"unknown term {term.type!r}{_did_you_mean(term.type, term_types)} "
                      f"(terms: {', '.join(term_types)})")
                check(term.margin >= 0.0, source, f"{section}[{i}].margin", f"must be >= 0, got {term.margin}")
                check(term.radius >= 0.0, source, f"{section}[{i}].radius", f"must be >= 0 [m], got {term.radius}")
                check(term.yaw_symmetry >= 1, source, f"{section}[{i}].yaw_symmetry",
                      f"must be >= 1, got {term.yaw_symmetry}")
                for field in ("actor", "target"):
                    value = getattr(term, field)
                    check(value is None or value.split("/")[0] in names, source, f"{section}[{i}].{field}",
                          f"unknown actor {value!r} (actors: {names})")
                for a in term.actors:
                    check(a.split("/")[0] in names, source, f"{section}[{i}].actors",
                          f"unknown actor {a!r} (actors: {names})")
        check(self.success.actor.split("/")[0] in names, source, "success.actor",
              f"unknown actor {self.success.actor!r}")
        for a in self.success.forbidden_contacts:
            check(a in names, source, "success.forbidden_contacts", f"unknown actor {a!r}")
            check(a not in (self.robot.name, self.success.actor.split("/")[0]), source, "success.forbidden_contacts",
                  f"{a!r} is the robot or the success actor, whose contacts with the forbidden actors are measured")
        check(0.0 < self.discount <= 1.0, source, "discount", f"must be in (0, 1], got {self.discount}")
        for key in ("nu", "noise_sigma", "u_min", "u_max", "gamma"):
            check(key not in self.mppi, source, f"mppi.{key}",
                  "comes from the robot's controls (and 'discount'), do not set it here")
        self.mppi_config()  # validates the MPPI section
        self.refine_config()
        # layouts and tuning
        if self.layouts is not None:
            self.layouts.check_task(self)
        if self.tune:
            from wmppi.tune.space import search_space

            search_space(self)  # validates the tune section

    @property
    def robot(self) -> RobotConfig:
        """The controlled robot."""
        return self.robots[0]

    def actor(self, name: str) -> RobotConfig | ObjectConfig:
        """The actor called ``name``."""
        for a in self.robots + self.objects:
            if a.name == name:
                return a
        raise KeyError(f"{self.source}: no actor {name!r}")

    def mppi_config(self, **overrides) -> MPPIConfig:
        """The MPPI options: the ``mppi`` section, the robot's controls, then ``overrides``."""
        controls = self.robot.controls
        data = dict(self.mppi)
        data.update(nu=len(controls), noise_sigma=[c.noise_sigma for c in controls],
                    u_min=[c.lower for c in controls], u_max=[c.upper for c in controls], gamma=self.discount)
        data.update(overrides)
        return MPPIConfig.from_dict(data, source=f"{self.source}: mppi")

    def refine_config(self, **overrides) -> RefineConfig:
        """The gradient-refinement options: the ``refine`` section, then ``overrides``."""
        return from_mapping(RefineConfig, dict(self.refine, **overrides), self.source, "refine")

    def pose(self, name: str | None = None) -> PoseConfig:
        """The problem configuration ``name`` (default: ``default_pose``)."""
        name = self.default_pose if name is None else str(name)
        if name not in self.poses:
            raise ConfigError(f"{self.source}: no pose {name!r} (poses: {', '.join(self.poses)})")
        return self.poses[name]

    def resolve_urdf(self, urdf: str) -> Path:
        """The URDF path: relative to the task file's folder, then to the shipped robots folder."""
        for base in (Path(self.folder), ROBOTS_DIR):
            p = (base / urdf).resolve()
            if p.is_file():
                return p
        raise ConfigError(f"{self.source}: field 'robots.urdf': file {urdf!r} not found "
                          f"(looked in {self.folder} and {ROBOTS_DIR})")


def _term_types() -> tuple[str, ...]:
    """The objective's term names (:data:`wmppi.objective.TERMS`), imported on use: the objective module loads
    Warp kernels, which reading a task file does not need otherwise."""
    from wmppi.objective import TERMS

    return tuple(TERMS)


def _did_you_mean(name: str, known) -> str:
    import difflib

    close = difflib.get_close_matches(name, list(known), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def task_path(name_or_path: str | Path) -> Path:
    """A task file: a path to a YAML file, or the name of a shipped task (``push_box``)."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml"):
        return p
    shipped = TASKS_DIR / f"{name_or_path}.yaml"
    if not shipped.is_file():
        known = sorted(q.stem for q in TASKS_DIR.glob("*.yaml"))
        raise ConfigError(f"unknown task {str(name_or_path)!r} (shipped tasks: {', '.join(known)})")
    return shipped


def load_task(name_or_path: str | Path) -> TaskConfig:
    """Read and validate a task file; every error names the file and the field."""
    path = task_path(name_or_path)
    data = load_yaml(path)
    data = dict(data, source=str(path), folder=str(path.resolve().parent))
    from wmppi.control_limits import check_pose_joints, fill_control_bounds, load_warnings

    if isinstance(data.get("robots"), list):  # the controls' bounds filled in a copy, from the URDF's limits
        data["robots"] = [dict(r, controls=list(r["controls"])) if isinstance(r, dict) and
                          isinstance(r.get("controls"), list) else r for r in data["robots"]]
    fill_control_bounds(data, folder=data["folder"])
    task = from_mapping(TaskConfig, data, str(path))
    from wmppi.urdf_file import check_urdf

    for i, robot in enumerate(task.robots):
        check_urdf(task.resolve_urdf(robot.urdf), str(path), f"robots[{i}].urdf")
    check_pose_joints(task)
    for message in load_warnings(task, data):
        warnings.warn(message, UserWarning, stacklevel=2)
    return task


def wrap_angle(angle: float) -> float:
    """``angle`` wrapped to ``[-pi, pi)``."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi
