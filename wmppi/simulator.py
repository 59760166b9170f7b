"""The simulator wrapper: K Newton worlds of a task's actors, with names resolved to indices once.

World state convention: one world's generalized coordinates ``joint_q`` (``coords_per_world``) and
velocities ``joint_qd`` (``dofs_per_world``), in Newton's layout: an omnidirectional base first (world-frame
x [m], y [m], yaw [rad]; its rates), then each free object's ``(px, py, pz, qx, qy, qz, qw)`` and
``(v, omega)``. Body poses and velocities are derived by forward kinematics.
"""

from __future__ import annotations

import dataclasses

import newton
import numpy as np
import warp as wp

from wmppi.config import ConfigError, finite32
from wmppi.contact_cost import launch_contact_cost, launch_contact_force, launch_contact_measure
from wmppi.fused_xpbd import FusedXPBD
from wmppi.kernels import world_state
from wmppi.kinematics import eval_fk, eval_ik
from wmppi.memory import check_memory
from wmppi.randomization import randomize_worlds
from wmppi.scene import SceneBuilder
from wmppi.task import PoseConfig, TaskConfig

__all__ = ["Simulator", "WorldState"]

_SOLVERS = {
    "semi_implicit": "SolverSemiImplicit",
    "xpbd": "SolverXPBD",
    "featherstone": "SolverFeatherstone",
    "mujoco": "SolverMuJoCo",
}
_MAXIMAL = ("semi_implicit", "xpbd")  # solvers that read body_q and leave joint_q stale


@dataclasses.dataclass
class WorldState:
    """One world's observed state: generalized coordinates and velocities (see the module docstring)."""

    joint_q: np.ndarray
    joint_qd: np.ndarray

    def copy(self) -> WorldState:
        return WorldState(self.joint_q.copy(), self.joint_qd.copy())


class Simulator(SceneBuilder):
    """K worlds of a task, on one Warp device.

    Args:
        task: the task configuration.
        world_count: K, the number of worlds.
        pose: the problem configuration (placement of obstacles and start poses); default the task's.
        device: the Warp device.
        requires_grad: build a differentiable model.

    The options come from ``task.simulation`` (its ``concurrent_collision`` and, for XPBD, its ``xpbd`` block),
    so two simulators of differently configured tasks in one process each keep their own.
    """

    def __init__(self, task: TaskConfig, world_count: int, *, pose: str | None = None, device=None,
                 requires_grad: bool = False):
        if world_count < 1:
            raise ValueError(f"Simulator: world_count must be >= 1, got {world_count}")
        self.task = task
        self.pose_name = task.default_pose if pose is None else str(pose)
        self.pose: PoseConfig = task.pose(self.pose_name)
        self.world_count = world_count
        self.device = wp.get_device(device)
        sim = task.simulation
        self.dt = sim.dt
        self.substeps = sim.substeps if sim.rollout_substeps is None else sim.rollout_substeps
        self.solver_name = sim.solver
        self.concurrent_collision = sim.concurrent_collision
        self.maximal_coordinates = sim.solver in _MAXIMAL
        with wp.ScopedDevice(self.device):
            world = self._build_world()
            check_memory(task, world, world_count, self.device)
            scene = newton.ModelBuilder()
            scene.rigid_gap = sim.contact_gap
            scene.replicate(world, world_count)
            ground_cfg = world.default_shape_cfg.copy()
            ground_cfg.mu = sim.ground_friction
            ground = scene.add_ground_plane(cfg=ground_cfg)
            for s in self._ground_filtered:
                for w in range(world_count):
                    scene.add_shape_collision_filter_pair(w * world.shape_count + s, ground)
            self.model = scene.finalize(requires_grad=requires_grad)
            self.initial_state = WorldState(*self._resolve(world))
            self.solver = self._make_solver()
            self.states = [self.model.state(), self.model.state()]
            # the fused XPBD step never writes State.body_f and the gravity compensation assigns its rows, so the
            # rollout's body_f (zero at creation) needs no clearing per substep: one graph node fewer each
            self._clear_forces = not (isinstance(self.solver, FusedXPBD) and self.solver.fused)
            self.control = self.model.control()
            self._current = self.states[0]
            self.recording = False
            self.recording_horizon = 0
            capacity = None if sim.contacts_per_world is None else sim.contacts_per_world * world_count
            self.pipeline = newton.CollisionPipeline(self.model, rigid_contact_max=capacity)
            self._collide_stream = wp.Stream(self.device) if self.device.is_cuda else None
            self.contacts = self.pipeline.contacts()
            self.observables = None
            if "contact_f" in getattr(self.solver, "supported_observables", ()):
                self.observables = self.solver.observables({self.solver.ObservableKind.CONTACT_F},
                                                           contacts=self.contacts)
            self.contact_distance = wp.zeros(self.contacts.rigid_contact_max, dtype=float)
            self._no_contact_force = wp.empty(0, dtype=wp.spatial_vector)
            self._constant_weights = {1.0: wp.ones(1, dtype=float)}  # wmppi.contact_cost: constant weights
            self.observed_q = wp.array(self.initial_state.joint_q.astype(np.float32))
            self.observed_qd = wp.array(self.initial_state.joint_qd.astype(np.float32))
            self.coord_offsets = wp.zeros((world_count, self.coords_per_world), dtype=float)
        self._nominal = {name: getattr(self.model, name).numpy().copy() for name in
                         ("body_mass", "body_inv_mass", "body_inertia", "body_inv_inertia", "shape_material_mu",
                          "shape_scale", "shape_collision_radius")}
        self._groups: dict[tuple[str, ...], int] = {}
        self.set_world_state(self.initial_state)
        self.reset()

    # ------------------------------------------------------------------------------------ solver
    def _make_solver(self):
        name = self.solver_name
        sim = self.task.simulation
        xpbd = sim.xpbd_config()  # None for another solver
        cls = FusedXPBD if xpbd is not None and xpbd.fused else getattr(newton.solvers, _SOLVERS[name])
        options = dict(sim.solver_options)
        if xpbd is not None and xpbd.rollout_iterations is not None:
            options["iterations"] = xpbd.rollout_iterations
        if name == "mujoco":
            options.setdefault("use_mujoco_contacts", False)
        if cls is FusedXPBD:
            set_here = {"joint_forces": "from the controls' modes (true where a control is effort-driven)",
                        **{key: f"from simulation.xpbd.{key}" for key in
                           ("jacobi", "block_dim", "lean_solves", "listed_mimics")}}
            for key, why in set_here.items():
                if key in options:
                    raise ConfigError(f"{self.task.source}: field 'simulation.solver_options.{key}': set by the "
                                      f"simulator {why}")
            # joint_f is written only for effort-controlled joints
            options.update(joint_forces=any(c.mode == "effort" for c in self.task.robot.controls),
                           jacobi=xpbd.jacobi, block_dim=xpbd.block_dim, lean_solves=xpbd.lean_solves,
                           listed_mimics=xpbd.listed_mimics)
        try:
            return cls(self.model, **options)
        except TypeError as e:
            raise ConfigError(f"{self.task.source}: field 'simulation.solver_options': {e}") from None

    # ------------------------------------------------------------------------------------ state
    @property
    def state(self) -> newton.State:
        """The current state (after :meth:`reset` and :meth:`launch_steps`)."""
        return self._current

    def enable_recording(self, horizon: int) -> None:
        """Give every substep of a ``horizon``-step rollout its own solver, state, contacts, control and distances.

        For rollouts recorded on a ``wp.Tape``: a recorded kernel's inputs must not be overwritten before the
        backward pass. Needs a model built with ``requires_grad=True``. Memory grows with ``horizon * substeps``.
        """
        n = horizon * self.substeps
        with wp.ScopedDevice(self.device):
            # a solver per substep: Featherstone keeps its mass matrix and factorisation in solver members that
            # each step overwrites, which the backward pass of earlier steps would then read
            self.step_solvers = [self._make_solver() for _ in range(n)]
            self.trajectory = [self.model.state(requires_grad=True) for _ in range(n + 1)]
            # contacts per solver step, or per control step when the substeps reuse them (collide: step)
            contact_sets = n if self.task.simulation.collide == "substep" else horizon
            self.trajectory_contacts = [self.pipeline.contacts() for _ in range(contact_sets)]
            self.step_controls = [self.model.control(requires_grad=True) for _ in range(horizon)]
            self.step_distance = [wp.zeros(self.contacts.rigid_contact_max, dtype=float, requires_grad=True)
                                  for _ in range(horizon)]
        self.recording = True
        self.recording_horizon = horizon
        self._current = self.trajectory[0]

    def set_world_state(self, observed: WorldState) -> None:
        """Copy an observed world state into the device arrays :meth:`reset` reads (host to device)."""
        q = np.asarray(observed.joint_q, dtype=np.float64).reshape(-1)
        qd = np.asarray(observed.joint_qd, dtype=np.float64).reshape(-1)
        if q.shape != (self.coords_per_world,) or qd.shape != (self.dofs_per_world,):
            raise ValueError(f"Simulator: the world state must have joint_q of {self.coords_per_world} and joint_qd "
                             f"of {self.dofs_per_world} entries, got {q.shape[0]} and {qd.shape[0]}")
        if not (np.all(finite32(q)) and np.all(finite32(qd))):
            bad = [f"joint_q[{i}]" for i in np.flatnonzero(~finite32(q))] + \
                  [f"joint_qd[{i}]" for i in np.flatnonzero(~finite32(qd))]
            raise ValueError(f"Simulator: the observed world state holds NaN or infinite values at {', '.join(bad)}")
        self.observed_q.assign(q.astype(np.float32))
        self.observed_qd.assign(qd.astype(np.float32))

    def reset(self) -> None:
        """Every world to the observed state, joint and body coordinates consistent (device only)."""
        s = self.trajectory[0] if self.recording else self.states[0]
        self._current = s
        n = max(self.coords_per_world, self.dofs_per_world)
        wp.launch(world_state.broadcast_joint_state, dim=(self.world_count, n),
                  inputs=[self.observed_q, self.observed_qd, self.coord_offsets, self.coords_per_world,
                          self.dofs_per_world], outputs=[s.joint_q, s.joint_qd], device=self.device)
        eval_fk(self.model, s.joint_q, s.joint_qd, s)

    def apply_controls(self, controls: wp.array3d[float], step: int) -> None:
        """Write step ``step`` of the ``(K, T, nu)`` controls into the worlds' drives."""
        if self.recording:
            self.control = self.step_controls[step]
        wp.launch(world_state.apply_controls, dim=(self.world_count, self._rows_dof.shape[0]),
                  inputs=[controls, step, self._rows_dof, self._rows_mode, self._rows_map, self.dofs_per_world,
                          self.coords_per_world, self._rows_coord],
                  outputs=[self.control.joint_target_qd, self.control.joint_f, self.control.joint_target_q],
                  device=self.device)

    def launch_steps(self, step: int = 0) -> None:
        """Advance every world by one control period (``substeps`` solver steps); the result is :attr:`state`.

        ``step`` is the control step of the horizon, used when recording (:meth:`enable_recording`).
        """
        dt = self.dt / self.substeps
        every_substep = self.task.simulation.collide == "substep"
        if self.recording:
            for i in range(self.substeps):
                j = step * self.substeps + i
                a, b = self.trajectory[j], self.trajectory[j + 1]
                a.clear_forces()
                self._compensate_gravity(a)
                if every_substep or i == 0:
                    self.contacts = self.trajectory_contacts[j if every_substep else step]
                    self.pipeline.collide(a, self.contacts)
                self.step_solvers[j].step(a, b, self.control, self.contacts, dt)
            self._current = self.trajectory[(step + 1) * self.substeps]
            self.contact_distance = self.step_distance[step]
            return
        a, b = self.states
        side = self._collide_stream if self.concurrent_collision else None
        fused = isinstance(self.solver, FusedXPBD)
        for i in range(self.substeps):
            if self._clear_forces:
                a.clear_forces()
            join = None
            if every_substep or i == 0:
                with wp.ScopedStream(side):  # the fork (a no-op for None): the side waits for what main issued
                    self.pipeline.collide(a, self.contacts)
                join = side
            self._compensate_gravity(a)
            if join is not None and not fused:  # join here: only the fused step can wait inside
                wp.get_stream(self.device).wait_stream(join)
                join = None
            options = {"join": join} if fused else {}
            if self.observables is not None and i == self.substeps - 1:  # the contact cost reads the last substep
                options["observables"] = self.observables
            self.solver.step(a, b, self.control, self.contacts, dt, **options)
            a, b = b, a
        if self.substeps % 2 == 1:
            self.states[0].assign(a)
        self._current = self.states[0]

    def _compensate_gravity(self, state) -> None:
        if self._compensated is not None:
            wp.launch(world_state.compensate_gravity, dim=(self.world_count, self._compensated.shape[0]),
                      inputs=[self._compensated, self.bodies_per_world, self.model.body_mass, self._gravity],
                      outputs=[state.body_f], device=self.device)

    def launch_contact_cost(self, group_bit: int, costs: wp.array2d[float], column: int, *,
                            weight: float | wp.array = 1.0, weight_index: int = 0, margin: float = 0.0,
                            stiffness: float = 0.0, forces: bool = False, fresh_distance: bool = True) -> None:
        """:func:`wmppi.contact_cost.launch_contact_cost` on this simulator."""
        launch_contact_cost(self, group_bit, costs, column, weight=weight, weight_index=weight_index, margin=margin,
                            stiffness=stiffness, forces=forces, fresh_distance=fresh_distance)

    def launch_contact_measure(self, group_bit: int, out: wp.array[float], *, margin: float = 0.0,
                               stiffness: float = 1.0, fresh_distance: bool = True) -> None:
        """:func:`wmppi.contact_cost.launch_contact_measure` on this simulator."""
        launch_contact_measure(self, group_bit, out, margin=margin, stiffness=stiffness,
                               fresh_distance=fresh_distance)

    def launch_contact_force(self, group_bit: int, out: wp.array[float], *, scale: float = 1.0) -> None:
        """:func:`wmppi.contact_cost.launch_contact_force` on this simulator."""
        launch_contact_force(self, group_bit, out, scale=scale)

    @property
    def has_contact_forces(self) -> bool:
        """Whether the solver reports contact forces (XPBD, MuJoCo); else use the penetration measure."""
        return self.observables is not None

    def world_state(self, world: int = 0) -> WorldState:
        """A host copy of one world's state (synchronises); consistent for every solver."""
        s = self.state
        if self.maximal_coordinates:
            eval_ik(self.model, s, s.joint_q, s.joint_qd)
        q = s.joint_q.numpy().reshape(self.world_count, -1)[world].astype(np.float64)
        qd = s.joint_qd.numpy().reshape(self.world_count, -1)[world].astype(np.float64)
        return WorldState(q.copy(), qd.copy())

    def views(self) -> dict[str, wp.array]:
        """Per-world device views (no copy) of the current state, the first axis the world:

        ``body_q`` ``(K, bodies_per_world)`` transforms, ``body_qd`` ``(K, bodies_per_world)`` spatial
        velocities, ``joint_q`` ``(K, coords_per_world)``, ``joint_qd`` ``(K, dofs_per_world)``. Index with
        :meth:`body_index`, :meth:`coord_index` and :meth:`dof_index`; a view follows the state it was taken from.
        """
        s, K = self.state, self.world_count
        return {"body_q": s.body_q.reshape((K, self.bodies_per_world)),
                "body_qd": s.body_qd.reshape((K, self.bodies_per_world)),
                "joint_q": s.joint_q.reshape((K, self.coords_per_world)),
                "joint_qd": s.joint_qd.reshape((K, self.dofs_per_world))}

    def body_poses(self, name: str) -> np.ndarray:
        """``(K, 7)`` host copy of a body's pose in every world (position, quaternion xyzw)."""
        b = self.body_index(name)
        q = self.state.body_q.numpy().reshape(self.world_count, self.bodies_per_world, 7)
        return q[:, b].astype(np.float64).copy()

    def randomize(self, seed: int, *, enabled: bool = True) -> dict[str, np.ndarray]:
        """Draw each world's mass, friction and size from the actors' ``randomize`` sections (or restore them);
        the per-world scales drawn (:func:`wmppi.randomization.randomize_worlds`)."""
        return randomize_worlds(self, seed, enabled=enabled)
