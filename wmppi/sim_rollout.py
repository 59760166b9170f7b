"""The rollout seam filled by Newton: K worlds reset to the observed state roll the K samples out."""

from __future__ import annotations

import warp as wp

from wmppi.kernels import world_state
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
    """

    def __init__(self, sim: Simulator, objective: Objective, *, trace_body: str | None = None, horizon: int):
        self.sim = sim
        self.objective = objective
        objective.bind(sim)
        self.trace = None
        if trace_body is not None:
            self._trace_index = sim.body_index(trace_body)
            self.trace = wp.zeros((sim.world_count, horizon), dtype=wp.vec3, device=sim.device)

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
            if self.trace is not None:
                wp.launch(world_state.record_position, dim=sim.world_count,
                          inputs=[sim.state.body_q, sim.bodies_per_world, self._trace_index, t, self.trace],
                          device=sim.device)
        self.objective.terminal(sim, terminal_costs.reshape((sim.world_count, 1)))


def task_rollout(task: TaskConfig, world_count: int, *, horizon: int, pose: str | None = None, device=None,
                 objective: Objective | None = None, randomize_seed: int | None = None,
                 trace_body: str | None = None) -> SimulatorRollout:
    """The rollout of a task: ``world_count`` worlds, randomized with ``randomize_seed`` (None: not randomized),
    and the task's weighted-sum objective unless ``objective`` is given."""
    sim = Simulator(task, world_count, pose=pose, device=device)
    if randomize_seed is not None:
        sim.randomize(randomize_seed)
    objective = objective if objective is not None else WeightedSumObjective.from_task(task)
    return SimulatorRollout(sim, objective, trace_body=trace_body, horizon=horizon)
