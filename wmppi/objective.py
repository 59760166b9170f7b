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

import newton
import numpy as np
import warp as wp

from wmppi.config import ConfigError, finite32
from wmppi.kernels import costs as k
from wmppi.task import TaskConfig, TermConfig

__all__ = ["Objective", "WeightedSumObjective", "TERMS"]

# p_actor of body_distance, goal_distance, push_alignment and clearance: the point ``offset`` [m] of the actor's
# frame (default its origin)
TERMS = {
    "body_distance": "weight * |p_actor - p_target| [m] (actor or robot link 'robot/link')",
    "goal_distance": "weight * |p_actor - p_goal| [m]",
    "goal_yaw": "weight * |yaw_actor - yaw_goal| [rad], modulo the actor's symmetry; with radius > 0 [m] faded "
                "in towards the goal: times min(1, (radius / r)^2), r the x-y distance |p_actor - p_goal|",
    "push_alignment": "weight * (cos(theta) + 1), theta between object->robot (target) and object->goal; with "
                      "radius > 0 [m] faded out near the goal by min(1, (r / radius)^2), r the x-y distance "
                      "|p_actor - p_goal|",
    "roll_pitch": "weight * |(roll, pitch)| [rad] of a link relative to reference_rpy",
    "clearance": "weight * max(0, radius - |p_actor - p_target|) [m] (x-y with planar): keeps an actor (an "
                 "object, the robot) radius away from another, a fixed obstacle or a body, before the two touch",
    "yaw_alignment": "weight * |yaw_actor - yaw_target| [rad], modulo the target's symmetry (yaw_symmetry: 4 "
                     "turns a gripper square to a box's faces)",
    "contact": "weight * contact force [N] on the named actors: the solver's contact forces where it reports them "
               "(XPBD, MuJoCo), plus contact_ke * penetration beyond margin (every solver)",
    "control_effort": "weight * |u_t|^2",
    "joint_limits": "weight * squared violation [rad^2 or m^2] of the robot's joint limits, the revolute ones "
                    "shrunk by margin [rad]",
    "grasp_closure": "weight * ((1 - s) * max_j c_j^2 - s * max(0, min_j c_j)), c_j the closure of the named "
                     "joints (0 at their initial opening, 1 at the lower limit), s = exp(-(|p_actor - p_target| / "
                     "radius)^2): "
                     "away from the target the gripper is held at its opening, near it closing pays once every "
                     "finger closes",
}


_POSE_KINDS = {"body_distance": k.BODY_DISTANCE, "goal_distance": k.GOAL_DISTANCE, "goal_yaw": k.GOAL_YAW,
               "push_alignment": k.PUSH_ALIGNMENT, "roll_pitch": k.ROLL_PITCH,
               "yaw_alignment": k.YAW_ALIGNMENT, "clearance": k.CLEARANCE}
_JOINT_TERMS = ("joint_limits", "grasp_closure")  # terms that read joint_q
_FIXED_TARGET_TERMS = ("body_distance", "clearance", "yaw_alignment")  # may name a fixed actor as their target
_SCALED_POSE_TERMS = ("push_alignment", "clearance", "goal_yaw")  # pose terms that read their radius
_OFFSET_TERMS = ("body_distance", "goal_distance", "push_alignment", "clearance")  # measure from the actor's offset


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
                where = f"{source}: field '{section}[{i}]"
                if term.type not in TERMS:
                    raise ConfigError(f"{where}.type': unknown term {term.type!r} (terms: {', '.join(TERMS)})")
                needs = {"body_distance": ("actor", "target"), "goal_distance": ("actor",), "goal_yaw": ("actor",),
                         "push_alignment": ("actor", "target"), "roll_pitch": ("actor",),
                         "grasp_closure": ("actor", "target"), "yaw_alignment": ("actor", "target"),
                         "clearance": ("actor", "target")}.get(term.type, ())
                for field in needs:
                    if getattr(term, field) is None:
                        raise ConfigError(f"{where}.{field}': required by a {term.type} term")
                if term.type == "contact" and not term.actors:
                    raise ConfigError(f"{where}.actors': a contact term needs the actors to penalise")
                if term.type == "grasp_closure" and not term.joints:
                    raise ConfigError(f"{where}.joints': a grasp_closure term needs the gripper's joints")
                if term.type in ("grasp_closure", "clearance") and not term.radius > 0.0:
                    raise ConfigError(f"{where}.radius': a {term.type} term needs a radius > 0 [m], "
                                      f"got {term.radius}")
                if term.type in ("goal_yaw", "push_alignment") and not term.radius >= 0.0:
                    raise ConfigError(f"{where}.radius': the {term.type} fade radius must be >= 0 [m] "
                                      f"(0: no fade), got {term.radius}")
                if term.yaw_symmetry < 1:
                    raise ConfigError(f"{where}.yaw_symmetry': must be >= 1, got {term.yaw_symmetry}")
                try:
                    offset = np.asarray(term.offset, dtype=np.float64)
                except (TypeError, ValueError):
                    offset = np.zeros(0)
                if offset.shape != (3,) or not np.all(np.isfinite(offset)):
                    raise ConfigError(f"{where}.offset': must be 3 finite numbers [m], got {term.offset}")
                if any(term.offset) and term.type not in _OFFSET_TERMS:
                    raise ConfigError(f"{where}.offset': a {term.type} term does not measure from a point of its "
                                      f"actor (offset applies to {', '.join(_OFFSET_TERMS)}), got {term.offset}")

    @classmethod
    def from_task(cls, task: TaskConfig) -> WeightedSumObjective:
        """The objective a task file declares."""
        return cls(task.objective, task.terminal, source=task.source)

    def bind(self, sim) -> None:
        super().bind(sim)
        self._bound = {}
        self._pose_tables = {}
        with wp.ScopedDevice(sim.device):
            self.control_scale = wp.ones(len(sim.task.robot.controls), dtype=float)
            for section, terms in (("objective", self.running_terms), ("terminal", self.terminal_terms)):
                for i, term in enumerate(terms):
                    self._bound[id(term)] = self._resolve(sim, term, f"{section}[{i}]")
                self._pose_tables[section] = self._pose_table(terms)
        # the maximal-coordinate solvers leave joint_q stale: sections with a joint term recover it first
        self._needs_ik = {section: sim.maximal_coordinates and any(t.type in _JOINT_TERMS for t in terms)
                          for section, terms in (("objective", self.running_terms), ("terminal", self.terminal_terms))}

    def _pose_table(self, terms):
        """The pose terms of a section as the (terms, weights, references, scales, offsets, fixed targets) arrays
        of ``cost_pose_terms``."""
        rows, weights, references, scales, offsets, fixed_targets = [], [], [], [], [], []
        for term in terms:
            kind = _POSE_KINDS.get(term.type)
            if kind is None:
                continue
            r = self._bound[id(term)]
            option = term.yaw_symmetry if term.type in ("goal_yaw", "yaw_alignment") else int(term.planar)
            # push_alignment's body is the object (the term's actor) and its target the robot
            rows.append((kind, r["body"], r.get("target", r["body"]), option))
            weights.append(term.weight)
            references.append(r.get("reference", wp.quat_identity()))
            scales.append(term.radius if term.type in _SCALED_POSE_TERMS else 0.0)
            offsets.append(term.offset)
            fixed_targets.append(r.get("target_pose", wp.transform_identity()))
        if not rows:
            return None
        return (wp.array(np.array(rows, dtype=np.int32), dtype=wp.vec4i), wp.array(np.array(weights, dtype=np.float32)),
                wp.array(np.array(references, dtype=np.float32).reshape(-1, 4), dtype=wp.quat),
                wp.array(np.array(scales, dtype=np.float32)),
                wp.array(np.array(offsets, dtype=np.float32).reshape(-1, 3), dtype=wp.vec3),
                wp.array(np.array(fixed_targets, dtype=np.float32).reshape(-1, 7), dtype=wp.transform))

    def _resolve(self, sim, term: TermConfig, where: str) -> dict:
        r = {}
        if term.actor is not None:
            r["body"] = sim.body_index(term.actor, f"{where}.actor")
        if term.target is not None:
            fixed = sim.fixed_pose(term.target)
            if fixed is not None and term.type in _FIXED_TARGET_TERMS:  # its pose, constant, stands for a body
                r["target"], r["target_pose"] = -1, fixed
            elif fixed is not None:
                raise ConfigError(f"{sim.task.source}: field '{where}.target': actor {term.target!r} is fixed and "
                                  f"has no body; only {', '.join(_FIXED_TARGET_TERMS)} terms measure to a fixed actor")
            else:
                r["target"] = sim.body_index(term.target, f"{where}.target")
        if term.type == "contact":
            r["group"] = sim.contact_group(term.actors)
        if term.type == "roll_pitch":
            roll, pitch, yaw = term.reference_rpy
            r["reference"] = wp.quat_rpy(roll, pitch, yaw)
        if term.type == "joint_limits":
            m = sim.model
            n = sim.dofs_per_world
            lower = m.joint_limit_lower.numpy()[:n]
            upper = m.joint_limit_upper.numpy()[:n]
            types = m.joint_type.numpy()[: m.joint_count // sim.world_count]
            q_start = m.joint_q_start.numpy()
            qd_start = m.joint_qd_start.numpy()
            coords, lo, hi = [], [], []
            # the margin is an angle: revolute limits are shrunk by it on the host, prismatic ones (fingers a
            # few cm long) are kept as they are
            for j, jt in enumerate(types):
                if jt in (int(newton.JointType.REVOLUTE), int(newton.JointType.PRISMATIC)):
                    m_j = term.margin if jt == int(newton.JointType.REVOLUTE) else 0.0
                    coords.append(q_start[j])
                    lo.append(lower[qd_start[j]] + m_j)
                    hi.append(upper[qd_start[j]] - m_j)
            r["coords"] = wp.array(np.array(coords, dtype=np.int32))
            r["lower"] = wp.array(np.array(lo, dtype=np.float32))
            r["upper"] = wp.array(np.array(hi, dtype=np.float32))
        if term.type == "grasp_closure":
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
            r["coords"] = wp.array(np.array(coords, dtype=np.int32))
            r["lower"] = wp.array(np.array(lo, dtype=np.float32))
            r["opening"] = wp.array(np.array(opening, dtype=np.float32))
        return r

    def _launch(self, sim, term, controls, step, column, costs):
        r = self._bound[id(term)]
        K, s = sim.world_count, sim.state
        d = sim.device
        t = term.type
        if t == "contact":
            sim.launch_contact_cost(r["group"], costs, column, weight=term.weight, margin=term.margin,
                                    stiffness=sim.task.simulation.contact_ke, forces=sim.has_contact_forces)
        elif t == "control_effort":
            if controls is not None:
                wp.launch(k.cost_control_effort, dim=K, inputs=[controls, step, self.control_scale, term.weight,
                                                                column, costs], device=d)
        elif t == "joint_limits":
            wp.launch(k.cost_joint_limits, dim=K, inputs=[s.joint_q, sim.coords_per_world, r["coords"], r["lower"],
                                                          r["upper"], term.weight, column, costs],
                      device=d)
        elif t == "grasp_closure":
            wp.launch(k.cost_grasp_closure, dim=K,
                      inputs=[s.body_q, sim.bodies_per_world, r["body"], r["target"], s.joint_q, sim.coords_per_world,
                              r["coords"], r["lower"], r["opening"], term.radius, term.weight, column, costs],
                      device=d)

    def _launch_section(self, sim, section, terms, controls, step, column, costs):
        table = self._pose_tables[section]
        if table is not None:
            wp.launch(k.cost_pose_terms, dim=sim.world_count,
                      inputs=[sim.state.body_q, sim.bodies_per_world, *table, self.goal_position, self.goal_yaw,
                              column, costs], device=sim.device)
        if self._needs_ik[section]:  # once for every joint term of the section
            s = sim.state
            newton.eval_ik(sim.model, s, s.joint_q, s.joint_qd)
        for term in terms:
            if term.type not in _POSE_KINDS:
                self._launch(sim, term, controls, step, column, costs)

    def running(self, sim, controls, step, costs):
        self._launch_section(sim, "objective", self.running_terms, controls, step, step, costs)

    def terminal(self, sim, costs):
        self._launch_section(sim, "terminal", self.terminal_terms, None, 0, 0, costs)
