"""wmppi serve and wmppi sim-robot as two processes over loopback: a short closed loop, then SIGINT stops both."""

import json
import os
import signal
import socket
import subprocess
import sys
import time

import pytest

pytest.importorskip("zenoh")
pytest.importorskip("rosbags")

from wmppi.bridge import ros_messages as rm  # noqa: E402
from wmppi.bridge.rmw_zenoh import open_session, topic_keyexpr  # noqa: E402


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wmppi(*args, out):
    return subprocess.Popen([sys.executable, "-m", "wmppi.cli", *args], stdout=out, stderr=subprocess.STDOUT,
                            text=True, env=dict(os.environ, PYTHONUNBUFFERED="1"))


def test_closed_loop_then_sigint_stops_both_with_a_final_stop_command(tmp_path):
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    logs = {n: open(tmp_path / f"{n}.log", "w+") for n in ("serve", "robot")}
    result, stats = tmp_path / "result.json", tmp_path / "stats.json"
    watcher = open_session(connect=[endpoint])
    commands = []
    sub = watcher.declare_subscriber(topic_keyexpr(0, "/cmd_vel", rm.TWIST), lambda s: commands.append(
        (time.perf_counter(), rm.decode(s.payload.to_bytes(), rm.TWIST))))
    serve = wmppi("serve", "push_box", "--samples", "16", "--device", "cpu", "--listen", endpoint,
                  "--stats", str(stats), out=logs["serve"])
    robot = wmppi("sim-robot", "push_box", "--device", "cpu", "--connect", endpoint, "--lockstep",
                  "--max-time", "20", "--result", str(result), out=logs["robot"])
    try:
        end = time.perf_counter() + 120
        while sum(1 for _, m in commands if m.linear.x != 0.0) < 25:  # the closed loop runs
            assert time.perf_counter() < end, "no closed loop: " + (tmp_path / "serve.log").read_text()
            assert serve.poll() is None and robot.poll() is None
            time.sleep(0.05)
        robot.send_signal(signal.SIGINT)
        assert robot.wait(20) == 1  # stopped before the goal
        t_sigint = time.perf_counter()
        serve.send_signal(signal.SIGINT)
        assert serve.wait(20) == 0
        time.sleep(0.2)
    finally:
        for p in (serve, robot):
            if p.poll() is None:
                p.kill()
        sub.undeclare()
        watcher.close()
    r = json.loads(result.read_text())
    assert r["steps"] >= 25 and r["nonzero_commands"] >= 20 and r["dropped"] == 0
    s = json.loads(stats.read_text())
    assert s["commands"] >= 25 and s["dropped"] == 0
    final = [m for t, m in commands if t >= t_sigint]
    assert final and (final[-1].linear.x, final[-1].linear.y, final[-1].angular.z) == (0.0, 0.0, 0.0)
    logs["serve"].seek(0)
    assert "stopped" in logs["serve"].read()
    logs["robot"].seek(0)
    text = logs["robot"].read()
    assert "Traceback" not in text and "steps in" in text
