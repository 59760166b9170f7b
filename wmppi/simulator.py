"""The simulator wrapper: K Newton worlds of a task's actors, with names resolved to indices once.

World state convention: one world's generalized coordinates ``joint_q`` (``coords_per_world``) and
velocities ``joint_qd`` (``dofs_per_world``), in Newton's layout: an omnidirectional base first (world-frame
x [m], y [m], yaw [rad]; its rates), then each free object's ``(px, py, pz, qx, qy, qz, qw)`` and
``(v, omega)``. Body poses and velocities are derived by forward kinematics.
"""

from __future__ import annotations

import dataclasses
import math

import newton
import numpy as np
import warp as wp

from wmppi.actors import DIFFERENTIAL_COMMANDS, OMNI_DOFS, ObjectConfig, RobotConfig
from wmppi.config import ConfigError, finite32
from wmppi.fused_xpbd import FusedXPBD
from wmppi.kernels import costs as cost_kernels
from wmppi.kernels import world_state
from wmppi.wheeled_base import add_ball_caster, align_axis_with_x, split_ball_casters
from wmppi.task import PoseConfig, TaskConfig

__all__ = ["Simulator", "WorldState"]

_SOLVERS = {
    "semi_implicit": "SolverSemiImplicit",
    "xpbd": "SolverXPBD",
    "featherstone": "SolverFeatherstone",
    "mujoco": "SolverMuJoCo",
}
_MAXIMAL = ("semi_implicit", "xpbd")  # solvers that read body_q and leave joint_q stale
# a control's mode -> the DOF's target mode (which actuator MuJoCo installs; the other solvers use the gains)
_TARGET_MODES = {"velocity": newton.JointTargetMode.VELOCITY, "position": newton.JointTargetMode.POSITION,
                 "effort": newton.JointTargetMode.EFFORT}


@dataclasses.dataclass
class WorldState:
    """One world's observed state: generalized coordinates and velocities (see the module docstring)."""

    joint_q: np.ndarray
    joint_qd: np.ndarray

    def copy(self) -> WorldState:
        return WorldState(self.joint_q.copy(), self.joint_qd.copy())


def _quat_yaw(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))


class Simulator:
    """K worlds of a task, on one Warp device.

    Args:
        task: the task configuration.
        world_count: K, the number of worlds.
        pose: the problem configuration (placement of obstacles and start poses); default the task's.
        device: the Warp device.
        requires_grad: build a differentiable model.

    Attributes:
        concurrent_collision: on a CUDA device, find each substep's contacts on a second stream while the solver
            integrates the bodies (gravity compensation, joint forces and integration read nothing the collision
            writes), so that a captured graph runs them as parallel branches; the fused XPBD step waits for the
            contacts before its first contact solve, other solvers before their step (then only the gravity
            compensation runs beside the collision). With ``collide: step`` only the first substep collides. The
            class default (on), read at every step; the states are the same up to the order of atomic additions
            (tests/test_fused_xpbd.py, passed on an H200). On an H100 it made pick's iteration at K = 1024,
            T = 6 1.9% faster (7.061 against 7.196 ms, benchmarks/RESULTS.md); a CPU has no streams.
    """

    concurrent_collision: bool = True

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
        self.maximal_coordinates = sim.solver in _MAXIMAL
        with wp.ScopedDevice(self.device):
            world = self._build_world()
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
            self._resolve(world)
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
            self._constant_weights = {1.0: wp.ones(1, dtype=float)}  # see _weight_array
            self.observed_q = wp.array(self.initial_state.joint_q.astype(np.float32))
            self.observed_qd = wp.array(self.initial_state.joint_qd.astype(np.float32))
            self.coord_offsets = wp.zeros((world_count, self.coords_per_world), dtype=float)
        self._nominal = {name: getattr(self.model, name).numpy().copy() for name in
                         ("body_mass", "body_inv_mass", "body_inertia", "body_inv_inertia", "shape_material_mu",
                          "shape_scale", "shape_collision_radius")}
        self._groups: dict[tuple[str, ...], int] = {}
        self.set_world_state(self.initial_state)
        self.reset()

    # ------------------------------------------------------------------------------------ building
    def _build_world(self) -> newton.ModelBuilder:
        task, sim = self.task, self.task.simulation
        b = newton.ModelBuilder()
        b.rigid_gap = sim.contact_gap
        cfg = b.default_shape_cfg
        cfg.ke, cfg.kd, cfg.kf, cfg.mu = sim.contact_ke, sim.contact_kd, sim.contact_kf, 0.5
        self._ground_filtered = []
        self._actor_bodies: dict[str, list[int]] = {}
        self._fixed_poses: dict[str, wp.transform] = {}  # the fixed actors' poses in this pose (world frame)
        self._actor_shapes: dict[str, list[int]] = {}
        self._actor_root_joint: dict[str, int] = {}
        self._robot_joint_start = {}
        for robot in task.robots:
            self._add_robot(b, robot)
        for obj in task.objects:
            self._add_object(b, obj)
        return b

    def _add_robot(self, b: newton.ModelBuilder, robot: RobotConfig):
        path = self.task.resolve_urdf(robot.urdf)
        bodies0, shapes0, joints0 = b.body_count, b.shape_count, b.joint_count
        Dof = newton.ModelBuilder.JointDofConfig
        kwargs = dict(xform=wp.transform((0.0, 0.0, robot.base_height), wp.quat_identity()),
                      collapse_fixed_joints=robot.collapse_fixed_joints, enable_self_collisions=False)
        if robot.base == "omnidirectional":
            kd = robot.base_gain
            kwargs["base_joint"] = {
                "joint_type": newton.JointType.D6,
                "linear_axes": [Dof(axis=newton.Axis.X, target_kd=kd), Dof(axis=newton.Axis.Y, target_kd=kd)],
                "angular_axes": [Dof(axis=newton.Axis.Z, target_kd=kd * robot.yaw_gain_scale)],
            }
        elif robot.base in ("floating", "differential"):
            kwargs["floating"] = True
        source, casters = str(path), []
        if robot.differential is not None and robot.differential.casters:
            source, casters = split_ball_casters(path, robot.differential.casters, self.task.source)
        try:
            b.add_urdf(source, **kwargs)
        except Exception as e:  # the importer's errors do not name the task
            raise ConfigError(f"{self.task.source}: field 'robots.urdf': {path} could not be imported: {e}") from e
        for caster in casters:
            add_ball_caster(b, caster, joints0, bodies0)
        self._actor_bodies[robot.name] = list(range(bodies0, b.body_count))
        self._actor_shapes[robot.name] = list(range(shapes0, b.shape_count))
        self._actor_root_joint[robot.name] = joints0
        self._robot_joints = {b.joint_label[j].split("/")[-1]: j for j in range(joints0, b.joint_count)}
        self._robot_links = {b.body_label[i].split("/")[-1]: i for i in range(bodies0, b.body_count)}
        for name in robot.link_friction:
            if name not in self._robot_links:
                raise ConfigError(f"{self.task.source}: field 'robots.link_friction.{name}': no link {name!r} in the "
                                  f"URDF (links: {', '.join(self._robot_links)})")
        link_of_body = {body: link for link, body in self._robot_links.items()}
        for s in range(shapes0, b.shape_count):
            link = link_of_body.get(b.shape_body[s])
            b.shape_material_mu[s] = robot.link_friction.get(link, robot.friction)
            if robot.base == "omnidirectional":
                self._ground_filtered.append(s)  # the planar joint holds the height: no rubbing on the ground
        # drive gains of URDF joints named by the controls
        for i, c in enumerate(robot.controls):
            if c.joint in OMNI_DOFS or c.joint in DIFFERENTIAL_COMMANDS:
                continue
            j = self._joint_index(c.joint, f"robots.controls[{i}].joint")
            dof = b.joint_qd_start[j]
            b.joint_target_ke[dof] = c.gain if c.mode == "position" else 0.0
            b.joint_target_kd[dof] = c.gain if c.mode == "velocity" else (c.damping if c.mode == "position" else 0.0)
            b.joint_armature[dof] += self.task.simulation.armature
            # the actuator MuJoCo installs (XPBD, Featherstone, SemiImplicit read only the gains)
            b.joint_target_mode[dof] = int(_TARGET_MODES[c.mode])
        if robot.differential is not None:
            d = robot.differential
            for name, field in ((d.left_wheel, "left_wheel"), (d.right_wheel, "right_wheel")):
                j = self._joint_index(name, f"robots.differential.{field}")
                b.joint_target_ke[b.joint_qd_start[j]] = 0.0
                b.joint_target_kd[b.joint_qd_start[j]] = d.gain
                b.joint_target_mode[b.joint_qd_start[j]] = int(newton.JointTargetMode.VELOCITY)
                align_axis_with_x(b, j)

    def _joint_index(self, name: str, field: str) -> int:
        if name not in self._robot_joints:
            raise ConfigError(f"{self.task.source}: field '{field}': no joint {name!r} in the URDF "
                              f"(joints: {', '.join(self._robot_joints)})")
        return self._robot_joints[name]

    def _add_object(self, b: newton.ModelBuilder, obj: ObjectConfig):
        cfg = b.default_shape_cfg.copy()
        cfg.mu = obj.friction
        if obj.rolling_friction is not None:
            cfg.mu_rolling = obj.rolling_friction
        hx, hy, hz = obj.half_extents
        x, y, yaw = self.pose.actors.get(obj.name, (0.0, 0.0, 0.0))
        z = self.pose.heights.get(obj.name, 0.0) + hz
        if obj.goal_marker:
            x, y, yaw = self.pose.goal
            z = max(self.pose.goal_height, hz)
        rest = wp.transform((x, y, z), _quat_yaw(yaw))
        if obj.fixed or obj.goal_marker:
            body, xform = -1, rest
            if obj.fixed and not obj.goal_marker:
                self._fixed_poses[obj.name] = rest
            if obj.goal_marker:
                cfg.has_shape_collision = False
                cfg.has_particle_collision = False
                cfg.density = 0.0
        else:
            body = b.add_body(xform=rest, label=obj.name)
            self._actor_root_joint[obj.name] = b.joint_count - 1
            volume = {"box": 8.0 * hx * hy * hz, "sphere": 4.0 / 3.0 * math.pi * hx**3,
                      "cylinder": math.pi * hx * hx * 2.0 * hz}[obj.shape]
            cfg.density = obj.mass / volume
            xform = wp.transform_identity()
        shapes0 = b.shape_count
        color = tuple(obj.color)
        if obj.shape == "box":
            b.add_shape_box(body, xform=xform, hx=hx, hy=hy, hz=hz, cfg=cfg, color=color, label=obj.name)
        elif obj.shape == "sphere":
            b.add_shape_sphere(body, xform=xform, radius=hx, cfg=cfg, color=color, label=obj.name)
        else:
            b.add_shape_cylinder(body, xform=xform, radius=hx, half_height=hz, cfg=cfg, color=color, label=obj.name)
        self._actor_shapes[obj.name] = list(range(shapes0, b.shape_count))
        self._actor_bodies[obj.name] = [body] if body >= 0 else []

    def _resolve(self, world: newton.ModelBuilder):
        m = self.model
        self.bodies_per_world = world.body_count
        self.shapes_per_world = world.shape_count
        self.coords_per_world = world.joint_coord_count
        self.dofs_per_world = world.joint_dof_count
        self._shape_body = list(world.shape_body)
        self._shape_groups = np.zeros(m.shape_count, dtype=np.int32)
        self._shape_groups[m.shape_world.numpy() < 0] = -1  # the ground
        self.shape_groups = wp.array(self._shape_groups, device=self.device)
        q = np.array(world.joint_q, dtype=np.float64)
        qd = np.zeros(self.dofs_per_world)
        robot = self.task.robot
        for name, value in robot.initial_joints.items():
            jj = self._joint_index(name, f"robots.initial_joints.{name}")
            q[world.joint_q_start[jj]] = value
        x, y, yaw = self.pose.actors.get(robot.name, (0.0, 0.0, 0.0))
        j = self._actor_root_joint[robot.name]
        q0 = world.joint_q_start[j]
        if robot.base == "omnidirectional":
            q[q0:q0 + 3] = (x, y, yaw)
        elif robot.base in ("floating", "differential"):
            q[q0:q0 + 2] = (x, y)
            q[q0 + 3:q0 + 7] = _quat_yaw(yaw)
        self.initial_state = WorldState(q, qd)
        # actuator rows: one per driven DOF, each a linear map of the control vector
        rows_dof, rows_coord, rows_mode, rows = [], [], [], []
        nu = len(robot.controls)
        base_dof = world.joint_qd_start[j]
        base_coord = world.joint_q_start[j]
        modes = {"velocity": world_state.CONTROL_VELOCITY, "effort": world_state.CONTROL_EFFORT,
                 "position": world_state.CONTROL_POSITION}
        for i, c in enumerate(robot.controls):
            row = np.zeros(nu)
            if c.joint in OMNI_DOFS:
                k = OMNI_DOFS.index(c.joint)
                dof, coord = base_dof + k, base_coord + k
            elif c.joint in DIFFERENTIAL_COMMANDS:
                continue
            else:
                jj = self._joint_index(c.joint, f"robots.controls[{i}].joint")
                dof, coord = world.joint_qd_start[jj], world.joint_q_start[jj]
            row[i] = 1.0
            rows_dof.append(dof)
            rows_coord.append(coord)
            rows_mode.append(modes[c.mode])
            rows.append(row)
        if robot.differential is not None:
            d = robot.differential
            iv = [c.joint for c in robot.controls].index("v")
            iw = [c.joint for c in robot.controls].index("omega")
            for wheel, sign in ((d.left_wheel, -1.0), (d.right_wheel, 1.0)):
                jj = self._robot_joints[wheel]
                row = np.zeros(nu)
                row[iv] = 1.0 / d.wheel_radius
                row[iw] = sign * 0.5 * d.track / d.wheel_radius
                rows_dof.append(world.joint_qd_start[jj])
                rows_coord.append(world.joint_q_start[jj])
                rows_mode.append(world_state.CONTROL_VELOCITY)
                rows.append(row)
        with wp.ScopedDevice(self.device):
            self._rows_dof = wp.array(np.array(rows_dof, dtype=np.int32))
            self._rows_coord = wp.array(np.array(rows_coord, dtype=np.int32))
            self._rows_mode = wp.array(np.array(rows_mode, dtype=np.int32))
            self._rows_map = wp.array(np.array(rows, dtype=np.float32).reshape(len(rows), nu))
            self._compensated = None
            if robot.gravity_compensation:
                self._compensated = wp.array(np.array(self._actor_bodies[robot.name], dtype=np.int32))
                self._gravity = wp.vec3(*np.asarray(self.model.gravity.numpy()).reshape(-1, 3)[0])
        self.control_map = np.array(rows).reshape(len(rows), nu)

    def _make_solver(self):
        name = self.solver_name
        cls = getattr(newton.solvers, _SOLVERS[name])
        if name == "xpbd" and self.task.simulation.fused_xpbd:
            cls = FusedXPBD
        options = dict(self.task.simulation.solver_options)
        # an XPBD setting: a config derived with another solver (bench_planner --solvers) keeps it unused
        if name == "xpbd" and self.task.simulation.rollout_iterations is not None:
            options["iterations"] = self.task.simulation.rollout_iterations
        if name == "mujoco":
            options.setdefault("use_mujoco_contacts", False)
        if cls is FusedXPBD:  # joint_f is written only for effort-controlled joints
            for key, why in (("joint_forces", "from the controls' modes (true where a control is effort-driven)"),
                             ("jacobi", "from simulation.jacobi_xpbd"), ("block_dim", "from simulation.block_dim")):
                if key in options:
                    raise ConfigError(f"{self.task.source}: field 'simulation.solver_options.{key}': set by the "
                                      f"simulator {why}")
            options["joint_forces"] = any(c.mode == "effort" for c in self.task.robot.controls)
            options["jacobi"] = self.task.simulation.jacobi_xpbd
            options["block_dim"] = self.task.simulation.block_dim
        try:
            return cls(self.model, **options)
        except TypeError as e:
            raise ConfigError(f"{self.task.source}: field 'simulation.solver_options': {e}") from None

    # ------------------------------------------------------------------------------------ names
    def body_index(self, name: str, field: str = "actor") -> int:
        """Index within a world of an actor's root body (``"box"``) or of a robot link (``"robot/link"``).

        ``field`` names the configuration field that holds ``name``, for the error.
        """
        if "/" in name:
            actor, link = name.split("/", 1)
            if actor == self.task.robot.name and link in self._robot_links:
                return self._robot_links[link]
            raise ConfigError(f"{self.task.source}: field '{field}': no link {link!r} on {actor!r} "
                              f"(links: {', '.join(self._robot_links)})")
        bodies = self._actor_bodies.get(name)
        if not bodies:
            if name in self._fixed_poses:
                why = "it is fixed"
            elif name in self._actor_bodies:
                why = "it is the goal marker (the goal terms measure to the goal)"
            else:
                why = f"no such actor (actors: {', '.join(self._actor_bodies)})"
            raise ConfigError(f"{self.task.source}: field '{field}': actor {name!r} has no body: {why}")
        return bodies[0]

    def fixed_pose(self, name: str) -> wp.transform | None:
        """A copy of a fixed actor's (an obstacle's) world pose in this simulator's pose: its shape's centre [m]
        and yaw; None for any other name."""
        pose = self._fixed_poses.get(name)
        return None if pose is None else wp.transform(*pose)

    def joint_index(self, name: str, field: str = "joint") -> int:
        """Index within a world of a robot joint named in the URDF (``field`` is named in the error)."""
        return self._joint_index(name, field)

    def coord_index(self, actor: str) -> int:
        """Index within a world of the first generalized coordinate of an actor's root joint."""
        return int(self.model.joint_q_start.numpy()[self._actor_root_joint[actor]])

    def dof_index(self, actor: str) -> int:
        """Index within a world of the first DOF of an actor's root joint."""
        return int(self.model.joint_qd_start.numpy()[self._actor_root_joint[actor]])

    def contact_group(self, actors) -> int:
        """A bit for the shapes of ``actors`` (actor names, or robot links as ``"robot/link"``), registered once.

        Used by :meth:`launch_contact_measure` and :meth:`launch_contact_force`.
        """
        key = tuple(sorted(actors))
        if key not in self._groups:
            if len(self._groups) >= 30:
                raise ValueError("Simulator: at most 30 contact groups")
            bit = 1 << len(self._groups)
            for a in key:
                for s in self._shapes_of(a):
                    idx = np.arange(self.world_count) * self.shapes_per_world + s
                    self._shape_groups[idx] |= bit
            self._groups[key] = bit
            self.shape_groups.assign(self._shape_groups)  # same array: graphs captured earlier see the group
        return self._groups[key]

    def _shapes_of(self, name: str) -> list[int]:
        if "/" in name:
            body = self.body_index(name, "actors")
            return [s for s in self._actor_shapes[self.task.robot.name] if self._shape_body[s] == body]
        if name not in self._actor_shapes:
            raise ConfigError(f"{self.task.source}: unknown actor {name!r} in a contact term")
        return self._actor_shapes[name]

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
        newton.eval_fk(self.model, s.joint_q, s.joint_qd, s)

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
        """Add ``weight * (|f| + stiffness * max(0, margin - d))`` over each world's contact rows on a group to
        ``costs[w, column]`` (``kernels.costs.cost_contact``).

        ``weight`` is a number or a device array read at ``weight_index`` when the kernel runs (a captured graph
        then uses whatever the host last wrote there).

        ``|f|`` is the solver's contact force of the last substep [N] when ``forces`` (see
        :attr:`has_contact_forces`); ``d`` the rows' signed gaps [m], recomputed from the current state when
        ``fresh_distance``. With ``stiffness`` the penalty contact stiffness [N/m] the penetration part is a
        penalty solver's contact force; with ``stiffness = 1`` the penetration depth [m].
        """
        if forces and self.observables is None:
            raise RuntimeError(f"Simulator: solver {self.solver_name} reports no contact forces; "
                               "use launch_contact_measure")
        c = self.contacts
        if fresh_distance:
            newton.eval_rigid_contact_kinematics(self.model, self.state, c, out_distance=self.contact_distance)
        force = self.observables.contact_f if forces else self._no_contact_force
        if not isinstance(weight, wp.array):
            weight, weight_index = self._weight_array(float(weight)), 0
        wp.launch(cost_kernels.cost_contact, dim=c.rigid_contact_max,
                  inputs=[c.rigid_contact_count, c.rigid_contact_shape0, c.rigid_contact_shape1,
                          self.contact_distance, force, self.model.shape_world, self.shape_groups, group_bit, margin,
                          stiffness, weight, weight_index, column, costs], device=self.device)

    def _weight_array(self, value: float) -> wp.array:
        """A one-element device array holding a constant weight, made once per value."""
        cache = self._constant_weights
        if value not in cache:
            cache[value] = wp.array(np.array([value], dtype=np.float32), device=self.device)
        return cache[value]

    def launch_contact_measure(self, group_bit: int, out: wp.array[float], *, margin: float = 0.0,
                               stiffness: float = 1.0, fresh_distance: bool = True) -> None:
        """Add each world's ``stiffness * penetration`` beyond ``margin`` on a group to ``out`` (``(K,)``)."""
        self.launch_contact_cost(group_bit, out.reshape((self.world_count, 1)), 0, margin=margin,
                                 stiffness=stiffness, fresh_distance=fresh_distance)

    @property
    def has_contact_forces(self) -> bool:
        """Whether the solver reports contact forces (XPBD, MuJoCo); else use the penetration measure."""
        return self.observables is not None

    def launch_contact_force(self, group_bit: int, out: wp.array[float], *, scale: float = 1.0) -> None:
        """Add each world's contact-force magnitude on a group, from the solver's observables [N], to ``out``.

        The force of the last substep. Raises if the solver has no contact-force observable
        (:attr:`has_contact_forces`).
        """
        self.launch_contact_cost(group_bit, out.reshape((self.world_count, 1)), 0, weight=scale, forces=True,
                                 fresh_distance=False)

    def world_state(self, world: int = 0) -> WorldState:
        """A host copy of one world's state (synchronises); consistent for every solver."""
        s = self.state
        if self.maximal_coordinates:
            newton.eval_ik(self.model, s, s.joint_q, s.joint_qd)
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

    # ------------------------------------------------------------------------------------ randomization
    def randomize(self, seed: int, *, enabled: bool = True) -> dict[str, np.ndarray]:
        """Draw each world's mass, friction and size from the actors' ``randomize`` sections (or restore).

        Returns the per-world scales drawn, by ``"actor.mass"``, ``"actor.friction"``, ``"actor.size"``.
        The model arrays are edited in place (a captured graph stays valid) and the solver notified.

        A resized free object is lifted at each reset by its size change from the nominal size (a world's
        ball of radius r starts at the observed height + r - r_nominal). The observation is taken as the
        nominal object: a world whose object is smaller or larger than nominal, which the planner cannot know,
        starts every rollout's object that much below or above its rest height.
        """
        rng = np.random.default_rng(seed)
        K = self.world_count
        nominal = self._nominal
        arrays = {name: value.copy() for name, value in nominal.items()}
        offsets = np.zeros((K, self.coords_per_world), dtype=np.float32)
        drawn = {}
        for actor in self.task.robots + self.task.objects:
            r = actor.randomize
            shapes = self._actor_shapes.get(actor.name, [])
            bodies = self._actor_bodies.get(actor.name, [])
            if not enabled:
                continue
            if r.mass > 0.0 and bodies:
                scale = rng.uniform(1.0 - r.mass, 1.0 + r.mass, K)
                drawn[f"{actor.name}.mass"] = scale
                for b in bodies:
                    idx = np.arange(K) * self.bodies_per_world + b
                    arrays["body_mass"][idx] *= scale
                    arrays["body_inv_mass"][idx] /= scale
                    arrays["body_inertia"][idx] *= scale[:, None, None]
                    arrays["body_inv_inertia"][idx] /= scale[:, None, None]
            if r.friction > 0.0 and shapes:
                scale = rng.uniform(1.0 - r.friction, 1.0 + r.friction, K)
                drawn[f"{actor.name}.friction"] = scale
                for s in shapes:
                    arrays["shape_material_mu"][np.arange(K) * self.shapes_per_world + s] *= scale
            if r.size_sigma > 0.0 and isinstance(actor, ObjectConfig) and shapes:
                s = shapes[0]
                idx = np.arange(K) * self.shapes_per_world + s
                base = nominal["shape_scale"][idx]
                noise = rng.normal(0.0, r.size_sigma, (K, 3))
                if actor.shape == "box":
                    noise *= 0.5  # sigma is on the full extent; shape_scale holds half extents
                elif actor.shape == "sphere":
                    noise[:, 1:] = noise[:, :1]
                else:
                    noise[:, 1] *= 0.5
                    noise[:, 2] = 0.0
                new = np.maximum(base + noise, 0.5 * base)
                arrays["shape_scale"][idx] = new
                ratio = (new / np.maximum(base, 1e-9)).max(axis=1)
                arrays["shape_collision_radius"][idx] = nominal["shape_collision_radius"][idx] * ratio
                drawn[f"{actor.name}.size"] = new
                if bodies and not actor.fixed:
                    # the object rests on the ground with its own half height; inertia follows the size
                    half_height = {"box": 2, "sphere": 0, "cylinder": 1}[actor.shape]
                    lift = new[:, half_height] - base[:, half_height]
                    offsets[:, self.coord_index(actor.name) + 2] = lift
                    b = bodies[0]
                    bidx = np.arange(K) * self.bodies_per_world + b
                    grow = (new / np.maximum(base, 1e-9)).mean(axis=1) ** 2
                    arrays["body_inertia"][bidx] *= grow[:, None, None]
                    arrays["body_inv_inertia"][bidx] /= grow[:, None, None]
        for name, value in arrays.items():
            getattr(self.model, name).assign(value)
        self.coord_offsets.assign(offsets)
        self.solver.notify_model_changed(newton.ModelFlags.BODY_INERTIAL_PROPERTIES | newton.ModelFlags.SHAPE_PROPERTIES)
        return drawn
