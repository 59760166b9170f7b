"""Gradient-refined MPPI: after the weighted update, gradient steps on U* through a differentiable Newton solver.

Each refinement step rolls the plan(s) out from the observed state on a ``wp.Tape`` (Featherstone or
SemiImplicit, every substep with its own state, contacts and control), with the task's own cost-term
kernels, takes the gradient of the discounted cost with respect to the controls, steps against it
(clipped, with an optional backtracking line search), clamps to the limits, and keeps the new plan only
where its cost went down: refinement never makes a plan worse. With ``steps = 0`` nothing is built and
MPPI is unchanged, bit for bit.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import warp as wp

from wmppi.config import ConfigError
from wmppi.kernels import refine as rk
from wmppi.objective import WeightedSumObjective
from wmppi.refine_config import RefineConfig
from wmppi.simulator import Simulator
from wmppi.task import TaskConfig

__all__ = ["TapeRefiner", "RefineDiagnostics"]


@dataclasses.dataclass(frozen=True)
class RefineDiagnostics:
    """What the refinement of the last iteration did.

    Attributes:
        cost_before: the refinement model's discounted cost of U* before refinement.
        cost_after: of the plan kept.
        accepted_steps: gradient steps accepted (over all plans).
        steps: gradient steps tried per plan.
    """

    cost_before: float
    cost_after: float
    accepted_steps: int
    steps: int


class TapeRefiner:
    """Refines MPPI's U* in place with tape gradients (plugs into :class:`wmppi.mppi.MPPI` as ``refiner``).

    Args:
        task: the task (its objective and actors); the refinement worlds use ``config.solver``.
        config: the options.
        horizon: T.
        gamma: the discount of the running cost.
        pose: the problem configuration.
        device: the Warp device.
        objective: an unbound objective for the refinement worlds (default: the task's weighted sum); it must
            be the one MPPI minimises (the planner passes a copy of its own).
    """

    def __init__(self, task: TaskConfig, config: RefineConfig, *, horizon: int, gamma: float = 1.0,
                 pose: str | None = None, device=None, objective=None):
        if config.steps < 1:
            raise ConfigError("TapeRefiner: refine.steps must be >= 1 (0 means: build no refiner)")
        self.config = config
        self.gamma = float(gamma)
        self.horizon = horizon
        plans = 1 if config.plans == "mean" else config.best_count
        # a differentiable solver: none of the XPBD-only fields; a tape records the steps of its own substeps
        sim_config = dataclasses.replace(task.simulation.with_solver(config.solver, config.solver_options),
                                         substeps=config.substeps or task.simulation.substeps,
                                         armature=task.simulation.armature if config.armature is None
                                         else config.armature, rollout_substeps=None)
        self.task = dataclasses.replace(task, simulation=sim_config)
        self.sim = Simulator(self.task, plans, pose=pose, device=device, requires_grad=True)
        self.sim.enable_recording(horizon)
        self.objective = objective if objective is not None else WeightedSumObjective.from_task(self.task)
        self.objective.bind(self.sim)
        nu = len(task.robot.controls)
        with wp.ScopedDevice(self.sim.device):
            self.plans = wp.zeros((plans, horizon, nu), dtype=float, requires_grad=True)
            self.trial = wp.zeros((plans, horizon, nu), dtype=float)
            self.origin = wp.zeros((plans, horizon, nu), dtype=float)
            self.step_costs = wp.zeros((plans, horizon), dtype=float, requires_grad=True)
            self.terminal = wp.zeros((plans, 1), dtype=float, requires_grad=True)
            self.total = wp.zeros(plans, dtype=float, requires_grad=True)
            self.cost = wp.zeros(plans, dtype=float)
            self.cost_start = wp.zeros(1, dtype=float)
            self.norms = wp.zeros(plans, dtype=float)
            self.best = wp.zeros(plans, dtype=int)
            self.accepted = wp.zeros(1, dtype=int)
            self.accepted_flags = wp.zeros(plans, dtype=int)
            self.seed_gradient = wp.ones(plans, dtype=float)  # d(sum of costs)/d(cost of each plan)
        self.tape = wp.Tape()

    @property
    def device(self):
        return self.sim.device

    def set_world_state(self, state) -> None:
        """The observed state the refinement rolls out from (copied to the device)."""
        self.sim.set_world_state(state)

    # --------------------------------------------------------------------------------------------
    def _forward(self, controls) -> None:
        """Roll ``controls`` out and write the discounted cost of each plan into ``self.total``."""
        sim = self.sim
        self.step_costs.zero_()
        self.terminal.zero_()
        self.total.zero_()
        sim.reset()
        for t in range(self.horizon):
            sim.apply_controls(controls, t)
            sim.launch_steps(t)
            self.objective.running(sim, controls, t, self.step_costs)
        self.objective.terminal(sim, self.terminal)
        wp.launch(rk.discounted_total, dim=(self.total.shape[0], self.horizon),
                  inputs=[self.step_costs, self.terminal, self.gamma, self.total], device=self.device)

    def plan_cost(self, plan: np.ndarray) -> float:
        """The refinement model's discounted cost of a ``(T, nu)`` plan from the observed state (synchronises)."""
        controls = np.broadcast_to(np.asarray(plan, dtype=np.float32), self.plans.shape).copy()
        trial = wp.array(controls, dtype=float, device=self.device)
        self._forward(trial)
        return float(self.total.numpy()[0])

    def gradient(self, plan: np.ndarray) -> tuple[float, np.ndarray]:
        """``(cost, d cost / d plan)`` of a ``(T, nu)`` plan, from the tape (synchronises)."""
        self.plans.assign(np.broadcast_to(np.asarray(plan, dtype=np.float32), self.plans.shape).copy())
        self.tape.reset()
        with self.tape:
            self._forward(self.plans)
        self.tape.backward(grads={self.total: self.seed_gradient})
        return float(self.total.numpy()[0]), self.plans.grad.numpy()[0].copy()

    def refine(self, mppi) -> None:
        """Refine ``mppi.plan_star`` in place (device work only; called inside MPPI's iteration)."""
        c = self.config
        d = self.device
        M, T, nu = self.plans.shape
        if M > 1:
            wp.launch(rk.select_best, dim=1, inputs=[mppi.costs, self.best], device=d)
        wp.launch(rk.load_plans, dim=(M, T, nu), inputs=[mppi.plan_star, mppi.controls, self.best, self.plans],
                  device=d)
        self.accepted.zero_()
        for step in range(c.steps):
            self.tape.reset()
            self.plans.grad.zero_()
            with self.tape:
                self._forward(self.plans)
            self.tape.backward(grads={self.total: self.seed_gradient})
            wp.copy(self.cost, self.total)
            if step == 0:
                wp.copy(self.cost_start, self.total, count=1)
            wp.launch(rk.gradient_norms, dim=M, inputs=[self.plans.grad, self.norms], device=d)
            wp.copy(self.origin, self.plans)
            # backtracking: steps of 1, 1/2, 1/4, ... from the same plan; the best one that lowers the cost is kept
            for trial in range(c.line_search + 1):
                wp.launch(rk.gradient_step, dim=(M, T, nu),
                          inputs=[self.origin, self.plans.grad, c.grad_clip, c.learning_rate, 0.5**trial, self.norms,
                                  mppi.u_min, mppi.u_max, self.trial], device=d)
                self._forward(self.trial)
                wp.launch(rk.accept_better, dim=M, inputs=[self.total, self.trial, self.cost, self.plans,
                                                           self.accepted_flags], device=d)
            wp.launch(rk.count_accepted, dim=M, inputs=[self.accepted_flags, self.accepted], device=d)
        wp.launch(rk.store_best_plan, dim=(T, nu), inputs=[self.plans, self.cost, mppi.plan_star], device=d)

    def diagnostics(self) -> RefineDiagnostics:
        """Costs before and after, and the accepted steps, of the last refinement (synchronises)."""
        cost = self.cost.numpy()
        finite = cost[np.isfinite(cost)]
        return RefineDiagnostics(cost_before=float(self.cost_start.numpy()[0]),
                                 cost_after=float(finite.min()) if finite.size else float("inf"),
                                 accepted_steps=int(self.accepted.numpy()[0]), steps=self.config.steps)
