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

TERMS = {
    "body_distance": "weight * |p_actor - p_target| [m] (actor or robot link 'robot/link')",
    "goal_distance": "weight * |p_actor - p_goal| [m]",
    "goal_yaw": "weight * |yaw_actor - yaw_goal| [rad], modulo the actor's symmetry",
    "push_alignment": "weight * (cos(theta) + 1), theta between object->robot (target) and object->goal",
    "roll_pitch": "weight * |(roll, pitch)| [rad] of a link relative to reference_rpy",
    "contact": "weight * contact force [N] on the named actors: the solver's contact forces where it reports them "
               "(XPBD, MuJoCo), plus contact_ke * penetration beyond margin (every solver)",
    "control_effort": "weight * |u_t|^2",
    "joint_limits": "weight * squared violation [rad^2 or m^2] of the robot's joint limits, the revolute ones "
                    "shrunk by margin [rad]",
    "grasp_closure": "weight * ((1 - s) * max_j c_j^2 - s * min_j c_j), c_j the closure of the named joints (0 at "
                     "their initial opening, 1 at the lower limit), s = exp(-(|p_actor - p_target| / radius)^2): "
                     "away from the target the gripper is held at its opening, near it closing pays once every "
                     "finger closes",
}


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
                         "grasp_closure": ("actor", "target")}.get(term.type, ())
                for field in needs:
                    if getattr(term, field) is None:
                        raise ConfigError(f"{where}.{field}': required by a {term.type} term")
                if term.type == "contact" and not term.actors:
                    raise ConfigError(f"{where}.actors': a contact term needs the actors to penalise")
                if term.type == "grasp_closure" and (not term.joints or not term.radius > 0.0):
                    raise ConfigError(f"{where}.joints': a grasp_closure term needs the gripper's joints and a "
                                      f"radius > 0")
                if term.yaw_symmetry < 1:
                    raise ConfigError(f"{where}.yaw_symmetry': must be >= 1, got {term.yaw_symmetry}")

    @classmethod
    def from_task(cls, task: TaskConfig) -> WeightedSumObjective:
        """The objective a task file declares."""
        return cls(task.objective, task.terminal, source=task.source)

    def bind(self, sim) -> None:
        super().bind(sim)
        self._bound = {}
        with wp.ScopedDevice(sim.device):
            # a row per contact term, and per step when the rollout is recorded on a tape (a recorded row must
            # not be reused: its gradient would collect every use)
            contact_terms = [t for t in self.running_terms + self.terminal_terms if t.type == "contact"]
            self._contact_slot = {id(t): i for i, t in enumerate(contact_terms)}
            self._steps_per_term = sim.recording_horizon + 1
            self.contact_measure = wp.zeros((max(1, len(contact_terms)) * self._steps_per_term, sim.world_count),
                                            dtype=float, requires_grad=sim.recording)
            self.control_scale = wp.ones(len(sim.task.robot.controls), dtype=float)
            for section, terms in (("objective", self.running_terms), ("terminal", self.terminal_terms)):
                for i, term in enumerate(terms):
                    self._bound[id(term)] = self._resolve(sim, term, f"{section}[{i}]")

    def _resolve(self, sim, term: TermConfig, where: str) -> dict:
        r = {}
        if term.actor is not None:
            r["body"] = sim.body_index(term.actor, f"{where}.actor")
        if term.target is not None:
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
            for k, name in enumerate(term.joints):
                j = sim.joint_index(name, f"{where}.joints[{k}]")
                coords.append(q_start[j])
                lo.append(lower[qd_start[j]])
                opening.append(sim.initial_state.joint_q[q_start[j]])  # the opening is the initial one
                if not opening[-1] > lo[-1]:
                    raise ConfigError(f"{sim.task.source}: field '{where}.joints[{k}]': joint {name!r} starts closed "
                                      f"(at its lower limit); grasp_closure measures closure from the initial opening")
            r["coords"] = wp.array(np.array(coords, dtype=np.int32))
            r["lower"] = wp.array(np.array(lo, dtype=np.float32))
            r["opening"] = wp.array(np.array(opening, dtype=np.float32))
        return r

    def _launch(self, sim, term, controls, step, column, costs):
        r = self._bound[id(term)]
        K, nb, s = sim.world_count, sim.bodies_per_world, sim.state
        d = sim.device
        t = term.type
        if t == "body_distance":
            wp.launch(k.cost_body_distance, dim=K, inputs=[s.body_q, nb, r["body"], r["target"], int(term.planar),
                                                           term.weight, column, costs], device=d)
        elif t == "goal_distance":
            wp.launch(k.cost_goal_distance, dim=K, inputs=[s.body_q, nb, r["body"], self.goal_position,
                                                           int(term.planar), term.weight, column, costs], device=d)
        elif t == "goal_yaw":
            wp.launch(k.cost_goal_yaw, dim=K, inputs=[s.body_q, nb, r["body"], self.goal_yaw, term.yaw_symmetry,
                                                      term.weight, column, costs], device=d)
        elif t == "push_alignment":
            wp.launch(k.cost_push_alignment, dim=K, inputs=[s.body_q, nb, r["target"], r["body"], self.goal_position,
                                                            term.weight, column, costs], device=d)
        elif t == "roll_pitch":
            wp.launch(k.cost_roll_pitch, dim=K, inputs=[s.body_q, nb, r["body"], r["reference"], term.weight, column,
                                                        costs], device=d)
        elif t == "contact":
            within = min(step if controls is not None else sim.recording_horizon, self._steps_per_term - 1)
            row = self.contact_measure[self._contact_slot[id(term)] * self._steps_per_term + within]
            row.zero_()
            sim.launch_contact_measure(r["group"], row, margin=term.margin, stiffness=sim.task.simulation.contact_ke)
            if sim.has_contact_forces:
                sim.launch_contact_force(r["group"], row)
            wp.launch(k.cost_contact, dim=K, inputs=[row, term.weight, column, costs], device=d)
        elif t == "control_effort":
            if controls is not None:
                wp.launch(k.cost_control_effort, dim=K, inputs=[controls, step, self.control_scale, term.weight,
                                                                column, costs], device=d)
        elif t == "joint_limits":
            if sim.maximal_coordinates:  # these solvers leave joint_q stale: recover it from the bodies
                newton.eval_ik(sim.model, s, s.joint_q, s.joint_qd)
            wp.launch(k.cost_joint_limits, dim=K, inputs=[s.joint_q, sim.coords_per_world, r["coords"], r["lower"],
                                                          r["upper"], 0.0, term.weight, column, costs],
                      device=d)
        elif t == "grasp_closure":
            if sim.maximal_coordinates:
                newton.eval_ik(sim.model, s, s.joint_q, s.joint_qd)
            wp.launch(k.cost_grasp_closure, dim=K, inputs=[s.body_q, nb, r["body"], r["target"], s.joint_q,
                                                           sim.coords_per_world, r["coords"], r["lower"], r["opening"],
                                                           term.radius, term.weight, column, costs], device=d)

    def running(self, sim, controls, step, costs):
        for term in self.running_terms:
            self._launch(sim, term, controls, step, step, costs)

    def terminal(self, sim, costs):
        for term in self.terminal_terms:
            self._launch(sim, term, None, 0, 0, costs)
