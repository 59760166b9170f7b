"""A subscription to one ROS 2 topic that keeps its latest valid message, and drops and counts the others."""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable

from wmppi.bridge import ros_messages as rm
from wmppi.bridge.rmw_zenoh import parse_topic_keyexpr

__all__ = ["Inbox", "DropLog"]


class DropLog:
    """Counts dropped messages by reason and warns at most once per ``interval`` [s] with the counts so far."""

    def __init__(self, *, interval: float = 5.0, stream=None, prefix: str = "wmppi"):
        self.counts: dict[str, int] = {}
        self.interval = interval
        self.stream = stream if stream is not None else sys.stderr
        self.prefix = prefix
        self._last = -float("inf")
        self._lock = threading.Lock()

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def drop(self, topic: str, reason: str) -> None:
        with self._lock:
            key = f"{topic}: {reason.split(':', 1)[0]}"
            self.counts[key] = self.counts.get(key, 0) + 1
            now = time.monotonic()
            if now - self._last >= self.interval:
                self._last = now
                print(f"{self.prefix}: dropped a message on {topic} ({reason}); {self.total} dropped so far",
                      file=self.stream, flush=True)


class Inbox:
    """Subscribes to ``topic`` (any type, to catch wrongly typed publishers); keeps the latest valid message.

    Attributes:
        message: the latest valid message (None before the first).
        arrival: ``time.perf_counter()`` when it arrived [s] (before decoding).
        received: valid messages so far.
    """

    def __init__(self, session, domain_id: int, topic: str, msgtype: str, drops: DropLog, *,
                 on_message: Callable[[Inbox], None] | None = None):
        self.topic, self.msgtype = topic, msgtype
        self.dds_name, self.hash = rm.dds_type_name(msgtype), rm.type_hash(msgtype)
        self.drops = drops
        self.message = None
        self.arrival = -float("inf")
        self.received = 0
        self._on_message = on_message
        self._lock = threading.Lock()
        self._sub = session.declare_subscriber(f"{int(domain_id)}/{topic.strip('/')}/*/*", self._callback)

    def _callback(self, sample) -> None:
        arrival = time.perf_counter()
        try:
            _, _, dds_name, type_hash = parse_topic_keyexpr(str(sample.key_expr))
            if dds_name != self.dds_name or type_hash != self.hash:
                self.drops.drop(self.topic, f"wrong type: {dds_name} {type_hash[:14]}..., expected {self.dds_name}")
                return
            msg = rm.decode(sample.payload.to_bytes(), self.msgtype)
        except (rm.MessageError, ValueError) as e:
            self.drops.drop(self.topic, f"malformed: {e}")
            return
        except Exception as e:  # never let a subscriber callback die on input
            self.drops.drop(self.topic, f"malformed: {type(e).__name__}: {e}")
            return
        with self._lock:
            self.message, self.arrival = msg, arrival
            self.received += 1
        if self._on_message is not None:
            self._on_message(self)

    def latest(self):
        """``(message, arrival)`` of the latest valid message."""
        with self._lock:
            return self.message, self.arrival

    def close(self) -> None:
        try:
            self._sub.undeclare()
        except Exception:  # already gone with its session
            pass
