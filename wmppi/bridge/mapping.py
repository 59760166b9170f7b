"""Which ROS 2 topics carry the task's state and command, and how a state or command maps onto messages.

A state topic is ``[ACTOR=]TOPIC[:TYPE]``: the robot (default actor) as ``JointState`` (the base's planar joints
``base_x``, ``base_y``, ``base_yaw`` by name) or ``Odometry``; a free object as ``PoseStamped`` (default) or
``Odometry``. The command topic is ``TOPIC[:TYPE]``: ``Twist`` for a mobile base (default), ``Float64MultiArray``
or ``JointState`` (velocities) for the control vector in the task's order. The same file can hold them::

    domain_id: 0
    state: [/joint_states, box=/box/pose]
    command: /cmd_vel:Twist

Frames: poses are in the world (the task's) frame; a Twist is in the robot's body frame (ROS's ``cmd_vel``
convention), so an omnidirectional base's world-frame velocity controls are rotated by the observed yaw; an
Odometry's twist is in its child (body) frame.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from wmppi.bridge import ros_messages as rm
from wmppi.config import ConfigError
from wmppi.simulator import WorldState

__all__ = ["TopicSpec", "BridgeMapping", "StateLayout", "CommandMap", "parse_topic_spec", "load_mapping"]

OMNI = ("base_x", "base_y", "base_yaw")


@dataclasses.dataclass(frozen=True)
class TopicSpec:
    """One topic: its name (``/joint_states``), full message type and the actor it describes."""

    topic: str
    msgtype: str
    actor: str


def parse_topic_spec(spec: str, *, robot: str, default_type: str | None = None, field: str = "--state") -> TopicSpec:
    """``[ACTOR=]TOPIC[:TYPE]`` -> :class:`TopicSpec` (the actor defaults to the robot)."""
    text = str(spec).strip()
    actor, _, rest = text.rpartition("=") if "=" in text else ("", "", text)
    topic, _, kind = rest.partition(":")
    actor = actor or robot
    if not topic.startswith("/") or len(topic) < 2:
        raise ConfigError(f"{field} {spec!r}: the topic must be an absolute ROS 2 name such as /joint_states")
    if not kind:
        kind = default_type or ("JointState" if actor == robot else "PoseStamped")
    try:
        msgtype = rm.full_type_name(kind)
    except ValueError as e:
        raise ConfigError(f"{field} {spec!r}: {e}") from None
    return TopicSpec(topic, msgtype, actor)


@dataclasses.dataclass(frozen=True)
class BridgeMapping:
    """The topics of a task: ``state`` (the robot's first: its arrival triggers planning) and ``command``."""

    state: tuple[TopicSpec, ...]
    command: TopicSpec
    domain_id: int = 0

    @classmethod
    def for_task(cls, task, *, state=None, command=None, domain_id: int = 0) -> BridgeMapping:
        """The mapping from CLI-style specs; missing ones default to ``/joint_states`` for the robot,
        ``/<object>/pose`` for every free object and ``/cmd_vel`` for the command."""
        robot = task.robot
        free = [o.name for o in task.objects if not o.fixed and not o.goal_marker]
        specs = [parse_topic_spec(s, robot=robot.name) for s in (state or [])]
        given = {s.actor for s in specs}
        for name in given - {robot.name} - set(free):
            raise ConfigError(f"--state: {name!r} is not a free actor of {task.name} "
                              f"(actors with a state: {', '.join([robot.name] + free)})")
        if robot.name not in given:
            specs.insert(0, TopicSpec("/joint_states", rm.JOINT_STATE, robot.name))
        for name in free:
            if name not in given:
                specs.append(TopicSpec(f"/{name}/pose", rm.POSE_STAMPED, name))
        specs.sort(key=lambda s: s.actor != robot.name)  # the robot's topic first
        if len({s.actor for s in specs}) != len(specs):
            raise ConfigError("--state: one topic per actor")
        base = robot.base in ("omnidirectional", "differential")
        cmd = parse_topic_spec(command or "/cmd_vel", robot=robot.name, field="--command",
                               default_type="Twist" if base else "Float64MultiArray")
        if cmd.msgtype not in (rm.TWIST, rm.FLOAT64_ARRAY, rm.JOINT_STATE):
            raise ConfigError(f"--command {command!r}: a command is a Twist, Float64MultiArray or JointState")
        if cmd.msgtype == rm.TWIST and not base:
            raise ConfigError(f"--command {command!r}: a Twist commands a mobile base; {robot.name} has base "
                              f"{robot.base!r} (use Float64MultiArray)")
        for s in specs:
            if s.actor == robot.name and s.msgtype not in (rm.JOINT_STATE, rm.ODOMETRY):
                raise ConfigError(f"--state {s.topic}: the robot's state is a JointState or an Odometry")
            if s.actor == robot.name and s.msgtype == rm.JOINT_STATE and robot.base != "omnidirectional":
                raise ConfigError(f"--state {s.topic}: a {robot.base!r} base is observed by an Odometry "
                                  f"(e.g. --state /odom:Odometry)")
            if s.actor != robot.name and s.msgtype not in (rm.POSE_STAMPED, rm.ODOMETRY):
                raise ConfigError(f"--state {s.topic}: an object's state is a PoseStamped or an Odometry")
        if robot.base not in ("omnidirectional", "differential"):
            raise ConfigError(f"the ROS 2 bridge drives mobile bases (omnidirectional, differential); "
                              f"{task.name}'s robot has base {robot.base!r}")
        return cls(tuple(specs), cmd, int(domain_id))


def load_mapping(path: str, task, *, state=None, command=None, domain_id=None) -> BridgeMapping:
    """A mapping file (YAML: ``domain_id``, ``state``, ``command``); CLI values given replace the file's."""
    import yaml

    try:
        data = yaml.safe_load(Path(path).read_text()) or {}
    except (OSError, yaml.YAMLError) as e:
        raise ConfigError(f"--mapping {path}: {e}") from None
    if not isinstance(data, dict) or set(data) - {"domain_id", "state", "command"}:
        raise ConfigError(f"{path}: a mapping has the fields domain_id, state, command only")
    file_state = data.get("state") or []
    if not isinstance(file_state, list):
        raise ConfigError(f"{path}: field 'state' must be a list of [ACTOR=]TOPIC[:TYPE]")
    did = data.get("domain_id", 0) if domain_id is None else domain_id
    if not isinstance(did, int) or not 0 <= did <= 232:
        raise ConfigError(f"{path}: field 'domain_id' must be an integer in 0..232, got {did!r}")
    return BridgeMapping.for_task(task, state=state or file_state, command=command or data.get("command"),
                                  domain_id=did)


def _quat_of_yaw(yaw: float):
    return (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))


def _rotate(x: float, y: float, yaw: float) -> tuple[float, float]:
    c, s = math.cos(yaw), math.sin(yaw)
    return c * x - s * y, s * x + c * y


class StateLayout:
    """Where each actor lives in a :class:`~wmppi.simulator.WorldState`, and its conversion to and from messages.

    Args:
        task: the task.
        sim: the simulator of a planner or world of the task (``coord_index``, ``dof_index``, ``initial_state``).
    """

    def __init__(self, task, sim):
        self.task = task
        self.robot = task.robot.name
        self.base = task.robot.base
        self.template = sim.initial_state.copy()
        self.coord = {a: sim.coord_index(a) for a in self._actors(task)}
        self.dof = {a: sim.dof_index(a) for a in self._actors(task)}

    @staticmethod
    def _actors(task):
        return [task.robot.name] + [o.name for o in task.objects if not o.fixed and not o.goal_marker]

    def robot_yaw(self, state: WorldState) -> float:
        """The robot base's yaw in a state [rad]."""
        c = self.coord[self.robot]
        if self.base == "omnidirectional":
            return float(state.joint_q[c + 2])
        return rm.yaw_of_quaternion(state.joint_q[c + 3:c + 7])

    def assemble(self, messages: dict) -> WorldState:
        """The state of ``{actor: (msgtype, message)}`` (all actors of the layout); unobserved coordinates (wheel
        angles) keep the template's; object velocities are zero unless an Odometry gives them."""
        q, qd = self.template.joint_q.copy(), np.zeros_like(self.template.joint_qd)
        for actor, (msgtype, msg) in messages.items():
            c, d = self.coord[actor], self.dof[actor]
            if actor == self.robot and self.base == "omnidirectional":
                if msgtype == rm.JOINT_STATE:
                    names = list(msg.name)
                    try:
                        idx = [names.index(j) for j in OMNI]
                    except ValueError:
                        raise rm.MessageError(f"the JointState lacks a joint of {', '.join(OMNI)} "
                                              f"(has {', '.join(names)})") from None
                    if len(msg.position) == 0:
                        raise rm.MessageError("the robot's JointState has no positions")
                    q[c:c + 3] = np.asarray(msg.position)[idx]
                    if len(msg.velocity):
                        qd[d:d + 3] = np.asarray(msg.velocity)[idx]
                else:  # Odometry: the twist is in the body frame
                    p, t = msg.pose.pose, msg.twist.twist
                    yaw = rm.yaw_of_quaternion(p.orientation)
                    q[c:c + 3] = (p.position.x, p.position.y, yaw)
                    qd[d:d + 3] = (*_rotate(t.linear.x, t.linear.y, yaw), t.angular.z)
                continue
            if msgtype == rm.POSE_STAMPED:
                p = msg.pose
            else:
                p = msg.pose.pose
            o = p.orientation
            q[c:c + 7] = (p.position.x, p.position.y, p.position.z, o.x, o.y, o.z, o.w)
            if msgtype == rm.ODOMETRY:
                t = msg.twist.twist
                yaw = rm.yaw_of_quaternion(o)
                qd[d:d + 6] = (*_rotate(t.linear.x, t.linear.y, yaw), t.linear.z,
                               *_rotate(t.angular.x, t.angular.y, yaw), t.angular.z)
        return WorldState(q, qd)

    def messages(self, state: WorldState, specs, *, t: float) -> list:
        """``[(spec, message)]`` of a state, for each state topic (the simulated robot's side)."""
        out = []
        for spec in specs:
            c, d = self.coord[spec.actor], self.dof[spec.actor]
            q, qd = state.joint_q, state.joint_qd
            if spec.actor == self.robot and self.base == "omnidirectional":
                if spec.msgtype == rm.JOINT_STATE:
                    msg = rm.joint_state(OMNI, q[c:c + 3], qd[d:d + 3], t=t)
                else:
                    yaw = float(q[c + 2])
                    vx, vy = _rotate(qd[d], qd[d + 1], -yaw)
                    msg = rm.odometry((q[c], q[c + 1], 0.0), _quat_of_yaw(yaw), (vx, vy, 0.0), (0.0, 0.0, qd[d + 2]),
                                      t=t)
            elif spec.msgtype == rm.POSE_STAMPED:
                msg = rm.pose_stamped(q[c:c + 3], q[c + 3:c + 7], t=t)
            else:
                yaw = rm.yaw_of_quaternion(q[c + 3:c + 7])
                vx, vy = _rotate(qd[d], qd[d + 1], -yaw)
                wx, wy = _rotate(qd[d + 3], qd[d + 4], -yaw)
                msg = rm.odometry(q[c:c + 3], q[c + 3:c + 7], (vx, vy, qd[d + 2]), (wx, wy, qd[d + 5]), t=t)
            out.append((spec, msg))
        return out


class CommandMap:
    """The control vector (the task's controls, in their order and units) as a command message and back.

    Every command leaving :meth:`to_message` is clamped to the controls' ``[lower, upper]``; a non-finite one
    becomes the stop command (zeros).
    """

    def __init__(self, task, spec: TopicSpec):
        self.spec = spec
        self.base = task.robot.base
        self.joints = [c.joint for c in task.robot.controls]
        self.lower = np.array([c.lower for c in task.robot.controls], dtype=np.float64)
        self.upper = np.array([c.upper for c in task.robot.controls], dtype=np.float64)
        self.nu = len(self.joints)
        if spec.msgtype == rm.TWIST:
            want = OMNI if self.base == "omnidirectional" else ("v", "omega")
            extra = set(self.joints) - set(want)
            if extra:
                raise ConfigError(f"--command {spec.topic}: a Twist carries {', '.join(want)}; the task's controls "
                                  f"also have {', '.join(sorted(extra))} (use Float64MultiArray)")

    def clamp(self, u) -> np.ndarray:
        """``u`` within the controls' limits; zeros if it holds NaN or infinite values or has the wrong size."""
        u = np.asarray(u, dtype=np.float64).reshape(-1)
        if u.shape != (self.nu,) or not np.all(np.isfinite(u)):
            return np.zeros(self.nu)
        return np.clip(u, self.lower, self.upper)

    def _get(self, u, joint) -> float:
        return float(u[self.joints.index(joint)]) if joint in self.joints else 0.0

    def to_message(self, u, *, yaw: float = 0.0):
        """The command message of ``u`` (clamped); ``yaw`` [rad] turns an omnidirectional base's world-frame
        velocities into the body-frame Twist."""
        u = self.clamp(u)
        if self.spec.msgtype == rm.TWIST:
            if self.base == "omnidirectional":
                vx, vy = _rotate(self._get(u, "base_x"), self._get(u, "base_y"), -yaw)
                return rm.twist((vx, vy, 0.0), (0.0, 0.0, self._get(u, "base_yaw")))
            return rm.twist((self._get(u, "v"), 0.0, 0.0), (0.0, 0.0, self._get(u, "omega")))
        if self.spec.msgtype == rm.FLOAT64_ARRAY:
            return rm.float64_array(u)
        return rm.joint_state(self.joints, np.zeros(0), u)

    def stop_message(self):
        """The stop command: zero velocities."""
        return self.to_message(np.zeros(self.nu))

    def from_message(self, msg, *, yaw: float = 0.0) -> np.ndarray:
        """The control vector of a command message (the robot's side; not clamped, the world clamps)."""
        if self.spec.msgtype == rm.TWIST:
            values = {"v": msg.linear.x, "omega": msg.angular.z, "base_yaw": msg.angular.z}
            values["base_x"], values["base_y"] = _rotate(msg.linear.x, msg.linear.y, yaw)
            return np.array([values[j] for j in self.joints])
        if self.spec.msgtype == rm.FLOAT64_ARRAY:
            data = np.asarray(msg.data, dtype=np.float64)
            if data.shape != (self.nu,):
                raise rm.MessageError(f"the command has {data.shape[0]} values, the task {self.nu} controls")
            return data
        names = list(msg.name)
        try:
            return np.array([msg.velocity[names.index(j)] for j in self.joints], dtype=np.float64)
        except (ValueError, IndexError):
            raise rm.MessageError(f"the JointState command lacks a velocity of {', '.join(self.joints)}") from None
