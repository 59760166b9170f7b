"""ROS 2 messages in CDR, rmw_zenoh's key expressions, attachments and tokens, the topic mapping and the command map."""

import math

import numpy as np
import pytest

pytest.importorskip("zenoh")
pytest.importorskip("rosbags")

from wmppi.bridge import rmw_zenoh as rz  # noqa: E402
from wmppi.bridge import ros_messages as rm  # noqa: E402
from wmppi.bridge.mapping import BridgeMapping, CommandMap  # noqa: E402
from wmppi.config import ConfigError  # noqa: E402
from wmppi.task import load_task  # noqa: E402


@pytest.fixture(scope="module")
def task():
    return load_task("push_box")


def test_round_trip_of_each_type():
    js = rm.decode(rm.encode(rm.joint_state(["a", "b"], [1.0, -2.0], [0.5, 0.25], t=12.5), rm.JOINT_STATE),
                   rm.JOINT_STATE)
    assert js.name == ["a", "b"] and list(js.position) == [1.0, -2.0] and list(js.velocity) == [0.5, 0.25]
    assert (js.header.stamp.sec, js.header.stamp.nanosec) == (12, 500_000_000)
    q = (0.0, 0.0, math.sin(0.3), math.cos(0.3))
    od = rm.decode(rm.encode(rm.odometry((1, 2, 3), q, (0.1, 0.2, 0.3), (0.4, 0.5, 0.6)), rm.ODOMETRY), rm.ODOMETRY)
    assert od.pose.pose.position.y == 2.0 and od.twist.twist.angular.z == 0.6 and od.child_frame_id == "base_link"
    ps = rm.decode(rm.encode(rm.pose_stamped((0.6, 0.0, 0.15), q), rm.POSE_STAMPED), rm.POSE_STAMPED)
    assert ps.pose.position.x == 0.6 and ps.pose.orientation.z == pytest.approx(math.sin(0.3))
    tw = rm.decode(rm.encode(rm.twist((0.1, -0.2, 0.0), (0.0, 0.0, 0.7)), rm.TWIST), rm.TWIST)
    assert (tw.linear.x, tw.linear.y, tw.angular.z) == (0.1, -0.2, 0.7)
    fa = rm.decode(rm.encode(rm.float64_array([1.5, 2.5]), rm.FLOAT64_ARRAY), rm.FLOAT64_ARRAY)
    assert list(fa.data) == [1.5, 2.5]


def test_twist_bytes_are_cdr_little_endian():
    b = rm.encode(rm.twist((1.0, 0.0, 0.0)), rm.TWIST)
    assert b[:4] == b"\x00\x01\x00\x00" and len(b) == 4 + 6 * 8
    assert np.frombuffer(b[4:], dtype="<f8")[0] == 1.0


@pytest.mark.parametrize("payload", [b"", b"\x00\x01\x00\x00", b"garbage bytes that are not CDR",
                                     bytes(range(256)), b"\x00\x01\x00\x00" + b"\xff" * 40])
def test_garbage_raises_message_error(payload):
    with pytest.raises(rm.MessageError):
        rm.decode(payload, rm.JOINT_STATE)


def test_truncated_and_non_finite_raise_message_error():
    good = rm.encode(rm.joint_state(["base_x"], [1.0], [0.0]), rm.JOINT_STATE)
    for n in (len(good) - 1, len(good) - 9, 12):
        with pytest.raises(rm.MessageError):
            rm.decode(good[:n], rm.JOINT_STATE)
    with pytest.raises(rm.MessageError, match="NaN"):
        rm.decode(rm.encode(rm.joint_state(["base_x"], [float("nan")]), rm.JOINT_STATE), rm.JOINT_STATE)
    with pytest.raises(rm.MessageError, match="quaternion"):
        rm.decode(rm.encode(rm.pose_stamped((0, 0, 0), (0, 0, 0, 2.0)), rm.POSE_STAMPED), rm.POSE_STAMPED)


def test_type_hash_matches_rmw_zenoh_published_value():
    # docs/design.md of rmw_zenoh: the chatter topic's key expression
    assert rm.type_hash("std_msgs/msg/String") == \
        "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
    for t in rm.TYPES:
        h = rm.type_hash(t)
        assert h.startswith("RIHS01_") and len(h) == 7 + 64


def test_key_expressions_and_tokens():
    key = rz.topic_keyexpr(0, "/cmd_vel", rm.TWIST)
    assert key == f"0/cmd_vel/geometry_msgs::msg::dds_::Twist_/{rm.type_hash(rm.TWIST)}"
    assert rz.topic_keyexpr(3, "/robot1/joint_states", rm.JOINT_STATE).startswith(
        "3/robot1/joint_states/sensor_msgs::msg::dds_::JointState_/RIHS01_")
    assert rz.parse_topic_keyexpr(key) == (0, "/cmd_vel", "geometry_msgs::msg::dds_::Twist_", rm.type_hash(rm.TWIST))
    with pytest.raises(ValueError):
        rz.topic_keyexpr(0, "/bad/*", rm.TWIST)
    assert rz.node_token(0, "abc", 0, "wmppi_planner") == "@ros2_lv/0/abc/0/0/NN/%/%/wmppi_planner"
    tok = rz.entity_token(0, "abc", 0, 10, "MP", "talker", "/robot1/cmd_vel", rm.TWIST)
    assert tok == (f"@ros2_lv/0/abc/0/10/MP/%/%/talker/%robot1%cmd_vel/geometry_msgs::msg::dds_::Twist_/"
                   f"{rm.type_hash(rm.TWIST)}/::,10:,:,:,,")


def test_attachment_is_zenoh_ext_serialization():
    import zenoh.ext as ze

    gid = bytes(range(16))
    a = rz.Attachment(7, 1_700_000_000_123_456_789, gid)
    assert a.to_bytes() == ze.z_serialize((ze.Int64(7), ze.Int64(1_700_000_000_123_456_789), gid)).to_bytes()
    b = rz.Attachment.from_bytes(a.to_bytes())
    assert (b.sequence_number, b.source_timestamp, b.source_gid) == (7, 1_700_000_000_123_456_789, gid)
    with pytest.raises(ValueError):
        rz.Attachment.from_bytes(a.to_bytes()[:-1])


def test_default_config_is_local_only():
    c = rz.default_config(listen=["tcp/127.0.0.1:7450"])
    assert c["mode"] == "peer" and c["scouting"]["multicast"]["enabled"] is False
    assert c["listen"]["endpoints"] == ["tcp/127.0.0.1:7450"] and c["connect"]["endpoints"] == []


def test_mapping_defaults_and_errors(task):
    m = BridgeMapping.for_task(task)
    assert [(s.topic, s.msgtype, s.actor) for s in m.state] == [("/joint_states", rm.JOINT_STATE, "robot"),
                                                               ("/box/pose", rm.POSE_STAMPED, "box")]
    assert m.command.topic == "/cmd_vel" and m.command.msgtype == rm.TWIST
    m = BridgeMapping.for_task(task, state=["box=/vicon/box:PoseStamped", "/odom:Odometry"],
                               command="/u:Float64MultiArray")
    assert [(s.topic, s.actor) for s in m.state] == [("/odom", "robot"), ("/vicon/box", "box")]
    for bad in (["obstacle_1=/o"], ["/joint_states:Twist"], ["cmd_vel"], ["box=/b:Nope"]):
        with pytest.raises(ConfigError, match="--state"):
            BridgeMapping.for_task(task, state=bad)
    with pytest.raises(ConfigError, match="--command"):
        BridgeMapping.for_task(task, command="/cmd_vel:PoseStamped")


def test_command_is_clamped_and_turned_into_the_body_frame(task):
    cm = CommandMap(task, BridgeMapping.for_task(task).command)
    msg = cm.to_message([5.0, -5.0, 9.0], yaw=0.0)
    assert (msg.linear.x, msg.linear.y, msg.angular.z) == (0.5, -0.5, 1.0)
    msg = cm.to_message([0.3, 0.0, -0.2], yaw=math.pi / 2)  # world +x is the body's -y at yaw 90 degrees
    assert msg.linear.x == pytest.approx(0.0, abs=1e-12) and msg.linear.y == pytest.approx(-0.3)
    assert msg.angular.z == -0.2
    assert np.allclose(cm.from_message(msg, yaw=math.pi / 2), [0.3, 0.0, -0.2])
    stop = cm.to_message([float("nan"), 0.1, 0.1])
    assert (stop.linear.x, stop.linear.y, stop.angular.z) == (0.0, 0.0, 0.0)
    fa = CommandMap(task, BridgeMapping.for_task(task, command="/u:Float64MultiArray").command)
    assert list(fa.to_message([-3.0, 0.2, 3.0]).data) == [-0.5, 0.2, 1.0]


def test_zenoh_config_file_opens_a_session(tmp_path):
    import re
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    conf = tmp_path / "local.json5"
    conf.write_text('{mode: "peer", scouting: {multicast: {enabled: false}}, '
                    f'listen: {{endpoints: ["tcp/127.0.0.1:{port}"]}}}}  // a comment\n')
    zenoh_session = rz.open_session(config_file=str(conf))
    try:
        zid = str(zenoh_session.info.zid())  # 128 bits in hex, its leading zeros dropped
        assert re.fullmatch(r"[0-9a-f]{1,32}", zid) and int(zid, 16) > 0
    finally:
        zenoh_session.close()
    with pytest.raises(ValueError, match="--zenoh"):
        rz.open_session(config_file=str(tmp_path / "missing.json5"))


def test_missing_extra_is_named(monkeypatch):
    import sys

    from wmppi.bridge import require

    monkeypatch.setitem(sys.modules, "zenoh", None)
    with pytest.raises(ImportError,
                       match=r"needs the robot extra \(eclipse-zenoh missing\): pip install 'wmppi\[robot\]'"):
        require("wmppi serve")


def test_cli_rejects_bad_topics_before_planning(capsys):
    from wmppi.cli import main

    assert main(["serve", "push_box", "--state", "joint_states"]) == 2
    assert "--state 'joint_states': the topic must be an absolute ROS 2 name" in capsys.readouterr().err
    assert main(["sim-robot", "push_box", "--command", "/cmd_vel:Odometry"]) == 2
    assert "--command" in capsys.readouterr().err


@pytest.mark.parametrize("argv, named", [
    (["serve", "push_box", "--samples", "1"], "--samples"),
    (["serve", "push_box", "--pose", "9"], "--pose"),
    (["serve", "push_box", "--device", "tpu"], "--device"),
    (["sim-robot", "push_box", "--max-time", "nan"], "--max-time"),
    (["sim-robot", "push_box", "--max-time", "-1"], "--max-time"),
])
def test_the_bridge_commands_check_their_arguments_as_run_does(capsys, argv, named):
    from wmppi.cli import main

    assert main(argv) == 2
    assert named in capsys.readouterr().err


def test_a_connecting_session_rejoins_a_restarted_listener():
    """The default config retries connecting: a sim-robot (or robot) rejoins a node that restarted."""
    import socket
    import time

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        endpoint = f"tcp/127.0.0.1:{s.getsockname()[1]}"
    robot = rz.open_session(connect=[endpoint])
    got = []
    sub = robot.declare_subscriber("wmppi_test/x", lambda sample: got.append(bytes(sample.payload.to_bytes())))
    try:
        for round_ in (b"1", b"2"):
            node = rz.open_session(listen=[endpoint])
            pub = node.declare_publisher("wmppi_test/x")
            end = time.perf_counter() + 10.0
            while round_ not in got and time.perf_counter() < end:
                pub.put(round_)
                time.sleep(0.05)
            pub.undeclare()
            node.close()
            assert round_ in got, f"no message in round {round_!r}"
    finally:
        sub.undeclare()
        robot.close()


def test_robot_side_reads_each_command_type(task):
    for spec, msg in (("/u:Float64MultiArray", rm.float64_array([0.1, -0.2, 0.3])),
                      ("/u:JointState", rm.joint_state(["base_yaw", "base_x", "base_y"], [], [0.3, 0.1, -0.2]))):
        cm = CommandMap(task, BridgeMapping.for_task(task, command=spec).command)
        back = cm.from_message(rm.decode(rm.encode(msg, cm.spec.msgtype), cm.spec.msgtype))
        assert np.allclose(back, [0.1, -0.2, 0.3])
    cm = CommandMap(task, BridgeMapping.for_task(task, command="/u:Float64MultiArray").command)
    with pytest.raises(rm.MessageError, match="3 controls"):
        cm.from_message(rm.float64_array([1.0]))
    js = CommandMap(task, BridgeMapping.for_task(task, command="/u:JointState").command)
    out = js.to_message([9.0, 0.0, 0.0])
    assert out.name == ["base_x", "base_y", "base_yaw"] and list(out.velocity) == [0.5, 0.0, 0.0]


def test_differential_twist_carries_v_and_omega():
    task = load_task("push_box_diffdrive")
    cm = CommandMap(task, BridgeMapping.for_task(task, state=["/odom:Odometry"]).command)
    msg = cm.to_message([0.3, -2.0], yaw=1.0)  # omega clamped to -1.5; a body-frame command needs no rotation
    assert (msg.linear.x, msg.linear.y, msg.angular.z) == (0.3, 0.0, -1.5)
    assert np.allclose(cm.from_message(msg), [0.3, -1.5])
    with pytest.raises(ConfigError, match="Odometry"):
        BridgeMapping.for_task(task)  # a differential base has no planar joints to put in a JointState
