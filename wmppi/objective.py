"""Objectives: one cost per world per step, computed on the device from the simulator's state.

An objective states the optimal control problem's cost: MPPI minimises, over the control sequence ``u``,

    sum_{t=0}^{T-1} gamma^t c_t(x_{t+1}, u_t) + c_T(x_T)

subject to the simulated dynamics ``x_{t+1} = f(x_t, u_t)``. :meth:`Objective.running` adds ``c_t`` of every
world to ``costs[:, t]``; :meth:`Objective.terminal` adds ``c_T``. Both only launch kernels (they are
recorded in the planner's graph). A custom objective is a subclass with these two methods (and
:meth:`Objective.bind` to resolve names once).
"""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np
import warp as wp

from wmppi.config import ConfigError, finite32
from wmppi.kernels import costs as k
from wmppi.task import TaskConfig, TermConfig

__all__ = ["Objective", "WeightedSumObjective", "TermSpec", "TERMS", "RADIUS_POSITIVE", "RADIUS_FADE"]

RADIUS_POSITIVE = "positive"
"""A term's ``radius`` is its distance scale and must be > 0 [m]."""
RADIUS_FADE = "fade"
"""A term's ``radius`` is a fade distance, >= 0 [m] (0: no fade)."""
_NEEDS = {"actors": "the actors to penalise", "joints": "the gripper's joints"}  # what an empty list lacks


@dataclasses.dataclass(frozen=True, kw_only=True)
class TermSpec:
    """One cost term type of a task's ``objective``/``terminal`` lists: what it computes, the fields it reads and
    the kernel that evaluates it.

    Attributes:
        name: the ``type`` of the term in a task file.
        doc: what it adds to a world's cost.
        required: fields of :class:`~wmppi.task.TermConfig` it cannot do without (names given; lists not empty).
        radius: how it reads ``radius``: :data:`RADIUS_POSITIVE`, :data:`RADIUS_FADE`, or None (not read).
        offset: it measures from the point ``offset`` of its actor's frame [m] (default: the origin).
        fixed_target: its target may be a fixed actor (an obstacle), whose constant pose stands for a body.
        reads_joints: it reads ``joint_q`` (which the maximal-coordinate solvers recover by IK first).
        needs_contacts: it reads the simulator's contacts of the named ``actors``.
        kernel: the Warp kernel that evaluates it.
        pose_kind: its row kind of ``kernel`` when that is ``cost_pose_terms`` (every pose term of a section in one
            launch), else None.
        option: the pose row's integer option: ``"planar"`` (x-y distances) or ``"yaw_symmetry"``.
        resolve: ``resolve(sim, term, where) -> dict`` of the indices and device arrays it needs beyond its actor,
            target and contact group, once at bind time (None: none).
        launch: ``launch(objective, sim, term, bound, controls, step, column, costs)`` adds its cost to
            ``costs[:, column]``, for a term with its own kernel (``controls`` is None for a terminal cost).
    """

    name: str
    doc: str
    required: tuple[str, ...] = ()
    radius: str | None = None
    offset: bool = False
    fixed_target: bool = False
    reads_joints: bool = False
    needs_contacts: bool = False
    kernel: Any = None
    pose_kind: int | None = None
    option: str = "planar"
    resolve: Callable[..., dict] | None = None
    launch: Callable[..., None] | None = None


def _roll_pitch_reference(sim, term: TermConfig, where: str) -> dict:
    roll, pitch, yaw = term.reference_rpy
    return {"reference": wp.quat_rpy(roll, pitch, yaw)}


def _joint_limit_coords(sim, term: TermConfig, where: str) -> dict:
    m = sim.model
    n = sim.dofs_per_world
    lower = m.joint_limit_lower.numpy()[:n]
    upper = m.joint_limit_upper.numpy()[:n]
    types = m.joint_type.numpy()[: m.joint_count // sim.world_count]
    q_start = m.joint_q_start.numpy()
    qd_start = m.joint_qd_start.numpy()
    import newton  # on use: the term specs load with a task file, which needs no Newton

    coords, lo, hi = [], [], []
    # the margin is an angle: revolute limits are shrunk by it on the host, prismatic ones (fingers a few cm
    # long) are kept as they are
    for j, jt in enumerate(types):
        if jt in (int(newton.JointType.REVOLUTE), int(newton.JointType.PRISMATIC)):
            m_j = term.margin if jt == int(newton.JointType.REVOLUTE) else 0.0
            coords.append(q_start[j])
            lo.append(lower[qd_start[j]] + m_j)
            hi.append(upper[qd_start[j]] - m_j)
    return {"coords": wp.array(np.array(coords, dtype=np.int32)), "lower": wp.array(np.array(lo, dtype=np.float32)),
            "upper": wp.array(np.array(hi, dtype=np.float32))}


def _gripper_coords(sim, term: TermConfig, where: str) -> dict:
    m = sim.model
    lower = m.joint_limit_lower.numpy()
    q_start = m.joint_q_start.numpy()
    qd_start = m.joint_qd_start.numpy()
    coords, lo, opening = [], [], []
    for i, name in enumerate(term.joints):
        j = sim.joint_index(name, f"{where}.joints[{i}]")
        coords.append(q_start[j])
        lo.append(lower[qd_start[j]])
        opening.append(sim.initial_state.joint_q[q_start[j]])  # the opening is the initial one
        if not opening[-1] > lo[-1]:
            raise ConfigError(f"{sim.task.source}: field '{where}.joints[{i}]': joint {name!r} starts closed "
                              f"(at its lower limit); grasp_closure measures closure from the initial opening")
    return {"coords": wp.array(np.array(coords, dtype=np.int32)), "lower": wp.array(np.array(lo, dtype=np.float32)),
            "opening": wp.array(np.array(opening, dtype=np.float32))}


def _launch_contact(objective, sim, term, r, controls, step, column, costs):
    sim.launch_contact_cost(r["group"], costs, column, weight=r["weights"], weight_index=r["weight_index"],
                            margin=term.margin,
                            stiffness=sim.task.simulation.contact_ke, forces=sim.has_contact_forces)


def _launch_control_effort(objective, sim, term, r, controls, step, column, costs):
    if controls is not None:  # a terminal cost has no controls
        wp.launch(k.cost_control_effort, dim=sim.world_count,
                  inputs=[controls, step, objective.control_scale, r["weights"], r["weight_index"], column, costs],
                  device=sim.device)


def _launch_joint_limits(objective, sim, term, r, controls, step, column, costs):
    wp.launch(k.cost_joint_limits, dim=sim.world_count,
              inputs=[sim.state.joint_q, sim.coords_per_world, r["coords"], r["lower"], r["upper"], r["weights"],
                      r["weight_index"], column, costs], device=sim.device)


def _launch_grasp_closure(objective, sim, term, r, controls, step, column, costs):
    s = sim.state
    wp.launch(k.cost_grasp_closure, dim=sim.world_count,
              inputs=[s.body_q, sim.bodies_per_world, r["body"], r["target"], s.joint_q, sim.coords_per_world,
                      r["coords"], r["lower"], r["opening"], term.radius, r["weights"], r["weight_index"], column,
                      costs],
              device=sim.device)


# p_actor of the terms with ``offset``: the point ``offset`` [m] of the actor's frame (default its origin)
TERMS: dict[str, TermSpec] = {spec.name: spec for spec in (
    TermSpec(name="body_distance", doc="weight * |p_actor - p_target| [m] (actor or robot link 'robot/link')",
             required=("actor", "target"), offset=True, fixed_target=True, kernel=k.cost_pose_terms,
             pose_kind=k.BODY_DISTANCE),
    TermSpec(name="goal_distance", doc="weight * |p_actor - p_goal| [m]", required=("actor",), offset=True,
             kernel=k.cost_pose_terms, pose_kind=k.GOAL_DISTANCE),
    TermSpec(name="goal_yaw", doc="weight * |yaw_actor - yaw_goal| [rad], modulo the actor's symmetry; with radius "
             "> 0 [m] faded in towards the goal: times min(1, (radius / r)^2), r the x-y distance |p_actor - p_goal|",
             required=("actor",), radius=RADIUS_FADE, kernel=k.cost_pose_terms, pose_kind=k.GOAL_YAW,
             option="yaw_symmetry"),
    TermSpec(name="push_alignment", doc="weight * (cos(theta) + 1), theta between object->robot (target) and "
             "object->goal; with radius > 0 [m] faded out near the goal by min(1, (r / radius)^2), r the x-y "
             "distance |p_actor - p_goal|",
             required=("actor", "target"), radius=RADIUS_FADE, offset=True, kernel=k.cost_pose_terms,
             pose_kind=k.PUSH_ALIGNMENT),
    TermSpec(name="roll_pitch", doc="weight * |(roll, pitch)| [rad] of a link relative to reference_rpy",
             required=("actor",), kernel=k.cost_pose_terms, pose_kind=k.ROLL_PITCH, resolve=_roll_pitch_reference),
    TermSpec(name="clearance", doc="weight * max(0, radius - |p_actor - p_target|) [m] (x-y with planar): keeps an "
             "actor (an object, the robot) radius away from another, a fixed obstacle or a body, before the two touch",
             required=("actor", "target"), radius=RADIUS_POSITIVE, offset=True, fixed_target=True,
             kernel=k.cost_pose_terms, pose_kind=k.CLEARANCE),
    TermSpec(name="yaw_alignment", doc="weight * |yaw_actor - yaw_target| [rad], modulo the target's symmetry "
             "(yaw_symmetry: 4 turns a gripper square to a box's faces)",
             required=("actor", "target"), fixed_target=True, kernel=k.cost_pose_terms, pose_kind=k.YAW_ALIGNMENT,
             option="yaw_symmetry"),
    TermSpec(name="contact", doc="weight * contact force [N] on the named actors: the solver's contact forces where "
             "it reports them (XPBD, MuJoCo), plus contact_ke * penetration beyond margin (every solver)",
             required=("actors",), needs_contacts=True, kernel=k.cost_contact, launch=_launch_contact),
    TermSpec(name="control_effort", doc="weight * |u_t|^2", kernel=k.cost_control_effort,
             launch=_launch_control_effort),
    TermSpec(name="joint_limits", doc="weight * squared violation [rad^2 or m^2] of the robot's joint limits, the "
             "revolute ones shrunk by margin [rad]",
             reads_joints=True, kernel=k.cost_joint_limits, resolve=_joint_limit_coords, launch=_launch_joint_limits),
    TermSpec(name="grasp_closure", doc="weight * ((1 - s) * max_j c_j^2 - s * max(0, min_j c_j)), c_j the closure of "
             "the named joints (0 at their initial opening, 1 at the lower limit), s = exp(-(|p_actor - p_target| / "
             "radius)^2): away from the target the gripper is held at its opening, near it closing pays once every "
             "finger closes",
             required=("actor", "target", "joints"), radius=RADIUS_POSITIVE, reads_joints=True,
             kernel=k.cost_grasp_closure, resolve=_gripper_coords, launch=_launch_grasp_closure),
)}
"""Every cost term type by name."""


class Objective(abc.ABC):
    """Base class: running and terminal costs per world, from the simulator (see the module docstring)."""

    def bind(self, sim) -> None:
        """Resolve names to indices and allocate device arrays, once, before any rollout.

        The goal starts as the goal of the simulator's pose (:meth:`set_goal` moves it).
        """
        self.sim = sim
        with wp.ScopedDevice(sim.device):
            self.goal_position = wp.zeros(1, dtype=wp.vec3)
            self.goal_yaw = wp.zeros(1, dtype=float)
        p = sim.pose
        self.set_goal((p.goal[0], p.goal[1], p.goal_height), p.goal[2])

    def set_goal(self, position, yaw: float = 0.0) -> None:
        """The goal pose: position ``(x, y, z)`` [m] and yaw [rad] (copied into device arrays)."""
        p = np.asarray(position, dtype=np.float64).reshape(-1)
        if p.shape != (3,) or not np.all(finite32(p)) or not finite32(yaw):
            raise ValueError(f"Objective.set_goal: position must be 3 finite numbers and yaw finite, got {p}, {yaw}")
        self.goal_position.assign(np.array([p], dtype=np.float32))
        self.goal_yaw.assign(np.array([yaw], dtype=np.float32))

    @abc.abstractmethod
    def running(self, sim, controls: wp.array3d[float], step: int, costs: wp.array2d[float]) -> None:
        """Add ``c_t`` of every world, after the simulator stepped with ``controls[:, step]``, to ``costs[:, step]``."""

    def terminal(self, sim, costs: wp.array2d[float]) -> None:  # noqa: B027 - optional hook, no terminal cost
        """Add ``c_T`` of every world to ``costs[:, 0]`` (a ``(K, 1)`` view); no terminal cost by default."""


class WeightedSumObjective(Objective):
    """A weighted sum of the cost terms of :data:`TERMS`, as declared in a task file.

    Args:
        running_terms: the terms of ``c_t``.
        terminal_terms: the terms of ``c_T``.
        source: where the terms come from, named in errors.
    """

    def __init__(self, running_terms, terminal_terms=(), *, source: str = "objective"):
        self.running_terms = tuple(running_terms)
        self.terminal_terms = tuple(terminal_terms)
        self.source = source
        for section, terms in (("objective", self.running_terms), ("terminal", self.terminal_terms)):
            for i, term in enumerate(terms):
                _check_term(term, f"{source}: field '{section}[{i}]")

    @classmethod
    def from_task(cls, task: TaskConfig) -> WeightedSumObjective:
        """The objective a task file declares."""
        return cls(task.objective, task.terminal, source=task.source)

    def bind(self, sim) -> None:
        super().bind(sim)
        self._bound = {}
        self._pose_tables = {}
        self.term_weights = {}
        with wp.ScopedDevice(sim.device):
            self.control_scale = wp.ones(len(sim.task.robot.controls), dtype=float)
            for section, terms in (("objective", self.running_terms), ("terminal", self.terminal_terms)):
                # every weight of the section on the device: the kernels read them there (set_weight writes them)
                weights = wp.array(np.array([t.weight for t in terms] or [0.0], dtype=np.float32))
                self.term_weights[section] = weights
                for i, term in enumerate(terms):
                    self._bound[id(term)] = dict(self._resolve(sim, term, f"{section}[{i}]"), weights=weights,
                                                 weight_index=i)
                self._pose_tables[section] = self._pose_table(terms)
        # the maximal-coordinate solvers leave joint_q stale: sections with a joint term recover it first
        self._needs_ik = {section: sim.maximal_coordinates and any(TERMS[t.type].reads_joints for t in terms)
                          for section, terms in (("objective", self.running_terms), ("terminal", self.terminal_terms))}

    def _pose_table(self, terms):
        """The pose terms of a section as the (terms, weights, references, scales, offsets, fixed targets) arrays
        of ``cost_pose_terms``."""
        rows, weights, references, scales, offsets, fixed_targets = [], [], [], [], [], []
        for term in terms:
            spec = TERMS[term.type]
            if spec.pose_kind is None:
                continue
            r = self._bound[id(term)]
            r["pose_row"] = len(rows)
            option = term.yaw_symmetry if spec.option == "yaw_symmetry" else int(term.planar)
            # push_alignment's body is the object (the term's actor) and its target the robot
            rows.append((spec.pose_kind, r["body"], r.get("target", r["body"]), option))
            weights.append(term.weight)
            references.append(r.get("reference", wp.quat_identity()))
            scales.append(term.radius if spec.radius is not None else 0.0)
            offsets.append(term.offset)
            fixed_targets.append(r.get("target_pose", wp.transform_identity()))
        if not rows:
            return None
        return (wp.array(np.array(rows, dtype=np.int32), dtype=wp.vec4i), wp.array(np.array(weights, dtype=np.float32)),
                wp.array(np.array(references, dtype=np.float32).reshape(-1, 4), dtype=wp.quat),
                wp.array(np.array(scales, dtype=np.float32)),
                wp.array(np.array(offsets, dtype=np.float32).reshape(-1, 3), dtype=wp.vec3),
                wp.array(np.array(fixed_targets, dtype=np.float32).reshape(-1, 7), dtype=wp.transform))

    def weights(self, section: str = "objective") -> np.ndarray:
        """A host copy of the weights the kernels of ``section`` (``objective`` or ``terminal``) read, one per term
        (a pose term's from the pose terms' table, the others' from ``term_weights``)."""
        terms = self._section_terms(section)
        out = self.term_weights[section].numpy()[:len(terms)].copy()
        table = self._pose_tables[section]
        for i, term in enumerate(terms):
            row = self._bound[id(term)].get("pose_row")
            if row is not None:
                out[i] = table[1].numpy()[row]
        return out

    def set_weight(self, section: str, index: int, value: float) -> None:
        """Set the weight of term ``index`` of ``section`` (``objective`` or ``terminal``) on the device.

        Host-to-device copies into the arrays the kernels read: a captured graph uses the new weight at its next
        replay, without a recapture. Call it between iterations.

        Raises:
            ValueError: no such term, or ``value`` is not a finite float32 number.
        """
        terms = self._section_terms(section)
        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < len(terms):
            raise ValueError(f"{self.source}: field '{section}[{index}].weight': no such term "
                             f"({len(terms)} in {section})")
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) or not finite32(value):
            raise ValueError(f"{self.source}: field '{section}[{index}].weight': must be a finite number, "
                             f"got {value!r}")
        weights = self.term_weights[section].numpy().copy()
        weights[index] = value
        self.term_weights[section].assign(weights)
        r = self._bound[id(terms[index])]
        if "pose_row" in r:
            table = self._pose_tables[section][1]
            pose = table.numpy().copy()
            pose[r["pose_row"]] = value
            table.assign(pose)

    def _section_terms(self, section: str) -> tuple:
        if section not in ("objective", "terminal"):
            raise ValueError(f"{self.source}: unknown section {section!r} (objective or terminal)")
        return self.running_terms if section == "objective" else self.terminal_terms

    def _resolve(self, sim, term: TermConfig, where: str) -> dict:
        spec = TERMS[term.type]
        r = {}
        if term.actor is not None:
            r["body"] = sim.body_index(term.actor, f"{where}.actor")
        if term.target is not None:
            fixed = sim.fixed_pose(term.target)
            if fixed is not None and spec.fixed_target:  # its pose, constant, stands for a body
                r["target"], r["target_pose"] = -1, fixed
            elif fixed is not None:
                measuring = ", ".join(name for name, s in TERMS.items() if s.fixed_target)
                raise ConfigError(f"{sim.task.source}: field '{where}.target': actor {term.target!r} is fixed and "
                                  f"has no body; only {measuring} terms measure to a fixed actor")
            else:
                r["target"] = sim.body_index(term.target, f"{where}.target")
        if spec.needs_contacts:
            r["group"] = sim.contact_group(term.actors)
        if spec.resolve is not None:
            r.update(spec.resolve(sim, term, where))
        return r

    def _launch_section(self, sim, section, terms, controls, step, column, costs):
        table = self._pose_tables[section]
        if table is not None:
            wp.launch(k.cost_pose_terms, dim=sim.world_count,
                      inputs=[sim.state.body_q, sim.bodies_per_world, *table, self.goal_position, self.goal_yaw,
                              column, costs], device=sim.device)
        if self._needs_ik[section]:  # once for every joint term of the section
            from wmppi.kinematics import eval_ik

            s = sim.state
            eval_ik(sim.model, s, s.joint_q, s.joint_qd)
        for term in terms:
            launch = TERMS[term.type].launch
            if launch is not None:
                launch(self, sim, term, self._bound[id(term)], controls, step, column, costs)

    def running(self, sim, controls, step, costs):
        self._launch_section(sim, "objective", self.running_terms, controls, step, step, costs)

    def terminal(self, sim, costs):
        self._launch_section(sim, "terminal", self.terminal_terms, None, 0, 0, costs)


def _check_term(term: TermConfig, where: str) -> None:
    """Raise :class:`ConfigError` at the first field of ``term`` its type cannot use (``where`` names it)."""
    spec = TERMS.get(term.type)
    if spec is None:
        raise ConfigError(f"{where}.type': unknown term {term.type!r} (terms: {', '.join(TERMS)})")
    for field in spec.required:
        value = getattr(term, field)
        if value is None:
            raise ConfigError(f"{where}.{field}': required by a {term.type} term")
        if not value and field in _NEEDS:
            raise ConfigError(f"{where}.{field}': a {term.type} term needs {_NEEDS[field]}")
    if spec.radius == RADIUS_POSITIVE and not term.radius > 0.0:
        raise ConfigError(f"{where}.radius': a {term.type} term needs a radius > 0 [m], got {term.radius}")
    if spec.radius == RADIUS_FADE and not term.radius >= 0.0:
        raise ConfigError(f"{where}.radius': the {term.type} fade radius must be >= 0 [m] (0: no fade), "
                          f"got {term.radius}")
    if term.yaw_symmetry < 1:
        raise ConfigError(f"{where}.yaw_symmetry': must be >= 1, got {term.yaw_symmetry}")
    try:
        offset = np.asarray(term.offset, dtype=np.float64)
    except (TypeError, ValueError):
        offset = np.zeros(0)
    if offset.shape != (3,) or not np.all(np.isfinite(offset)):
        raise ConfigError(f"{where}.offset': must be 3 finite numbers [m], got {term.offset}")
    if any(term.offset) and not spec.offset:
        measuring = ", ".join(name for name, s in TERMS.items() if s.offset)
        raise ConfigError(f"{where}.offset': a {term.type} term does not measure from a point of its "
                          f"actor (offset applies to {measuring}), got {term.offset}")
