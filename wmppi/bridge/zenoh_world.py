"""A :class:`~wmppi.world.World` over Zenoh: the Python API drives a ROS 2 robot with the loop that drives a simulation.

``observe`` assembles the latest state of every state topic, ``apply`` publishes the command (clamped), ``advance``
waits for the robot's next state (one control period on a real-time robot)::

    world = ZenohWorld(task, connect=["tcp/localhost:7447"])
    result = run_episode(task, world=world, samples=128)
"""

from __future__ import annotations

import threading
import time

import numpy as np

from wmppi.bridge.inbox import DropLog, Inbox
from wmppi.bridge.mapping import BridgeMapping, CommandMap, StateLayout
from wmppi.bridge.rmw_zenoh import RosPublisher, open_session
from wmppi.simulator import WorldState

__all__ = ["ZenohWorld"]


class ZenohWorld:
    """The robot behind ROS 2 topics, as a world.

    Args:
        task: the task.
        mapping: the topics (default: :meth:`BridgeMapping.for_task`'s defaults).
        session: an open Zenoh session (default: one opened from ``config_file``, ``listen``, ``connect``).
        layout: the state layout (default: from a one-world simulation of the task, built once).
        pose: the problem configuration (for the default layout).
        timeout: how long :meth:`observe` and :meth:`advance` wait for state before raising ``TimeoutError`` [s].
    """

    def __init__(self, task, *, mapping: BridgeMapping | None = None, session=None, layout: StateLayout | None = None,
                 pose: str | None = None, timeout: float = 5.0, config_file: str | None = None,
                 listen: list[str] | None = None, connect: list[str] | None = None):
        from wmppi.bridge import require

        require("ZenohWorld")
        self.task = task
        self.mapping = mapping or BridgeMapping.for_task(task)
        if layout is None:
            from wmppi.world import SimulatedWorld

            world = SimulatedWorld(task, pose=pose, randomize=False, capture=False, device="cpu")
            layout = StateLayout(task, world.sim)
        self.layout = layout
        self._own_session = session is None
        self.session = session if session is not None else open_session(config_file=config_file, listen=listen,
                                                                         connect=connect)
        self.timeout = timeout
        self.time = 0.0
        self._t0 = None
        self.touched_forbidden = False
        self.drops = DropLog(prefix="ZenohWorld")
        self.command_map = CommandMap(task, self.mapping.command)
        self._new = threading.Condition()
        self._count = 0
        trigger = self.mapping.state[0].topic
        self.inboxes = [Inbox(self.session, self.mapping.domain_id, s.topic, s.msgtype, self.drops,
                              on_message=self._arrived if s.topic == trigger else None) for s in self.mapping.state]
        self.publisher = RosPublisher(self.session, self.mapping.domain_id, self.mapping.command.topic,
                                      self.mapping.command.msgtype, node="wmppi_zenoh_world")
        self._state = None

    def _arrived(self, _inbox) -> None:
        with self._new:
            self._count += 1
            self._new.notify_all()

    def _wait(self, until) -> None:
        with self._new:
            if not self._new.wait_for(until, timeout=self.timeout):
                missing = [i.topic for i in self.inboxes if i.message is None]
                raise TimeoutError(f"ZenohWorld: no state within {self.timeout} s"
                                   f"{' on ' + ', '.join(missing) if missing else ''}")

    def observe(self) -> WorldState:
        self._wait(lambda: all(i.message is not None for i in self.inboxes))
        self._state = self.layout.assemble({s.actor: (s.msgtype, i.latest()[0])
                                            for s, i in zip(self.mapping.state, self.inboxes)})
        if self._t0 is None:
            self._t0 = time.perf_counter()
        return self._state

    def apply(self, command) -> None:
        yaw = self.layout.robot_yaw(self._state) if self._state is not None else 0.0
        self._sent = self._count
        self.publisher.publish(self.command_map.to_message(np.asarray(command, dtype=np.float64), yaw=yaw))

    def advance(self) -> None:
        """Wait for the robot's next state message (the robot advances on its own clock)."""
        sent = getattr(self, "_sent", self._count)
        self._wait(lambda: self._count > sent)
        self.time += self.task.simulation.dt

    @property
    def real_time_factor(self) -> float:
        wall = time.perf_counter() - self._t0 if self._t0 is not None else 0.0
        return self.time / wall if wall > 0 else float("inf")

    def pose_of(self, actor: str) -> np.ndarray:
        """``(7,)`` pose of a free object from its latest message: position [m], quaternion xyzw."""
        state = self.observe()
        c = self.layout.coord[actor]
        return np.asarray(state.joint_q[c:c + 7], dtype=np.float64).copy()

    def close(self) -> None:
        """Publish the stop command and leave."""
        self.publisher.publish(self.command_map.stop_message())
        time.sleep(0.05)
        for i in self.inboxes:
            i.close()
        self.publisher.close()
        if self._own_session:
            self.session.close()
