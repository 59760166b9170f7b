"""The planner: configuration, simulator, objective and MPPI composed."""

from __future__ import annotations

import copy
import warnings
from collections.abc import Sequence

import numpy as np
import warp as wp

from wmppi.config import finite32
from wmppi.mppi import MPPI, MPPIDiagnostics
from wmppi.objective import Objective
from wmppi.observation import checked_state, quaternion_slots
from wmppi.sim_rollout import task_rollout
from wmppi.simulator import WorldState
from wmppi.task import TaskConfig
from wmppi.traces import RolloutTraces, TraceFrame, default_trace_bodies

__all__ = ["Planner"]


class Planner:
    """Plans with K randomized Newton worlds as the dynamics model.

    One :meth:`compute_action` is one MPPI iteration - reset of the K worlds to the observed state,
    sampling, T steps with their substeps, costs, weights, beta, update, shift - replayed from one
    captured graph.

    Args:
        task: the task configuration.
        pose: the problem configuration (default: the task's).
        samples: K (default: the task's ``mppi.samples``).
        seed: seed of the noise and of the rollout worlds' randomization.
        device: the Warp device.
        randomize: randomize the rollout worlds as the actors' ``randomize`` sections say.
        objective: a custom objective (default: the task's weighted sum).
        capture: capture the iteration in a graph.
        trace_body: record the path of this body in every rollout (see :meth:`best_trace`).
        traces: keep N rollouts' traces for a viewer each iteration (see :meth:`trace_frame`; 0: none), of
            ``trace_bodies`` (default: :func:`~wmppi.traces.default_trace_bodies`, the object and the robot).
        trace_bodies: the bodies (actors or ``robot/link``) that ``traces`` follows.
        refine: gradient-refinement options overriding the task's ``refine`` section
            (:class:`~wmppi.refine_config.RefineConfig` fields, e.g. ``{"steps": 2}``); ``steps: 0`` is plain MPPI.
        mppi_overrides: further :class:`~wmppi.config.MPPIConfig` fields.
    """

    def __init__(self, task: TaskConfig, *, pose: str | None = None, samples: int | None = None, seed: int = 0,
                 device=None, randomize: bool = True, objective: Objective | None = None, capture: bool = True,
                 trace_body: str | None = None, traces: int = 0, trace_bodies: Sequence[str] | None = None,
                 refine: dict | None = None, **mppi_overrides):
        if not isinstance(traces, int) or isinstance(traces, bool) or traces < 0:
            raise ValueError(f"Planner: traces must be an integer >= 0, got {traces!r}")
        overrides = dict(mppi_overrides, seed=seed)
        if samples is not None:
            overrides["samples"] = samples
        self.task = task
        self._randomize = randomize
        self.config = task.mppi_config(**overrides)
        self.device = wp.get_device(device)
        # the refinement worlds minimise the same objective: a copy made before the planner's binds it
        refine_objective = copy.deepcopy(objective) if objective is not None else None
        self.rollout = task_rollout(task, self.config.samples, horizon=self.config.horizon, pose=pose,
                                    device=self.device, objective=objective,
                                    randomize_seed=seed if randomize else None, trace_body=trace_body,
                                    trace_bodies=(trace_bodies if trace_bodies is not None else
                                                  default_trace_bodies(task)) if traces else ())
        self.sim = self.rollout.sim
        self.objective = self.rollout.objective
        self.refine_config = task.refine_config(**(refine or {}))
        self.refiner = None
        if self.refine_config.steps > 0:
            from wmppi.refine import TapeRefiner

            self.refiner = TapeRefiner(task, self.refine_config, horizon=self.config.horizon, gamma=self.config.gamma,
                                       pose=pose, device=self.device, objective=refine_objective)
        self.mppi = MPPI(self.config, self.rollout, device=self.device, refiner=self.refiner)
        self.traces = None
        if traces:
            self.traces = RolloutTraces(self.mppi, self.rollout.traces, self.rollout.trace_bodies, count=traces)
        self._contacts_full = False
        # the rollouts' contact count, copied to pinned host memory after each iteration (no extra sync)
        self._contact_count = wp.zeros(1, dtype=int, device="cpu", pinned=self.device.is_cuda)
        self._quaternions = self._quaternion_slots()
        if capture:
            self.mppi.capture()

    def reset(self, *, seed: int) -> None:
        """Start a new episode at the planner's pose: the rollout worlds randomized afresh from ``seed`` (where the
        planner randomizes), MPPI restarted from a zero plan with ``seed``'s noise, and the graph recaptured.

        It then plans as a planner built with ``seed`` does, without building the worlds again (closed-loop
        episodes one after another: ``wmppi tune``'s trials). A goal moved by :meth:`set_goal` stays moved;
        :meth:`trace_frame` gives None until the first step.
        """
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
            raise ValueError(f"Planner.reset: seed must be an integer, got {seed!r}")
        if self._randomize:
            self.sim.randomize(int(seed))
        captured = self.mppi.captured
        self.mppi.release_graph()
        self.config = self.config.replace(seed=int(seed))
        self.mppi.reseed(int(seed))
        self.mppi.reset()
        self._contacts_full = False
        if self.traces is not None:
            self.traces.clear()  # the last episode's traces are not this one's
        if captured:
            self.mppi.capture()

    def _quaternion_slots(self) -> list[tuple[int, str]]:
        """Where one world's ``joint_q`` holds quaternions (free and ball joints of world 0)."""
        import newton

        m = self.sim.model
        first = np.flatnonzero(m.joint_world.numpy() == 0)
        return quaternion_slots(m.joint_type.numpy()[first], m.joint_q_start.numpy()[first],
                                [m.joint_label[j] for j in first],
                                free=int(newton.JointType.FREE), ball=int(newton.JointType.BALL))

    def set_goal(self, position, yaw: float = 0.0) -> None:
        """Move the goal (no recapture): position ``(x, y, z)`` [m], yaw [rad].

        Raises:
            ValueError: ``position`` is not 3 finite numbers or ``yaw`` is not a finite number.
        """
        try:
            p = np.asarray(position)
            ok = p.dtype.kind in "iuf" and p.shape == (3,)
        except (TypeError, ValueError):
            ok = False
        if not ok or not np.all(finite32(p)):
            raise ValueError(f"Planner.set_goal: position must be 3 finite numbers (x, y, z) [m], got {position!r}")
        if isinstance(yaw, (bool, str, bytes)) or not isinstance(yaw, (int, float, np.integer, np.floating)) \
                or not np.isfinite(yaw):
            raise ValueError(f"Planner.set_goal: yaw must be a finite number [rad], got {yaw!r}")
        position, yaw = tuple(float(v) for v in p), float(yaw)
        self.objective.set_goal(position, yaw)
        if self.refiner is not None:
            self.refiner.objective.set_goal(position, yaw)

    def refine_diagnostics(self):
        """What the gradient refinement did in the last iteration (None when it is off)."""
        return None if self.refiner is None else self.refiner.diagnostics()

    def compute_action(self, world_state: WorldState) -> np.ndarray:
        """One planning iteration from the observed state; returns ``u0*`` (``(nu,)``, within the limits).

        A quaternion of the state (a free object's or base's orientation, xyzw) of a length near 1 is normalised,
        with a ``RuntimeWarning`` when it is off by more than float32 rounding.

        Raises:
            ValueError: ``world_state`` is not a :class:`~wmppi.simulator.WorldState` (None, an array, a tuple, a
                dict), has the wrong size, holds anything but numbers, NaN or infinite values, or a quaternion
                that is zero or far from unit length; the message names the argument and the entry.
        """
        q, qd = checked_state(world_state, coords=self.sim.coords_per_world, dofs=self.sim.dofs_per_world,
                              quaternions=self._quaternions)
        world_state = WorldState(q, qd)
        self.sim.set_world_state(world_state)
        if self.refiner is not None:
            self.refiner.set_world_state(world_state)
        self.mppi.step()
        if self.traces is not None:
            self.traces.enqueue()  # lands with the command's sync
        if not self._contacts_full:
            wp.copy(self._contact_count, self.sim.contacts.rigid_contact_count)  # lands with the command's sync
        command = self.mppi.command_numpy()
        if not np.all(np.isfinite(command)):  # cannot happen by construction; never let a NaN out
            raise FloatingPointError(f"Planner: the command is not finite: {command}")
        self._check_contact_buffer()
        return command

    def _check_contact_buffer(self) -> None:
        """Warn once if the rollouts' contact buffer was full at the last step (rows beyond it are dropped)."""
        if self._contacts_full:
            return
        contacts = self.sim.contacts
        count = int(self._contact_count.numpy()[0])
        if count >= contacts.rigid_contact_max:
            self._contacts_full = True
            warnings.warn(f"Planner: the rollouts' contact buffer is full ({count} of {contacts.rigid_contact_max} "
                          f"rows): contacts are dropped; raise 'simulation.contacts_per_world' in {self.task.source}",
                          RuntimeWarning, stacklevel=2)

    def diagnostics(self) -> MPPIDiagnostics:
        """eta, beta, costs and flags of the last iteration."""
        return self.mppi.diagnostics()

    def trace_frame(self) -> TraceFrame | None:
        """The last iteration's traces (host copies made asynchronously; None when ``traces`` is 0)."""
        return None if self.traces is None else self.traces.read()

    def best_trace(self) -> np.ndarray | None:
        """``(T, 3)`` path of the traced body in the lowest-cost rollout of the last iteration [m]."""
        if self.rollout.trace is None:
            return None
        best = self.mppi.diagnostics().best_index
        return self.rollout.trace.numpy()[max(best, 0)].copy()
