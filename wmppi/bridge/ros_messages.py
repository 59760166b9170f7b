"""ROS 2 messages in CDR (the encoding rmw_zenoh puts on the wire), by rosbags' type system and serializers.

The five message types the bridge speaks, their DDS type names (``sensor_msgs::msg::dds_::JointState_``) and their
RIHS01 type hashes (REP 2016), computed by rosbags from the ROS 2 Jazzy type descriptions (the same hash that
rosidl generates; tests/test_bridge_messages.py checks it against the value that rmw_zenoh's design document
shows for ``std_msgs/msg/String``).

Decoding never raises on bad input: :func:`decode` raises :class:`MessageError` for a truncated, malformed or
non-finite message, which the node counts and drops.
"""

from __future__ import annotations

import functools
import math

import numpy as np

__all__ = ["TYPES", "SHORT_NAMES", "MessageError", "dds_type_name", "type_hash", "encode", "decode", "stamp",
           "joint_state", "odometry", "pose_stamped", "twist", "float64_array", "yaw_of_quaternion"]

JOINT_STATE = "sensor_msgs/msg/JointState"
ODOMETRY = "nav_msgs/msg/Odometry"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
TWIST = "geometry_msgs/msg/Twist"
FLOAT64_ARRAY = "std_msgs/msg/Float64MultiArray"
TYPES = (JOINT_STATE, ODOMETRY, POSE_STAMPED, TWIST, FLOAT64_ARRAY)
SHORT_NAMES = {t.rsplit("/", 1)[1]: t for t in TYPES}
"""``"JointState"`` -> ``"sensor_msgs/msg/JointState"`` and so on."""


class MessageError(ValueError):
    """A payload that is not a valid message of the expected type."""


@functools.lru_cache(maxsize=1)
def _store():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def full_type_name(name: str) -> str:
    """``"Twist"`` or ``"geometry_msgs/msg/Twist"`` -> ``"geometry_msgs/msg/Twist"`` (one of :data:`TYPES`)."""
    full = SHORT_NAMES.get(name, name)
    if full not in TYPES:
        raise ValueError(f"unsupported message type {name!r} (supported: {', '.join(TYPES)})")
    return full


def dds_type_name(msgtype: str) -> str:
    """The DDS type name in key expressions: ``geometry_msgs/msg/Twist`` -> ``geometry_msgs::msg::dds_::Twist_``."""
    package, kind, name = msgtype.split("/")
    return f"{package}::{kind}::dds_::{name}_"


@functools.lru_cache(maxsize=None)
def type_hash(msgtype: str) -> str:
    """The RIHS01 type hash (``RIHS01_<64 hex digits>``) of a message type, from its Jazzy type description."""
    return _store().hash_rihs01(msgtype)


def encode(msg, msgtype: str) -> bytes:
    """CDR bytes (little-endian, with the 4-byte encapsulation header) of a rosbags message object."""
    return bytes(_store().serialize_cdr(msg, msgtype))


def _finite(values, what: str) -> np.ndarray:
    a = np.asarray(values, dtype=np.float64)
    if not np.all(np.isfinite(a)):
        raise MessageError(f"{what} holds NaN or infinite values")
    return a


def decode(payload: bytes, msgtype: str):
    """The message object of ``payload``; raises :class:`MessageError` if it is not a valid, finite ``msgtype``."""
    if len(payload) < 4 or payload[0] != 0 or payload[1] not in (0, 1):
        raise MessageError(f"not a CDR payload ({len(payload)} bytes)")
    try:
        msg = _store().deserialize_cdr(payload, msgtype)
    except Exception as e:  # rosbags raises SerdeError, struct.error, UnicodeDecodeError, ... on garbage
        raise MessageError(f"cannot decode a {msgtype}: {type(e).__name__}: {e}") from None
    if msgtype == JOINT_STATE:
        n = len(msg.name)  # ROS: each of position, velocity, effort is empty or has one value a name
        if any(len(a) not in (0, n) for a in (msg.position, msg.velocity, msg.effort)):
            raise MessageError(f"{msgtype}: {n} names but {len(msg.position)} positions, {len(msg.velocity)} "
                               f"velocities and {len(msg.effort)} efforts")
        _finite(msg.position, "position")
        _finite(msg.velocity, "velocity")
    elif msgtype == ODOMETRY:
        p, t = msg.pose.pose, msg.twist.twist
        _finite([p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y, p.orientation.z,
                 p.orientation.w, t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z],
                "odometry")
        _check_quaternion(p.orientation)
    elif msgtype == POSE_STAMPED:
        p = msg.pose
        _finite([p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y, p.orientation.z,
                 p.orientation.w], "pose")
        _check_quaternion(p.orientation)
    elif msgtype == TWIST:
        _finite([msg.linear.x, msg.linear.y, msg.linear.z, msg.angular.x, msg.angular.y, msg.angular.z], "twist")
    elif msgtype == FLOAT64_ARRAY:
        _finite(msg.data, "data")
    return msg


def _check_quaternion(q) -> None:
    norm = math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w)
    if abs(norm - 1.0) > 1e-2:
        raise MessageError(f"the orientation is not a unit quaternion (norm {norm:.4g})")


# ------------------------------------------------------------------------------------------------ constructors
def stamp(t: float):
    """A ``builtin_interfaces/msg/Time`` of ``t`` [s]."""
    T = _store().types["builtin_interfaces/msg/Time"]
    sec = math.floor(t)
    return T(sec=int(sec), nanosec=min(int(round((t - sec) * 1e9)), 999_999_999))


def _header(t: float, frame_id: str):
    return _store().types["std_msgs/msg/Header"](stamp=stamp(t), frame_id=frame_id)


def _pose(position, quaternion):
    ts = _store().types
    x, y, z = (float(v) for v in position)
    qx, qy, qz, qw = (float(v) for v in quaternion)
    return ts["geometry_msgs/msg/Pose"](position=ts["geometry_msgs/msg/Point"](x=x, y=y, z=z),
                                        orientation=ts["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw))


def _vector3(v):
    x, y, z = (float(c) for c in v)
    return _store().types["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)


def joint_state(names, position, velocity=(), *, t: float = 0.0, frame_id: str = ""):
    """A ``sensor_msgs/msg/JointState``: positions [m or rad], velocities [m/s or rad/s]."""
    return _store().types[JOINT_STATE](header=_header(t, frame_id), name=list(names),
                                       position=np.asarray(position, dtype=np.float64),
                                       velocity=np.asarray(velocity, dtype=np.float64),
                                       effort=np.zeros(0, dtype=np.float64))


def pose_stamped(position, quaternion, *, t: float = 0.0, frame_id: str = "world"):
    """A ``geometry_msgs/msg/PoseStamped``: position [m], quaternion xyzw."""
    return _store().types[POSE_STAMPED](header=_header(t, frame_id), pose=_pose(position, quaternion))


def twist(linear=(0.0, 0.0, 0.0), angular=(0.0, 0.0, 0.0)):
    """A ``geometry_msgs/msg/Twist``: linear [m/s], angular [rad/s]."""
    return _store().types[TWIST](linear=_vector3(linear), angular=_vector3(angular))


def odometry(position, quaternion, linear=(0.0, 0.0, 0.0), angular=(0.0, 0.0, 0.0), *, t: float = 0.0,
             frame_id: str = "odom", child_frame_id: str = "base_link"):
    """A ``nav_msgs/msg/Odometry``: the pose in ``frame_id``, the twist in ``child_frame_id`` (the body), as in ROS."""
    ts = _store().types
    pose = ts["geometry_msgs/msg/PoseWithCovariance"](pose=_pose(position, quaternion),
                                                       covariance=np.zeros(36, dtype=np.float64))
    tw = ts["geometry_msgs/msg/TwistWithCovariance"](twist=twist(linear, angular),
                                                      covariance=np.zeros(36, dtype=np.float64))
    return ts[ODOMETRY](header=_header(t, frame_id), child_frame_id=child_frame_id, pose=pose, twist=tw)


def float64_array(values):
    """A ``std_msgs/msg/Float64MultiArray`` with an empty layout (a flat vector)."""
    ts = _store().types
    return ts[FLOAT64_ARRAY](layout=ts["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0),
                             data=np.asarray(values, dtype=np.float64))


def yaw_of_quaternion(q) -> float:
    """Yaw (about Z) of a quaternion given as an object with x, y, z, w or an xyzw sequence [rad]."""
    x, y, z, w = (q.x, q.y, q.z, q.w) if hasattr(q, "w") else q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
