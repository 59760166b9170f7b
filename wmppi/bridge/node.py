"""``wmppi serve``: the planner as a ROS 2 node over Zenoh.

It subscribes to the robot's and the objects' state topics, plans when the robot's state arrives (one MPPI
iteration on the latest state of every topic), and publishes the command, clamped to the task's control limits.
A watchdog publishes the stop command (zeros) every control period while a state topic has had no message for
``watchdog`` [s] (default two control periods; counted from its last message, or from the last command when that is
later, so that planning slower than the robot's period is not taken for a lost robot): the plan is never replayed
on stale state, each command answers a robot state that arrived after the previous one. Malformed, truncated or
wrongly typed messages are dropped and counted. SIGINT or SIGTERM ends the node with a final stop command.
"""

from __future__ import annotations

import json
import signal
import sys
import threading
import time

import numpy as np

from wmppi.bridge import ros_messages as rm
from wmppi.bridge.inbox import DropLog, Inbox
from wmppi.bridge.mapping import BridgeMapping, CommandMap, StateLayout
from wmppi.bridge.rmw_zenoh import DEFAULT_ENDPOINT, RosPublisher, entity_token, node_token

__all__ = ["PlannerNode", "NodeStats", "run"]


class NodeStats:
    """What a node did: commands planned and stop commands sent, drops, and per-command timings [s]."""

    def __init__(self):
        self.commands = 0
        self.stops = 0
        self.latencies: list[float] = []
        self.plan_times: list[float] = []
        self.wakes: list[float] = []  # from the state's arrival (Zenoh's callback) to the planning thread's wake-up
        self.assembly: list[float] = []  # from the wake-up to the planner's start (freshness, state assembly)
        self.publication: list[float] = []  # from the planner's end to the put (clamp, rotation, CDR encoding)
        self.puts: list[float] = []  # Zenoh's put, until it returns

    def summary(self, drops: DropLog) -> dict:
        def pct(a, p):
            return float(np.percentile(a, p)) * 1e3 if a else None

        return {"commands": self.commands, "stops": self.stops, "dropped": drops.total, "drops": dict(drops.counts),
                "latency_ms_p50": pct(self.latencies, 50), "latency_ms_p99": pct(self.latencies, 99),
                "plan_ms_p50": pct(self.plan_times, 50), "plan_ms_p99": pct(self.plan_times, 99),
                "overhead_ms_p50": pct([a - b for a, b in zip(self.latencies, self.plan_times)], 50),
                "overhead_ms_p99": pct([a - b for a, b in zip(self.latencies, self.plan_times)], 99),
                "wake_ms_p50": pct(self.wakes, 50), "wake_ms_p99": pct(self.wakes, 99),
                "assembly_ms_p50": pct(self.assembly, 50), "assembly_ms_p99": pct(self.assembly, 99),
                "publication_ms_p50": pct(self.publication, 50), "publication_ms_p99": pct(self.publication, 99),
                "put_ms_p50": pct(self.puts, 50), "put_ms_p99": pct(self.puts, 99),
                "latencies_s": list(self.latencies), "plan_times_s": list(self.plan_times),
                "wakes_s": list(self.wakes)}


class PlannerNode:
    """Plans on the state that arrives over Zenoh and publishes the command.

    Args:
        task: the task.
        planner: anything with ``compute_action(WorldState) -> (nu,)`` (a :class:`~wmppi.planner.Planner`).
        layout: the state layout (:class:`~wmppi.bridge.mapping.StateLayout`).
        mapping: the topics.
        session: an open Zenoh session.
        rate: the control rate [Hz]; the watchdog's period.
        watchdog: the age beyond which a state topic is stale [s] (default two control periods).
        name: the ROS 2 node name of the liveliness token.
        stream: where warnings go (default stderr).
    """

    def __init__(self, task, planner, layout: StateLayout, mapping: BridgeMapping, session, *, rate: float,
                 watchdog: float | None = None, name: str = "wmppi_planner", stream=None):
        if not rate > 0:
            raise ValueError(f"--rate must be > 0 Hz, got {rate}")
        self.task, self.planner, self.layout, self.mapping = task, planner, layout, mapping
        self.period = 1.0 / rate
        self.watchdog = 2.0 * self.period if watchdog is None else float(watchdog)
        if not self.watchdog > 0:
            raise ValueError(f"--watchdog must be > 0 s, got {watchdog}")
        self.command_map = CommandMap(task, mapping.command)
        self.stats = NodeStats()
        self.drops = DropLog(stream=stream)
        self.stream = stream if stream is not None else sys.stderr
        self.stale = True
        self._wake = threading.Event()
        self._stop = threading.Event()
        zid = str(session.info.zid())
        self._tokens = [session.liveliness().declare_token(node_token(mapping.domain_id, zid, 0, name))]
        trigger = mapping.state[0].topic
        self.inboxes = [Inbox(session, mapping.domain_id, s.topic, s.msgtype, self.drops,
                              on_message=self._woken if s.topic == trigger else None) for s in mapping.state]
        for i, s in enumerate(mapping.state):
            self._tokens.append(session.liveliness().declare_token(
                entity_token(mapping.domain_id, zid, 0, 100 + i, "MS", name, s.topic, s.msgtype)))
        self.publisher = RosPublisher(session, mapping.domain_id, mapping.command.topic, mapping.command.msgtype,
                                      node=name)
        self._last_stop = -float("inf")
        self._handled = -float("inf")  # arrival time of the last trigger message planned on
        self._last_command = -float("inf")  # when the last planned command was published

    def _woken(self, _inbox) -> None:
        self._wake.set()

    def stop(self) -> None:
        """Ask :meth:`spin` to return (thread- and signal-safe)."""
        self._stop.set()
        self._wake.set()

    def publish_stop(self) -> None:
        self.publisher.publish(self.command_map.stop_message())
        self.stats.stops += 1

    def spin_once(self, timeout: float) -> None:
        """Wait up to ``timeout`` [s] for the robot's state; plan and publish, or publish the stop command."""
        self._wake.wait(timeout)
        self._wake.clear()
        now = time.perf_counter()  # the main thread runs again: (now - arrival) is the wake-up latency
        latest = [inbox.latest() for inbox in self.inboxes]
        # a topic is stale when nothing came on it within the watchdog, counted from its last message or from the
        # last command if later (a robot that answers commands is not stale while the node was planning)
        fresh = all(now - max(arrival, self._last_command) <= self.watchdog for _, arrival in latest)
        trigger_arrival = latest[0][1]
        if fresh and trigger_arrival > self._handled:
            self._handled = trigger_arrival
            try:
                state = self.layout.assemble({s.actor: (s.msgtype, msg) for s, (msg, _) in
                                              zip(self.mapping.state, latest)})
                yaw = self.layout.robot_yaw(state)
            except (rm.MessageError, ValueError, IndexError) as e:
                self.drops.drop(self.mapping.state[0].topic, f"invalid state: {e}")
                self.stale = True  # stop until a valid state comes
            else:
                t0 = time.perf_counter()
                try:
                    u = self.planner.compute_action(state)
                except (ValueError, FloatingPointError) as e:  # a state the planner refuses: stop, keep running
                    self.drops.drop(self.mapping.state[0].topic, f"state refused by the planner: {e}")
                    self.stale = True
                else:
                    t1 = time.perf_counter()
                    payload = rm.encode(self.command_map.to_message(u, yaw=yaw), self.mapping.command.msgtype)
                    t_put = time.perf_counter()
                    self.publisher.put(payload)
                    t2 = time.perf_counter()
                    self.stats.puts.append(t2 - t_put)
                    self.stats.commands += 1
                    self.stats.plan_times.append(t1 - t0)
                    self.stats.latencies.append(t2 - trigger_arrival)
                    self.stats.wakes.append(now - trigger_arrival)
                    self.stats.assembly.append(t0 - now)
                    self.stats.publication.append(t_put - t1)
                    self._last_command = t2
                    if self.stale:
                        print(f"wmppi serve: state fresh on {', '.join(s.topic for s in self.mapping.state)}; "
                              f"planning", file=self.stream, flush=True)
                    self.stale = False
                    return
        if not fresh:
            if not self.stale:
                old = [s.topic for s, (_, a) in zip(self.mapping.state, latest)
                       if now - max(a, self._last_command) > self.watchdog]
                print(f"wmppi serve: no state on {', '.join(old)} for {self.watchdog * 1e3:.0f} ms: "
                      f"publishing the stop command", file=self.stream, flush=True)
            self.stale = True
        if self.stale and now - self._last_stop >= self.period - 1e-4:
            self._last_stop = now
            self.publish_stop()

    def spin(self, *, duration: float | None = None) -> None:
        """Run until :meth:`stop` (or for ``duration`` [s])."""
        end = None if duration is None else time.perf_counter() + duration
        while not self._stop.is_set() and (end is None or time.perf_counter() < end):
            wait = self.period
            if not self.stale:  # wake when the watchdog would expire
                oldest = max(min(a for _, a in (i.latest() for i in self.inboxes)), self._last_command)
                wait = max(min(self.period, oldest + self.watchdog - time.perf_counter() + 1e-4), 1e-4)
            self.spin_once(wait)

    def close(self) -> None:
        """Publish the final stop command and withdraw the node from the graph."""
        self.publish_stop()
        time.sleep(0.05)  # let the stop command leave before the publisher goes
        for inbox in self.inboxes:
            inbox.close()
        self.publisher.close()
        for token in self._tokens:
            try:
                token.undeclare()
            except Exception:
                pass


def mapping_of(args, task) -> BridgeMapping:
    from wmppi.bridge.mapping import load_mapping

    if args.mapping is not None:
        return load_mapping(args.mapping, task, state=args.state, command=args.command, domain_id=args.domain_id)
    return BridgeMapping.for_task(task, state=args.state, command=args.command, domain_id=args.domain_id or 0)


_ARGUMENT_NAMES = {"runs": "--runs", "samples": "--samples", "max_time": "--max-time", "poses": "--pose"}
"""The command-line names of :func:`wmppi.evaluation.check_arguments`' arguments (``wmppi serve``, ``sim-robot``)."""


def install_stop_handlers(stop) -> None:
    """SIGINT and SIGTERM call ``stop()`` (the loop then ends cleanly) instead of raising mid-step."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop())


def run(args) -> int:
    from wmppi.bridge import require

    try:
        require("wmppi serve")
    except ImportError as e:
        print(f"wmppi: {e}", file=sys.stderr)
        return 2
    from wmppi.bridge.rmw_zenoh import open_session
    from wmppi.cli import device_argument
    from wmppi.config import ConfigError
    from wmppi.evaluation import check_arguments
    from wmppi.planner import Planner
    from wmppi.task import load_task

    try:
        task = load_task(args.task)
        mapping = mapping_of(args, task)
        # the same rules as wmppi run's: --samples >= 2, a known --pose, a device that exists
        check_arguments(task, None if args.pose is None else [args.pose], 1, args.samples, None, _ARGUMENT_NAMES)
        rate = args.rate if args.rate is not None else 1.0 / task.simulation.dt
        device = device_argument(args.device)
        listen = args.listen if args.listen is not None else (None if args.zenoh else [DEFAULT_ENDPOINT])
        session = open_session(config_file=args.zenoh, listen=listen, connect=args.connect)
    except (ConfigError, ValueError, RuntimeError) as e:
        print(f"wmppi: {e}", file=sys.stderr)
        return 2
    node = None
    try:
        planner = Planner(task, pose=args.pose, samples=args.samples, seed=args.seed, device=device)
        node = PlannerNode(task, planner, StateLayout(task, planner.sim), mapping, session, rate=rate,
                           watchdog=args.watchdog)
        install_stop_handlers(node.stop)
        print(f"wmppi serve {task.name} on {device.alias}, K={planner.config.samples}, {rate:g} Hz, watchdog "
              f"{node.watchdog * 1e3:.0f} ms; state {', '.join(s.topic for s in mapping.state)}; command "
              f"{mapping.command.topic} ({mapping.command.msgtype}); domain {mapping.domain_id}", flush=True)
        node.spin()
    except ValueError as e:
        print(f"wmppi: {e}", file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.close()
            summary = node.stats.summary(node.drops)
            print(f"wmppi serve: stopped; {summary['commands']} commands, {summary['stops']} stop commands, "
                  f"{summary['dropped']} messages dropped", flush=True)
            if args.stats:
                with open(args.stats, "w") as f:
                    json.dump(summary, f, indent=1)
        session.close()
    return 0
