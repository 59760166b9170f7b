"""A task's ``simulation`` section: the simulator of the rollouts and of the simulated world, and its XPBD options."""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

from wmppi.config import is_block_dim
from wmppi.schema import check

__all__ = ["SimulationConfig", "XPBDConfig", "SOLVERS"]

SOLVERS = ("semi_implicit", "xpbd", "featherstone", "mujoco")


def _is_bool(value) -> bool:
    return isinstance(value, bool)


@dataclasses.dataclass(frozen=True, kw_only=True)
class XPBDConfig:
    """The XPBD solver's options (``simulation.xpbd``, for ``solver: xpbd`` only). These defaults are the only
    defaults: :class:`wmppi.fused_xpbd.FusedXPBD`'s keyword arguments take them, and the simulator passes every
    value explicitly.

    Attributes:
        fused: step with :class:`wmppi.fused_xpbd.FusedXPBD`, Newton's arithmetic in fewer graph nodes (false:
            Newton's ``SolverXPBD`` itself; ``jacobi``, ``block_dim``, ``lean_solves`` and ``listed_mimics`` are
            FusedXPBD's).
        jacobi: the rollouts only: each solver iteration solves the contacts and the joints from the same poses
            and applies their summed deltas together (``FusedXPBD(jacobi=True)``), so that a GPU runs the solves
            side by side. A different solver, not Newton's arithmetic: the simulated world steps with Newton's
            Gauss-Seidel order (unless built with ``model_physics``), and so do the gradient refiner's taped
            steps.
        rollout_iterations: the planner's model only: the solver iterations of the rollouts (None:
            ``solver_options``' ``iterations``, or Newton's default). Each iteration is a fixed cost of every
            substep, so fewer make an iteration of the planner cheaper; the simulated world keeps
            ``solver_options`` (unless built with ``model_physics``).
        block_dim: CUDA threads per block of the solver iterations' launches (None: Warp's 256; else a multiple
            of 32 from 32 to 1024). What is fastest depends on the launches' thread counts (K and the model) and
            the GPU, and each value compiles the solver's kernels once more; a CPU ignores it. The arithmetic is
            the same, on a GPU to the order of atomic additions.
        lean_solves: launch Newton's joint and listed mimic solves compiled without the code of joint types the
            model lacks, where it lacks them: the same arithmetic in less machine code.
        listed_mimics: launch the mimic solve one thread a follower joint instead of one a joint (Newton's
            launch); the lean mimic solve is a listed solve, so it needs this on.
    """

    fused: bool = True
    jacobi: bool = False
    rollout_iterations: int | None = None
    block_dim: int | None = None
    lean_solves: bool = True
    listed_mimics: bool = True

    def validate(self, source, path):
        for name in ("fused", "jacobi", "lean_solves", "listed_mimics"):
            check(_is_bool(getattr(self, name)), source, f"{path}.{name}",
                  f"must be true or false, got {getattr(self, name)!r}")
        check(not self.jacobi or self.fused, source, f"{path}.jacobi", f"needs fused true, got fused {self.fused}")
        if self.rollout_iterations is not None:
            check(type(self.rollout_iterations) is int and self.rollout_iterations >= 1, source,
                  f"{path}.rollout_iterations", f"must be an integer >= 1, got {self.rollout_iterations!r}")
        if self.block_dim is not None:
            check(is_block_dim(self.block_dim), source, f"{path}.block_dim",
                  f"must be a multiple of 32 from 32 to 1024 [threads], got {self.block_dim!r}")
            check(self.fused, source, f"{path}.block_dim", f"needs fused true, got fused {self.fused}")


@dataclasses.dataclass(frozen=True, kw_only=True)
class SimulationConfig:
    """The simulator of the rollouts and of the simulated world.

    Attributes:
        solver: one of :data:`SOLVERS`.
        dt: the control period [s]; one control step of the horizon.
        substeps: solver steps per control period.
        solver_options: keyword arguments of the Newton solver's constructor.
        contact_ke: penalty contact stiffness [N/m] (SemiImplicit, Featherstone).
        contact_kd: penalty contact damping [N s/m].
        contact_kf: penalty friction stiffness [N s/m].
        contact_gap: distance at which contacts are generated [m].
        ground_friction: friction coefficient of the ground plane.
        collide: when the rollouts find contacts: ``"substep"`` (before every solver step) or ``"step"`` (once
            per control period; the substeps reuse the contacts, whose points move with their bodies).
        contacts_per_world: the rollouts' contact buffer, ``K * contacts_per_world`` rows shared by all worlds
            (None: Newton's estimate from the shape pairs). Every contact kernel runs over the whole buffer, so a
            tight size saves time at large K; rows beyond it are dropped (the planner warns).
            ``collide`` and ``contacts_per_world`` trade accuracy for speed in the planner's model only: the
            simulated world (:mod:`wmppi.world`) always finds contacts every substep, in Newton's own buffer.
        rollout_substeps: the planner's model only: the solver steps of a rollout's control period (None:
            ``substeps``). Each substep pays its collision, integration and solver iterations, so fewer make an
            iteration of the planner cheaper; the simulated world keeps ``substeps`` (unless built with
            ``model_physics``).
        concurrent_collision: on a CUDA device, find each substep's contacts on a second stream while the solver
            integrates the bodies (gravity compensation, joint forces and integration read nothing the collision
            writes), so that a captured graph runs them as parallel branches; the fused XPBD step waits for the
            contacts before its first contact solve, other solvers before their step (then only the gravity
            compensation runs beside the collision). The states are the same up to the order of atomic
            additions; a CPU has no streams.
        xpbd: the XPBD solver's options (:class:`XPBDConfig`), for ``solver: xpbd`` only (None: its defaults).
        armature: added to the joint-space inertia of every URDF joint a control names [kg m^2, or kg for a
            prismatic joint] (not the omnidirectional base's planar DOFs or a differential drive's wheels). The
            explicit solvers (Featherstone, SemiImplicit) integrate a velocity drive's damping kd stably only while
            kd * dt / substeps < 2 I (with the substeps of the simulator that steps: ``rollout_substeps`` in
            the rollouts where set); armature raises I where a light distal link is driven stiffly. XPBD's drives
            are implicit and need none.
    """

    # fields that moved, and where to (a task naming one gets an error that says so)
    MOVED_FIELDS: ClassVar[dict[str, str]] = {"fused_xpbd": "xpbd.fused", "jacobi_xpbd": "xpbd.jacobi",
                                              "rollout_iterations": "xpbd.rollout_iterations",
                                              "block_dim": "xpbd.block_dim"}

    solver: str = "semi_implicit"
    dt: float = 0.04
    substeps: int = 4
    solver_options: dict[str, Any] = dataclasses.field(default_factory=dict)
    contact_ke: float = 1.0e4
    contact_kd: float = 100.0
    contact_kf: float = 1000.0
    contact_gap: float = 0.02
    ground_friction: float = 0.5
    collide: str = "substep"
    contacts_per_world: int | None = None
    rollout_substeps: int | None = None
    concurrent_collision: bool = True
    xpbd: XPBDConfig | None = None
    armature: float = 0.0

    def xpbd_config(self) -> XPBDConfig | None:
        """The XPBD options for ``solver: xpbd`` (the ``xpbd`` block, or its defaults); None for another solver."""
        if self.solver != "xpbd":
            return None
        return self.xpbd if self.xpbd is not None else XPBDConfig()

    def with_solver(self, solver: str, solver_options: dict[str, Any]) -> SimulationConfig:
        """This configuration with another ``solver`` and its ``solver_options``; the ``xpbd`` block is kept only
        for XPBD."""
        return dataclasses.replace(self, solver=solver, solver_options=solver_options,
                                   xpbd=self.xpbd if solver == "xpbd" else None)

    def validate(self, source, path):
        check(self.solver in SOLVERS, source, f"{path}.solver", f"must be one of {SOLVERS}, got {self.solver!r}")
        check(self.dt > 0.0, source, f"{path}.dt", f"must be > 0 [s], got {self.dt}")
        check(self.substeps >= 1, source, f"{path}.substeps", f"must be >= 1, got {self.substeps}")
        for name in ("contact_ke", "contact_kd", "contact_kf", "contact_gap", "ground_friction", "armature"):
            check(getattr(self, name) >= 0.0, source, f"{path}.{name}", f"must be >= 0, got {getattr(self, name)}")
        check(self.collide in ("substep", "step"), source, f"{path}.collide",
              f"must be 'substep' or 'step', got {self.collide!r}")
        check(self.contacts_per_world is None or self.contacts_per_world >= 1, source, f"{path}.contacts_per_world",
              f"must be >= 1, got {self.contacts_per_world}")
        if self.rollout_substeps is not None:
            check(type(self.rollout_substeps) is int and self.rollout_substeps >= 1, source,
                  f"{path}.rollout_substeps", f"must be an integer >= 1, got {self.rollout_substeps!r}")
        check(_is_bool(self.concurrent_collision), source, f"{path}.concurrent_collision",
              f"must be true or false, got {self.concurrent_collision!r}")
        if self.xpbd is not None:
            check(isinstance(self.xpbd, XPBDConfig), source, f"{path}.xpbd",
                  f"must be an XPBDConfig, got {type(self.xpbd).__name__}")
            check(self.solver == "xpbd", source, f"{path}.xpbd", f"is for solver 'xpbd' only, got solver "
                  f"{self.solver!r}")
            self.xpbd.validate(source, f"{path}.xpbd")
