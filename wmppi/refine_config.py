"""Options of the gradient refinement (the ``refine`` section of a task): plain data, no Warp, no Newton.

A task validates its ``refine`` section with :class:`RefineConfig` when it is loaded; the refiner itself
(:class:`wmppi.refine.TapeRefiner`, which builds Newton worlds) is imported only when refinement is on.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from wmppi.schema import check

__all__ = ["RefineConfig", "DIFFERENTIABLE_SOLVERS"]

DIFFERENTIABLE_SOLVERS = ("featherstone", "semi_implicit")
"""The Newton solvers whose tape gradients the refinement uses."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class RefineConfig:
    """Options of the gradient refinement (the ``refine`` section of a task, or keyword arguments).

    Attributes:
        steps: gradient steps per planning iteration; 0 turns refinement off.
        learning_rate: step size on the controls [control units per unit of gradient].
        line_search: backtracking steps; each halves the step (0: the plain step, still accepted only if better).
        grad_clip: clip each plan's gradient to this norm (0: no clipping).
        solver: the differentiable solver, one of :data:`DIFFERENTIABLE_SOLVERS`.
        solver_options: its constructor's keyword arguments.
        plans: ``mean`` (U* alone) or ``best`` (U* and the ``best_count - 1`` lowest-cost samples in parallel worlds).
        best_count: number of plans differentiated with ``plans: best``.
        substeps: solver steps per control step of the refinement rollout (default: the task's ``substeps``,
            not its ``rollout_substeps``).
        armature: joint armature of the refinement model's driven joints [kg m^2] (default: the task's
            ``simulation.armature``). Featherstone integrates a drive's damping kd explicitly, stable only while
            kd * dt / substeps < 2 I: a light distal link driven stiffly needs more substeps or armature.
    """

    steps: int = 0
    learning_rate: float = 0.05
    line_search: int = 2
    grad_clip: float = 10.0
    solver: str = "featherstone"
    solver_options: dict[str, Any] = dataclasses.field(default_factory=dict)
    plans: str = "mean"
    best_count: int = 4
    substeps: int | None = None
    armature: float | None = None

    def validate(self, source: str = "RefineConfig", path: str = "refine"):
        check(self.steps >= 0, source, f"{path}.steps", f"must be >= 0, got {self.steps}")
        check(self.learning_rate > 0.0, source, f"{path}.learning_rate", f"must be > 0, got {self.learning_rate}")
        check(self.line_search >= 0, source, f"{path}.line_search", f"must be >= 0, got {self.line_search}")
        check(self.grad_clip >= 0.0, source, f"{path}.grad_clip", f"must be >= 0, got {self.grad_clip}")
        check(self.solver in DIFFERENTIABLE_SOLVERS, source, f"{path}.solver",
              f"must be one of {DIFFERENTIABLE_SOLVERS} (the others give no usable gradients), got {self.solver!r}")
        check(self.plans in ("mean", "best"), source, f"{path}.plans", f"must be 'mean' or 'best', got {self.plans!r}")
        check(self.best_count >= 2 or self.plans == "mean", source, f"{path}.best_count",
              f"must be >= 2 with plans: best, got {self.best_count}")
        check(self.substeps is None or (type(self.substeps) is int and self.substeps >= 1), source,
              f"{path}.substeps", f"must be an integer >= 1 (or absent: the task's), got {self.substeps!r}")
        check(self.armature is None or self.armature >= 0.0, source, f"{path}.armature",
              f"must be >= 0 [kg m^2] (or absent: the task's), got {self.armature!r}")
