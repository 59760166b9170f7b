"""rmw_zenoh's wire format: key expressions, attachments, liveliness tokens, and the local-only session config.

Follows rmw_zenoh_cpp's ``docs/design.md`` and ``attachment_helpers.cpp`` (the Zenoh 1.x series of rmw_zenoh, the
one of ROS 2 Jazzy and later; docs/ros2.md says what could not be checked without ROS 2):

- data: ``<domain_id>/<fully qualified topic without its leading slash>/<DDS type name>/<RIHS01 type hash>``, e.g.
  ``0/cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_9c45...``;
- every sample carries an attachment, Zenoh's ext serialization of (sequence number: int64, source timestamp: int64
  [ns since the epoch], source GID: 16 bytes as a length-prefixed sequence);
- discovery: liveliness tokens ``@ros2_lv/<domain_id>/<session id>/<node id>/<entity id>/<kind>/<enclave>/
  <namespace>/<node name>[/<topic>/<type>/<hash>/<qos>]``, names mangled (``/`` -> ``%``, empty -> ``%``).
"""

from __future__ import annotations

import itertools
import json
import os
import struct
import threading
import time

from wmppi.bridge import ros_messages as rm

__all__ = ["DEFAULT_ENDPOINT", "Attachment", "topic_keyexpr", "parse_topic_keyexpr", "mangle", "node_token",
           "entity_token", "publisher_tokens_of", "default_config", "open_session", "RosPublisher", "QOS_DEFAULT"]

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7450"
"""Where ``wmppi serve`` listens and ``wmppi sim-robot`` connects unless told otherwise (loopback only)."""

QOS_DEFAULT = "::,10:,:,:,,"
"""rmw_zenoh's compact QoS of a default (reliable, volatile, keep last 10) endpoint."""


def _topic(topic: str) -> str:
    t = topic.strip("/")
    if not t or "//" in t or any(c in t for c in "*$?#"):
        raise ValueError(f"not a ROS 2 topic name: {topic!r}")
    return t


def topic_keyexpr(domain_id: int, topic: str, msgtype: str) -> str:
    """The key expression of a topic's data: ``0/cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_...``."""
    return f"{int(domain_id)}/{_topic(topic)}/{rm.dds_type_name(msgtype)}/{rm.type_hash(msgtype)}"


def parse_topic_keyexpr(key: str) -> tuple[int, str, str, str]:
    """``(domain_id, "/topic", dds type name, type hash)`` of a data key expression; ``ValueError`` if not one."""
    parts = str(key).split("/")
    if len(parts) < 4 or not parts[0].isdigit():
        raise ValueError(f"not an rmw_zenoh topic key expression: {key!r}")
    return int(parts[0]), "/" + "/".join(parts[1:-2]), parts[-2], parts[-1]


def mangle(name: str) -> str:
    """A name as liveliness tokens hold it: every ``/`` becomes ``%``; empty is ``%``."""
    return name.replace("/", "%") if name else "%"


def node_token(domain_id: int, zid: str, node_id: int, name: str, namespace: str = "") -> str:
    """The liveliness token of a node (kind ``NN``)."""
    return f"@ros2_lv/{int(domain_id)}/{zid}/{node_id}/{node_id}/NN/%/{mangle(namespace)}/{name}"


def entity_token(domain_id: int, zid: str, node_id: int, entity_id: int, kind: str, node: str, topic: str,
                 msgtype: str, *, namespace: str = "", qos: str = QOS_DEFAULT) -> str:
    """The liveliness token of a publisher (``MP``) or subscription (``MS``) of ``topic``."""
    if kind not in ("MP", "MS"):
        raise ValueError(f"entity kind must be MP or MS, got {kind!r}")
    return (f"@ros2_lv/{int(domain_id)}/{zid}/{node_id}/{entity_id}/{kind}/%/{mangle(namespace)}/{node}/"
            f"{mangle('/' + _topic(topic))}/{rm.dds_type_name(msgtype)}/{rm.type_hash(msgtype)}/{qos}")


def publisher_tokens_of(domain_id: int, topic: str) -> str:
    """A key expression matching the liveliness tokens of every publisher of ``topic`` (any type)."""
    return f"@ros2_lv/{int(domain_id)}/*/*/*/MP/*/*/*/{mangle('/' + _topic(topic))}/*/*/*"


class Attachment:
    """rmw_zenoh's per-sample attachment: sequence number, source timestamp [ns], 16-byte source GID."""

    __slots__ = ("sequence_number", "source_timestamp", "source_gid")

    def __init__(self, sequence_number: int, source_timestamp: int, source_gid: bytes):
        if len(source_gid) != 16:
            raise ValueError(f"the source GID must have 16 bytes, got {len(source_gid)}")
        self.sequence_number = int(sequence_number)
        self.source_timestamp = int(source_timestamp)
        self.source_gid = bytes(source_gid)

    def to_bytes(self) -> bytes:
        """Zenoh ext serialization: int64 LE, int64 LE, then the GID as a sequence (LEB128 length 16, 16 bytes)."""
        return struct.pack("<qqB", self.sequence_number, self.source_timestamp, 16) + self.source_gid

    @classmethod
    def from_bytes(cls, data: bytes) -> Attachment:
        data = bytes(data)
        if len(data) != 33 or data[16] != 16:
            raise ValueError(f"not an rmw_zenoh attachment ({len(data)} bytes)")
        seq, ts = struct.unpack_from("<qq", data)
        return cls(seq, ts, data[17:])


def default_config(*, listen: list[str] | None = None, connect: list[str] | None = None) -> dict:
    """A local-only Zenoh configuration: peer mode, multicast scouting off, only the given loopback endpoints.

    Connecting retries forever in the background (a peer that is not there yet, or that went away, is joined
    when it comes); gossip scouting is on, as rmw_zenoh's sessions have it, so that peers met through a router
    connect directly.
    """
    return {
        "mode": "peer",
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": True}},
        "listen": {"endpoints": list(listen or [])},
        "connect": {"endpoints": list(connect or []), "timeout_ms": -1, "exit_on_failure": False,
                    "retry": {"period_init_ms": 100, "period_max_ms": 1000, "period_increase_factor": 2}},
    }


def open_session(*, config_file: str | None = None, listen: list[str] | None = None,
                 connect: list[str] | None = None):
    """Open a Zenoh session: from a json5 file if given (``--zenoh``), else :func:`default_config`.

    ``listen``/``connect`` replace the endpoints of either.
    """
    import zenoh

    if config_file is not None:
        if not os.path.isfile(config_file):
            raise ValueError(f"--zenoh: no such file {config_file!r}")
        try:
            conf = zenoh.Config.from_file(config_file)
        except Exception as e:  # zenoh raises ZError with the parser's message
            raise ValueError(f"--zenoh {config_file}: {e}") from None
        if listen is not None:
            conf.insert_json5("listen/endpoints", json.dumps(list(listen)))
        if connect is not None:
            conf.insert_json5("connect/endpoints", json.dumps(list(connect)))
    else:
        conf = zenoh.Config.from_json5(json.dumps(default_config(listen=listen, connect=connect)))
    try:
        return zenoh.open(conf)
    except Exception as e:
        raise ValueError(f"cannot open the Zenoh session (listen {listen}, connect {connect}): {e}") from None


class RosPublisher:
    """A Zenoh publisher of one ROS 2 topic that attaches rmw_zenoh's sequence number, timestamp and GID."""

    _ids = itertools.count(10)

    def __init__(self, session, domain_id: int, topic: str, msgtype: str, *, node: str, node_id: int = 0):
        self.topic, self.msgtype = topic, msgtype
        self.key = topic_keyexpr(domain_id, topic, msgtype)
        self._pub = session.declare_publisher(self.key)
        zid = str(session.info.zid())
        entity = next(self._ids)
        self._gid = (bytes.fromhex(zid.rjust(32, "0"))[:8] + entity.to_bytes(8, "little"))[:16]
        self._token = session.liveliness().declare_token(
            entity_token(domain_id, zid, node_id, entity, "MP", node, topic, msgtype))
        self._seq = 0
        self._lock = threading.Lock()

    def publish(self, msg) -> None:
        """Encode (CDR) and put a message."""
        self.put(rm.encode(msg, self.msgtype))

    def put(self, payload: bytes) -> None:
        """Put an encoded message, with the next attachment."""
        with self._lock:
            self._seq += 1
            attachment = Attachment(self._seq, time.time_ns(), self._gid).to_bytes()
            self._pub.put(payload, attachment=attachment)

    def close(self) -> None:
        for entity in (self._token, self._pub):
            try:
                entity.undeclare()
            except Exception:  # already gone with its session
                pass
