"""``wmppi sim-robot``: a simulated world behind the robot's ROS 2 topics, in its own process as a robot would be.

Each control period it publishes the world's state on the state topics, applies the latest command (zeros when
none came within ``command_timeout``, as a robot's own watchdog would) and advances. Real time by default; with
``lockstep`` it waits, after publishing a state, for a command published after it (the planner's answer), so that
the closed loop matches ``wmppi run``'s whatever the planning time.
"""

from __future__ import annotations

import json
import sys
import threading
import time

import numpy as np

from wmppi.bridge import ros_messages as rm
from wmppi.bridge.inbox import DropLog, Inbox
from wmppi.bridge.mapping import BridgeMapping, CommandMap, StateLayout
from wmppi.bridge.rmw_zenoh import DEFAULT_ENDPOINT, RosPublisher, node_token

__all__ = ["SimRobot", "run"]


class SimRobot:
    """A world (:class:`~wmppi.world.SimulatedWorld`) behind the state and command topics.

    Args:
        task: the task.
        world: the world.
        layout: the state layout of the world's simulator.
        mapping: the topics.
        session: an open Zenoh session.
        rate: the control rate [Hz] (real time mode).
        lockstep: advance only when the command answering the last state has come.
        command_timeout: a command older than this is replaced by zeros [s] (default two control periods).
        pose: the problem configuration whose goal :meth:`run` checks (default: the task's).
    """

    def __init__(self, task, world, layout: StateLayout, mapping: BridgeMapping, session, *, rate: float,
                 lockstep: bool = False, command_timeout: float | None = None, pose: str | None = None,
                 name: str = "wmppi_sim_robot", stream=None):
        self.task, self.world, self.layout, self.mapping = task, world, layout, mapping
        self.pose = pose
        self.period = 1.0 / rate
        self.lockstep = lockstep
        self.command_timeout = 2.0 * self.period if command_timeout is None else command_timeout
        self.command_map = CommandMap(task, mapping.command)
        self.drops = DropLog(stream=stream, prefix="wmppi sim-robot")
        self.paused = threading.Event()
        self._stop = threading.Event()
        self._command = threading.Event()
        zid = str(session.info.zid())
        self._token = session.liveliness().declare_token(node_token(mapping.domain_id, zid, 0, name))
        self.publishers = [RosPublisher(session, mapping.domain_id, s.topic, s.msgtype, node=name)
                           for s in mapping.state]
        self.inbox = Inbox(session, mapping.domain_id, mapping.command.topic, mapping.command.msgtype, self.drops,
                           on_message=lambda _: self._command.set())
        self.commands_applied = 0
        self.nonzero_commands = 0

    def stop(self) -> None:
        self._stop.set()
        self._command.set()

    def publish_state(self) -> float:
        """Publish the world's state on every state topic; returns the time of publication (perf_counter) [s].

        The objects' poses go first and the robot's state last: the planner plans when the robot's state comes,
        with the objects' poses of the same instant.
        """
        state = self.world.observe()
        t = time.perf_counter()
        messages = self.layout.messages(state, self.mapping.state, t=self.world.time)
        for pub, (_, msg) in reversed(list(zip(self.publishers, messages))):
            pub.publish(msg)
        return t

    def _command_after(self, published: float) -> np.ndarray:
        """The latest command, zeros if it is older than ``command_timeout`` (or, in lockstep, older than the state)."""
        msg, arrival = self.inbox.latest()
        now = time.perf_counter()
        if msg is None or now - arrival > self.command_timeout or (self.lockstep and arrival < published):
            return np.zeros(self.command_map.nu)
        yaw = self.layout.robot_yaw(self.world.observe())
        try:
            return self.command_map.from_message(msg, yaw=yaw)
        except rm.MessageError as e:
            self.drops.drop(self.mapping.command.topic, f"malformed: {e}")
            return np.zeros(self.command_map.nu)

    def step(self) -> bool:
        """One control period; False if stopped before it completed."""
        t_next = time.perf_counter() + self.period
        self._command.clear()
        published = self.publish_state()
        if self.lockstep:
            while not self._stop.is_set():
                self._command.wait(0.05)
                self._command.clear()
                if self.inbox.latest()[1] >= published:
                    break
                if self.paused.is_set():
                    return True
        else:
            while not self._stop.is_set() and time.perf_counter() < t_next:
                time.sleep(max(min(t_next - time.perf_counter(), 0.01), 0.0))
        if self._stop.is_set():
            return False
        u = self._command_after(published)
        self.world.apply(u)
        self.world.advance()
        self.commands_applied += 1
        self.nonzero_commands += int(np.any(u != 0.0))
        return True

    def run(self, *, max_time: float | None = None, stop_on_success: bool = True, progress=None) -> dict:
        """Run until stopped, ``max_time`` of simulated time [s], or success (held for the task's hold time)."""
        from wmppi.episode import goal_errors, within_tolerance

        task, pose = self.task, self.pose
        actor = task.success.actor
        entered, success, time_to_goal = None, False, None
        t_wall = time.perf_counter()
        while not self._stop.is_set():
            if self.paused.is_set():
                time.sleep(0.01)
                continue
            if max_time is not None and self.world.time >= max_time - 1e-9:
                break
            if not self.step():
                break
            dist, yaw = goal_errors(task, pose, self.world.pose_of(actor))
            if progress is not None:
                progress(self.world.time, dist, yaw)
            if within_tolerance(task, dist, yaw) and not self.world.touched_forbidden:
                entered = self.world.time if entered is None else entered
                if self.world.time - entered >= task.success.hold_time - 1e-9:
                    success, time_to_goal = True, entered
                    if stop_on_success:
                        break
            else:
                entered = None
            if self.world.touched_forbidden:
                break
        dist, yaw = goal_errors(task, pose, self.world.pose_of(actor))
        return {"success": success, "time_to_goal": time_to_goal, "sim_time": self.world.time,
                "wall_time": time.perf_counter() - t_wall, "steps": self.commands_applied,
                "nonzero_commands": self.nonzero_commands, "final_distance": dist, "final_yaw_error": yaw,
                "touched_forbidden": bool(self.world.touched_forbidden), "dropped": self.drops.total}

    def close(self) -> None:
        self.inbox.close()
        for pub in self.publishers:
            pub.close()
        try:
            self._token.undeclare()
        except Exception:
            pass


def run(args) -> int:
    from wmppi.bridge import require

    try:
        require("wmppi sim-robot")
    except ImportError as e:
        print(f"wmppi: {e}", file=sys.stderr)
        return 2
    from wmppi.bridge.node import _ARGUMENT_NAMES, install_stop_handlers, mapping_of
    from wmppi.bridge.rmw_zenoh import open_session
    from wmppi.cli import device_argument
    from wmppi.config import ConfigError
    from wmppi.evaluation import check_arguments
    from wmppi.progress import goal_error_text
    from wmppi.task import load_task
    from wmppi.world import SimulatedWorld

    try:
        task = load_task(args.task)
        mapping = mapping_of(args, task)
        # the same rules as wmppi run's: a known --pose, a finite --max-time of at least one control period
        check_arguments(task, None if args.pose is None else [args.pose], 1, None, args.max_time, _ARGUMENT_NAMES)
        rate = args.rate if args.rate is not None else 1.0 / task.simulation.dt
        device = device_argument(args.device)
        connect = args.connect if args.connect is not None else (None if args.zenoh else [DEFAULT_ENDPOINT])
        session = open_session(config_file=args.zenoh, listen=args.listen, connect=connect)
    except (ConfigError, ValueError, RuntimeError) as e:
        print(f"wmppi: {e}", file=sys.stderr)
        return 2
    robot = None
    try:
        world = SimulatedWorld(task, pose=args.pose, seed=args.seed, device=device)
        robot = SimRobot(task, world, StateLayout(task, world.sim), mapping, session, rate=rate,
                         lockstep=args.lockstep, pose=args.pose)
        install_stop_handlers(robot.stop)
        print(f"wmppi sim-robot {task.name} pose {args.pose or task.default_pose}, "
              f"{'lockstep' if args.lockstep else f'real time at {rate:g} Hz'}; state "
              f"{', '.join(s.topic for s in mapping.state)}; command {mapping.command.topic}", flush=True)
        last = [-1.0]

        def progress(t, dist, yaw):
            if t - last[0] >= 1.0 - 1e-9:
                last[0] = t
                print(f"t={t:6.2f} s  {task.success.actor} {goal_error_text(task.success, dist, yaw)}", flush=True)

        max_time = task.success.max_time if args.max_time is None else args.max_time
        r = robot.run(max_time=max_time, stop_on_success=not args.keep_going, progress=progress)
    finally:
        if robot is not None:
            robot.close()
        session.close()
    outcome = f"success: time to goal {r['time_to_goal']:.2f} s" if r["success"] else \
        f"not reached in {r['sim_time']:.2f} s (distance {r['final_distance']:.3f} m)"
    print(f"wmppi sim-robot: {outcome}; {r['steps']} steps in {r['wall_time']:.1f} s wall", flush=True)
    if args.result:
        with open(args.result, "w") as f:
            json.dump(r, f, indent=1)
    return 0 if r["success"] else 1
