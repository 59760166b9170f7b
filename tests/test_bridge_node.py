"""The planner node over Zenoh on loopback: watchdog, clamping, garbage, reconnect (a scripted robot, a planner)."""

import socket
import threading
import time

import numpy as np
import pytest

pytest.importorskip("zenoh")
pytest.importorskip("rosbags")

from wmppi.bridge import ros_messages as rm  # noqa: E402
from wmppi.bridge.mapping import BridgeMapping, StateLayout  # noqa: E402
from wmppi.bridge.node import PlannerNode  # noqa: E402
from wmppi.bridge.rmw_zenoh import RosPublisher, open_session, topic_keyexpr  # noqa: E402
from wmppi.planner import Planner  # noqa: E402
from wmppi.task import load_task  # noqa: E402

RATE = 25.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def rig():
    task = load_task("push_box")
    planner = Planner(task, samples=16, device="cpu")
    return task, planner, StateLayout(task, planner.sim), BridgeMapping.for_task(task)


class ScriptedRobot:
    """Publishes the task's initial state (moved a little each period) on the state topics; can pause."""

    def __init__(self, session, task, layout, mapping):
        self.layout, self.mapping = layout, mapping
        self.pubs = [RosPublisher(session, 0, s.topic, s.msgtype, node="scripted") for s in mapping.state]
        self.state = layout.template.copy()
        self.paused = threading.Event()
        self._stop = threading.Event()
        self.commands = []  # (perf_counter, (vx, vy, wz))
        key = topic_keyexpr(0, mapping.command.topic, mapping.command.msgtype)
        self._sub = session.declare_subscriber(key, self._on_command)
        self.thread = threading.Thread(target=self._loop, daemon=True)

    def _on_command(self, sample):
        m = rm.decode(sample.payload.to_bytes(), rm.TWIST)
        self.commands.append((time.perf_counter(), (m.linear.x, m.linear.y, m.angular.z)))

    def _loop(self):
        t = 0.0
        while not self._stop.is_set():
            if not self.paused.is_set():
                t += 1.0 / RATE
                self.state.joint_q[0] = 0.01 * t
                for pub, (_, msg) in zip(self.pubs, self.layout.messages(self.state, self.mapping.state, t=t)):
                    pub.publish(msg)
            time.sleep(1.0 / RATE)

    def start(self):
        self.thread.start()
        return self

    def close(self):
        self._stop.set()
        self.thread.join()
        self._sub.undeclare()
        for p in self.pubs:
            p.close()

    def between(self, t0, t1):
        return [c for t, c in self.commands if t0 <= t <= t1]


def sessions():
    port = free_port()
    node_s = open_session(listen=[f"tcp/127.0.0.1:{port}"])
    robot_s = open_session(connect=[f"tcp/127.0.0.1:{port}"])
    return port, node_s, robot_s


def spin_in_thread(node):
    th = threading.Thread(target=node.spin, daemon=True)
    th.start()
    return th


def wait_for(pred, timeout):
    end = time.perf_counter() + timeout
    while time.perf_counter() < end:
        if pred():
            return True
        time.sleep(0.01)
    return False


def test_watchdog_publishes_zeros_while_paused_and_resumes(rig):
    task, planner, layout, mapping = rig
    _, node_s, robot_s = sessions()
    node = PlannerNode(task, planner, layout, mapping, node_s, rate=RATE)
    robot = ScriptedRobot(robot_s, task, layout, mapping).start()
    th = spin_in_thread(node)
    try:
        assert wait_for(lambda: node.stats.commands >= 10, 10.0), "no planned commands"
        planned = node.stats.commands
        robot.paused.set()
        t_pause = time.perf_counter()
        time.sleep(0.6)
        t_resume = time.perf_counter()
        during = robot.between(t_pause + node.watchdog + 0.05, t_resume)
        planned_during = node.stats.commands
        robot.paused.clear()
        assert wait_for(lambda: node.stats.commands >= planned_during + 5, 5.0), "did not resume"
    finally:
        node.stop()
        th.join(5.0)
        node.close()
        robot.close()
        node_s.close()
        robot_s.close()
    assert planned_during - planned <= 2  # at most the commands of the states in flight when the pause began
    assert len(during) >= 8  # one stop command per control period (0.6 s - 2 periods at 25 Hz: about 12)
    assert all(c == (0.0, 0.0, 0.0) for c in during)
    after = robot.between(t_resume, float("inf"))
    assert sum(c != (0.0, 0.0, 0.0) for c in after) >= 4  # planned commands again


class WildPlanner:
    """Returns commands far outside the limits, to check the node's clamp."""

    def compute_action(self, state):
        return np.array([7.0, -9.0, 40.0])


def test_commands_are_clamped_at_the_node(rig):
    task, _, layout, mapping = rig
    _, node_s, robot_s = sessions()
    node = PlannerNode(task, WildPlanner(), layout, mapping, node_s, rate=RATE)
    robot = ScriptedRobot(robot_s, task, layout, mapping).start()
    th = spin_in_thread(node)
    try:
        assert wait_for(lambda: node.stats.commands >= 8, 10.0)
        time.sleep(0.3)  # let the commands arrive
    finally:
        node.stop()
        th.join(5.0)
        node.close()
        robot.close()
        node_s.close()
        robot_s.close()
    moving = [c for _, c in robot.commands if c != (0.0, 0.0, 0.0)]
    assert len(moving) >= 5
    for vx, vy, wz in moving:  # yaw 0: the body frame is the world frame
        assert (vx, vy, wz) == (0.5, -0.5, 1.0)


def test_garbage_is_dropped_and_counted_and_the_node_keeps_planning(rig):
    task, planner, layout, mapping = rig
    _, node_s, robot_s = sessions()
    node = PlannerNode(task, planner, layout, mapping, node_s, rate=RATE)
    robot = ScriptedRobot(robot_s, task, layout, mapping).start()
    th = spin_in_thread(node)
    good = rm.encode(rm.joint_state(["base_x", "base_y", "base_yaw"], [0, 0, 0], [0, 0, 0]), rm.JOINT_STATE)
    js_key = topic_keyexpr(0, "/joint_states", rm.JOINT_STATE)
    wrong_key = topic_keyexpr(0, "/joint_states", rm.TWIST)
    bad = [(js_key, b"not a message"), (js_key, good[:-5]), (js_key, bytes(range(200))),
           (js_key, rm.encode(rm.joint_state(["base_x"], [float("inf")]), rm.JOINT_STATE)),
           (wrong_key, rm.encode(rm.twist((1, 0, 0)), rm.TWIST)),
           (topic_keyexpr(0, "/box/pose", rm.POSE_STAMPED), b"\x00\x01\x00\x00" + b"\x00" * 7)]
    try:
        assert wait_for(lambda: node.stats.commands >= 5, 10.0)
        for key, payload in bad * 3:
            robot_s.put(key, payload)
        assert wait_for(lambda: node.drops.total >= len(bad) * 3, 3.0), node.drops.counts
        before = node.stats.commands
        assert wait_for(lambda: node.stats.commands >= before + 5, 5.0), "stopped planning after garbage"
    finally:
        node.stop()
        th.join(5.0)
        node.close()
        robot.close()
        node_s.close()
        robot_s.close()
    assert node.drops.total == len(bad) * 3
    assert any("wrong type" in k for k in node.drops.counts) and any("malformed" in k for k in node.drops.counts)


def test_reconnects_when_the_robot_goes_away_and_comes_back(rig):
    task, planner, layout, mapping = rig
    port, node_s, robot_s = sessions()
    node = PlannerNode(task, planner, layout, mapping, node_s, rate=RATE)
    robot = ScriptedRobot(robot_s, task, layout, mapping).start()
    th = spin_in_thread(node)
    robot2 = robot2_s = None
    try:
        assert wait_for(lambda: node.stats.commands >= 5, 10.0)
        robot.close()
        robot_s.close()  # the robot's process is gone
        assert wait_for(lambda: node.stale, 2.0)
        stops = node.stats.stops
        time.sleep(0.3)
        assert node.stats.stops >= stops + 4
        planned = node.stats.commands
        robot2_s = open_session(connect=[f"tcp/127.0.0.1:{port}"])  # a new robot process on the same endpoint
        robot2 = ScriptedRobot(robot2_s, task, layout, mapping).start()
        assert wait_for(lambda: node.stats.commands >= planned + 5, 10.0), "no commands after reconnecting"
        assert wait_for(lambda: any(c != (0.0, 0.0, 0.0) for _, c in robot2.commands), 2.0)
    finally:
        node.stop()
        th.join(5.0)
        node.close()
        if robot2 is not None:
            robot2.close()
        node_s.close()
        for s in (robot2_s,):
            if s is not None:
                s.close()
    assert not node.stale


def test_zenoh_world_observes_applies_and_advances(rig):
    from wmppi.bridge.zenoh_world import ZenohWorld
    from wmppi.world import World

    task, planner, layout, mapping = rig
    _, world_s, robot_s = sessions()
    robot = ScriptedRobot(robot_s, task, layout, mapping).start()
    world = ZenohWorld(task, session=world_s, layout=layout, timeout=5.0)
    try:
        assert isinstance(world, World)
        s0 = world.observe()
        assert s0.joint_q.shape == layout.template.joint_q.shape
        assert np.allclose(s0.joint_q[3:], layout.template.joint_q[3:])  # the box where the robot put it
        world.apply(planner.compute_action(s0))
        world.apply([3.0, 0.0, 0.0])  # clamped to 0.5
        world.advance()
        s1 = world.observe()
        assert s1.joint_q[0] > s0.joint_q[0]  # a newer state (the scripted robot moves 1 cm/s)
        assert world.time == pytest.approx(task.simulation.dt)
        assert np.allclose(world.pose_of("box")[:3], s1.joint_q[3:6])
        assert wait_for(lambda: any(c == (0.5, 0.0, 0.0) for _, c in robot.commands), 2.0)
    finally:
        world.close()
        robot.close()
        world_s.close()
        robot_s.close()
    assert robot.commands[-1][1] == (0.0, 0.0, 0.0)  # close() sends the stop command


@pytest.mark.parametrize("kinds", [("JointState", "PoseStamped"), ("Odometry", "Odometry")])
def test_state_round_trips_through_messages(rig, kinds):
    task, _, layout, _ = rig
    mapping = BridgeMapping.for_task(task, state=[f"/r:{kinds[0]}", f"box=/b:{kinds[1]}"])
    s = layout.template.copy()
    c, d = layout.coord["box"], layout.dof["box"]
    s.joint_q[:3] = (0.3, -0.2, 0.7)
    s.joint_qd[:3] = (0.1, 0.05, -0.3)
    s.joint_q[c:c + 7] = (0.8, 0.1, 0.15, 0.0, 0.0, np.sin(0.2), np.cos(0.2))
    s.joint_qd[d:d + 6] = (0.2, -0.1, 0.0, 0.0, 0.0, 0.4)
    msgs = layout.messages(s, mapping.state, t=1.0)
    back = layout.assemble({spec.actor: (spec.msgtype, rm.decode(rm.encode(m, spec.msgtype), spec.msgtype))
                            for spec, m in msgs})
    assert np.allclose(back.joint_q, s.joint_q)
    assert np.allclose(back.joint_qd[:3], s.joint_qd[:3])
    box_qd = back.joint_qd[d:d + 6]
    assert np.allclose(box_qd, s.joint_qd[d:d + 6] if kinds[1] == "Odometry" else 0.0)  # a pose has no velocity
    assert layout.robot_yaw(back) == pytest.approx(0.7)


def test_a_state_without_the_base_joints_stops_the_robot(rig):
    task, planner, layout, mapping = rig
    _, node_s, robot_s = sessions()
    node = PlannerNode(task, planner, layout, mapping, node_s, rate=RATE)
    robot = ScriptedRobot(robot_s, task, layout, mapping).start()
    th = spin_in_thread(node)
    pub = RosPublisher(robot_s, 0, "/joint_states", rm.JOINT_STATE, node="other")
    try:
        assert wait_for(lambda: node.stats.commands >= 5, 10.0)
        robot.paused.set()
        time.sleep(0.2)
        t0 = time.perf_counter()
        end = t0 + 0.5
        while time.perf_counter() < end:  # a valid JointState of other joints, with fresh box poses
            pub.publish(rm.joint_state(["wheel"], [0.0], [0.0]))
            robot.pubs[1].publish(rm.pose_stamped((0.6, 0.0, 0.15), (0, 0, 0, 1)))
            time.sleep(1.0 / RATE)
        t1 = time.perf_counter()
    finally:
        node.stop()
        th.join(5.0)
        node.close()
        pub.close()
        robot.close()
        node_s.close()
        robot_s.close()
    assert any("invalid state" in k for k in node.drops.counts)
    during = robot.between(t0 + 0.1, t1)
    assert len(during) >= 5 and all(c == (0.0, 0.0, 0.0) for c in during)
