"""One world's Newton scene from a task, and the names of its actors, links and joints resolved to indices.

:class:`SceneBuilder` is a base of :class:`wmppi.simulator.Simulator`: it adds the task's robot (from its URDF)
and objects to a ``newton.ModelBuilder``, then, once the worlds are replicated and the model is finalized,
resolves the pose's start state and the controls' actuator rows; its name lookups (``body_index``,
``contact_group``, ...) are the simulator's.
"""

from __future__ import annotations

import math

import newton
import numpy as np
import warp as wp

from wmppi.actors import DIFFERENTIAL_COMMANDS, OMNI_DOFS, ObjectConfig, RobotConfig
from wmppi.config import ConfigError
from wmppi.kernels import world_state
from wmppi.wheeled_base import add_ball_caster, align_axis_with_x, split_ball_casters

__all__ = ["SceneBuilder"]

# a control's mode -> the DOF's target mode (which actuator MuJoCo installs; the other solvers use the gains)
_TARGET_MODES = {"velocity": newton.JointTargetMode.VELOCITY, "position": newton.JointTargetMode.POSITION,
                 "effort": newton.JointTargetMode.EFFORT}


def _quat_yaw(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))


class SceneBuilder:
    """Building one world of ``self.task`` in ``self.pose`` and looking up its names (a base of ``Simulator``,
    which sets ``task``, ``pose``, ``world_count``, ``device`` and ``model``)."""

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
                      collapse_fixed_joints=robot.collapse_fixed_joints, enable_self_collisions=robot.self_collision)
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
        # the URDF's joints with a DOF: the base's own joint (fixed_base, the planar or free joint) is not the
        # URDF's, and a fixed joint has no DOF
        from wmppi.check import joint_types

        self._urdf_joint_types = joint_types(path)
        self._driven_joints = [name for name, j in self._robot_joints.items()
                               if name in self._urdf_joint_types and sum(b.joint_dof_dim[j]) > 0]
        r = self.task.robots.index(robot)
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
            j = self._control_joint(path, robot, c.joint, f"robots[{r}].controls[{i}].joint")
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

    def _control_joint(self, path, robot: RobotConfig, name: str, field: str) -> int:
        """The joint of a control: a URDF joint with a DOF (the rule and the message of ``wmppi check``)."""
        if name not in self._driven_joints:
            from wmppi.check import not_driven_error

            raise ConfigError(not_driven_error(self.task.source, field, name, types=self._urdf_joint_types,
                                               driven=self._driven_joints, base=robot.base))
        return self._robot_joints[name]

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

    def _resolve(self, world: newton.ModelBuilder) -> tuple[np.ndarray, np.ndarray]:
        """Index the finalized model by world and the controls' actuator rows; the observed state of the pose
        (``joint_q``, ``joint_qd`` of one world)."""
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
        starts = [(f"robots.initial_joints.{n}", n, v) for n, v in robot.initial_joints.items()]
        starts += [(f"poses.{self.pose_name}.joints.{n}", n, v) for n, v in self.pose.joints.items()]  # over them
        for field, name, value in starts:
            jj = self._joint_index(name, field)
            q[world.joint_q_start[jj]] = value
        x, y, yaw = self.pose.actors.get(robot.name, (0.0, 0.0, 0.0))
        j = self._actor_root_joint[robot.name]
        q0 = world.joint_q_start[j]
        if robot.base == "omnidirectional":
            q[q0:q0 + 3] = (x, y, yaw)
        elif robot.base in ("floating", "differential"):
            q[q0:q0 + 2] = (x, y)
            q[q0 + 3:q0 + 7] = _quat_yaw(yaw)
        initial = (q, qd)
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
                jj = self._robot_joints[c.joint]  # checked when the world was built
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
        return initial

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
