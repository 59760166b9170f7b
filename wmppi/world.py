"""Worlds: what the planner controls, behind a small protocol; the default is a Newton simulation."""

from __future__ import annotations

import dataclasses
import time
from typing import Protocol, runtime_checkable

import numpy as np
import warp as wp

from wmppi.simulator import Simulator, WorldState
from wmppi.task import TaskConfig

__all__ = ["World", "SimulatedWorld"]


@runtime_checkable
class World(Protocol):
    """The plant: a simulated, randomized or real robot and its surroundings."""

    time: float
    """Simulated (or real) time since the start [s]."""

    def observe(self) -> WorldState:
        """The current state."""
        ...

    def apply(self, command: np.ndarray) -> None:
        """Hold ``command`` (the robot's control vector) for the next control period."""
        ...

    def advance(self) -> None:
        """Advance one control period."""
        ...


class SimulatedWorld:
    """A one-world Newton simulation of the task's actors, randomized as the paper's experiments.

    Mass, friction and size are drawn once per episode from the actors' ``randomize`` sections (30% uniform
    noise on mass and friction, Gaussian size noise), independently of the planner's rollout worlds, so the
    model never equals the world.

    Args:
        task: the task.
        pose: the problem configuration.
        seed: seed of the randomization.
        device: the Warp device.
        randomize: randomize (default: the task's ``world_randomization``).
        capture: replay each control period from a captured graph.
        model_physics: step with the rollouts' settings (``collide``, ``contacts_per_world``, ``rollout_substeps``,
            ``xpbd.jacobi``, ``xpbd.rollout_iterations``) instead of the plant's: what the planner's model predicts
            (``benchmarks/pick_physics.py --order jacobi``).
    """

    def __init__(self, task: TaskConfig, *, pose: str | None = None, seed: int = 0, device=None,
                 randomize: bool | None = None, capture: bool = True, model_physics: bool = False):
        self.task = task
        # the plant: contacts every substep in Newton's own buffer, Newton's solver order; collide,
        # contacts_per_world, xpbd.jacobi and the rollout_* counts trade accuracy for speed, which only the rollouts
        # (the model) may do
        sim = task.simulation
        plant = sim if model_physics else dataclasses.replace(
            sim, collide="substep", contacts_per_world=None, rollout_substeps=None,
            xpbd=None if sim.xpbd is None else dataclasses.replace(sim.xpbd, jacobi=False, rollout_iterations=None))
        self.sim = Simulator(dataclasses.replace(task, simulation=plant), 1, pose=pose, device=device)
        randomize = task.world_randomization if randomize is None else randomize
        self._randomize = randomize
        self._draw(seed)
        self.sim.reset()
        nu = len(task.robot.controls)
        self.controls = wp.zeros((1, 1, nu), dtype=float, device=self.sim.device)
        self.lower = np.array([c.lower for c in task.robot.controls])
        self.upper = np.array([c.upper for c in task.robot.controls])
        self.time = 0.0
        self.wall = 0.0
        self.forbidden = None
        if task.success.forbidden_contacts:
            self.forbidden_group = self.sim.contact_group(task.success.forbidden_contacts)
            self.forbidden = wp.zeros(1, dtype=float, device=self.sim.device)
        self._graph = None
        if capture:
            self._step()  # load modules
            self.sim.reset()
            if self.forbidden is not None:
                self.forbidden.zero_()
            with wp.ScopedCapture(device=self.sim.device) as cap:
                self._step()
            self._graph = cap.graph

    def reset(self, *, seed: int) -> None:
        """A new episode: the world randomized afresh from ``seed`` (where it randomizes), back at the pose's
        initial state, controls zero, no forbidden contact, time 0; as a world built with ``seed`` starts."""
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
            raise ValueError(f"SimulatedWorld.reset: seed must be an integer, got {seed!r}")
        self._draw(int(seed))
        self.sim.reset()
        self.controls.zero_()
        if self.forbidden is not None:
            self.forbidden.zero_()
        self.time = 0.0
        self.wall = 0.0

    def _draw(self, seed: int) -> None:
        """Draw the world's mass, friction and size from ``seed``, apart from the planner's rollout worlds."""
        self.randomization = self.sim.randomize(10_000 + seed, enabled=self._randomize)

    def _step(self):
        self.sim.apply_controls(self.controls, 0)
        self.sim.launch_steps()
        if self.forbidden is not None:
            # 1 mm: closer than this to a forbidden actor counts as touching it
            self.sim.launch_contact_measure(self.forbidden_group, self.forbidden, margin=1.0e-3)

    def observe(self) -> WorldState:
        return self.sim.world_state(0)

    def apply(self, command) -> None:
        command = np.asarray(command, dtype=np.float64).reshape(-1)
        if command.shape != self.lower.shape or not np.all(np.isfinite(command)):
            raise ValueError(f"SimulatedWorld.apply: need {self.lower.shape[0]} finite commands, got {command}")
        self.controls.assign(np.clip(command, self.lower, self.upper).reshape(1, 1, -1).astype(np.float32))

    def advance(self) -> None:
        t0 = time.perf_counter()
        if self._graph is not None:
            wp.capture_launch(self._graph)
        else:
            self._step()
        wp.synchronize_device(self.sim.device)
        self.wall += time.perf_counter() - t0
        self.time += self.task.simulation.dt

    @property
    def real_time_factor(self) -> float:
        """Simulated time over the wall time spent simulating the world (planning excluded)."""
        return self.time / self.wall if self.wall > 0 else float("inf")

    @property
    def touched_forbidden(self) -> bool:
        """Whether the robot or the object has touched a forbidden actor (an obstacle) so far."""
        return self.forbidden is not None and float(self.forbidden.numpy()[0]) > 0.0

    def pose_of(self, actor: str) -> np.ndarray:
        """``(7,)`` pose of an actor's body: position [m] and quaternion xyzw."""
        return self.sim.body_poses(actor)[0]
