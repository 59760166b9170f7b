"""The rollout seam filled by Newton: K worlds reset to the observed state roll the K samples out."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import warp as wp

from wmppi.kernels import traces as trace_kernels
from wmppi.objective import Objective, WeightedSumObjective
from wmppi.simulator import Simulator
from wmppi.task import TaskConfig

__all__ = ["SimulatorRollout", "task_rollout"]


class SimulatorRollout:
    """Implements :class:`wmppi.rollout.Rollout` with a :class:`~wmppi.simulator.Simulator` and an objective.

    One rollout: reset every world to the observed state, then for each of the T steps write the step's
    sampled controls, advance one control period and add the objective's running cost; then the terminal
    cost. Only device work, so the planner captures it with the rest of the iteration.

    Args:
        sim: the K worlds (K equals the number of samples).
        objective: the cost, bound to ``sim`` here.
        trace_body: a body (actor or ``robot/link``) whose position is recorded per sample and step.
        trace_bodies: bodies recorded the same way (after ``trace_body`` if both are given).

    Attributes:
        traces: ``(B, K, T)`` positions [m] of the B traced bodies after each step of each rollout (None: none).
        trace: ``traces[0]``, ``(K, T)``.
        trace_bodies: the traced bodies' names.
    """

    def __init__(self, sim: Simulator, objective: Objective, *, trace_body: str | None = None,
                 trace_bodies: Sequence[str] = (), horizon: int):
        self.sim = sim
        self.objective = objective
        objective.bind(sim)
        names = ([trace_body] if trace_body is not None else []) + [b for b in trace_bodies if b != trace_body]
        self.trace_bodies = tuple(names)
        self.traces = self.trace = None
        if names:
            field = "trace_body" if trace_body is not None else "trace_bodies"
            index = [sim.body_index(name, field) for name in names]
            self._trace_index = wp.array(np.array(index, dtype=np.int32), device=sim.device)
            self.traces = wp.zeros((len(names), sim.world_count, horizon), dtype=wp.vec3, device=sim.device)
            self.trace = self.traces[0]

    def rollout(self, controls, step_costs, terminal_costs) -> None:
        sim = self.sim
        if controls.shape[0] != sim.world_count:
            raise ValueError(f"SimulatorRollout: {controls.shape[0]} samples for {sim.world_count} worlds")
        sim.reset()
        step_costs.zero_()
        terminal_costs.zero_()
        for t in range(controls.shape[1]):
            sim.apply_controls(controls, t)
            sim.launch_steps(t)
            self.objective.running(sim, controls, t, step_costs)
            if self.traces is not None:
                wp.launch(trace_kernels.record_positions, dim=self.traces.shape[:2],
                          inputs=[sim.state.body_q, sim.bodies_per_world, self._trace_index, t, self.traces],
                          device=sim.device)
        self.objective.terminal(sim, terminal_costs.reshape((sim.world_count, 1)))


def task_rollout(task: TaskConfig, world_count: int, *, horizon: int, pose: str | None = None, device=None,
                 objective: Objective | None = None, randomize_seed: int | None = None,
                 trace_body: str | None = None, trace_bodies: Sequence[str] = ()) -> SimulatorRollout:
    """The rollout of a task: ``world_count`` worlds, randomized with ``randomize_seed`` (None: not randomized),
    and the task's weighted-sum objective unless ``objective`` is given."""
    sim = Simulator(task, world_count, pose=pose, device=device)
    if randomize_seed is not None:
        sim.randomize(randomize_seed)
    objective = objective if objective is not None else WeightedSumObjective.from_task(task)
    return SimulatorRollout(sim, objective, trace_body=trace_body, trace_bodies=trace_bodies, horizon=horizon)
