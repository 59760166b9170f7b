"""The planner over the ROS 2 bridge: closed loop with the robot in another process, and the node's latency.

    python benchmarks/bench_bridge.py [--runs 5] [--seed 0] [--samples 128] [--pose 1] [--device cpu] [--realtime]

Each run starts ``wmppi serve`` and ``wmppi sim-robot`` as two processes on a free loopback port (the robot in
lockstep unless ``--realtime``: it advances when the command answering its state has come, as ``wmppi run``), run
i with seed S+i for both the planner and the world. Prints each run's outcome, then the node's latency from a state
message's arrival (the Zenoh callback, before decoding) to the command's publication, p50 and p99 over every
command of every run, against the planning time alone (``Planner.compute_action``) and their difference, the
transport overhead (decoding, the planning thread's wake-up, state assembly, clamping, encoding, publication;
target: under 2 ms), with the wake-up part of it shown apart.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def one_run(args, seed: int, folder: Path) -> dict:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    stats, result = folder / f"stats{seed}.json", folder / f"result{seed}.json"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    cmd = [sys.executable, "-m", "wmppi.cli"]
    with open(folder / f"serve{seed}.log", "w") as serve_log, open(folder / f"robot{seed}.log", "w") as robot_log:
        serve = subprocess.Popen(cmd + ["serve", args.task, "--pose", args.pose, "--samples", str(args.samples),
                                        "--seed", str(seed), "--device", args.device, "--listen", endpoint,
                                        "--stats", str(stats)], stdout=serve_log, stderr=subprocess.STDOUT, env=env)
        robot = subprocess.Popen(cmd + ["sim-robot", args.task, "--pose", args.pose, "--seed", str(seed),
                                        "--device", args.device, "--connect", endpoint, "--result", str(result)]
                                 + ([] if args.realtime else ["--lockstep"]),
                                 stdout=robot_log, stderr=subprocess.STDOUT, env=env)
        try:
            robot.wait(args.timeout)
        finally:
            if robot.poll() is None:
                robot.send_signal(signal.SIGINT)
                robot.wait(30)
            serve.send_signal(signal.SIGINT)
            serve.wait(30)
    r = json.loads(result.read_text())
    r["node"] = json.loads(stats.read_text())
    lat = np.array(r["node"].pop("latencies_s", []))
    r["latencies"], r["plan_times"] = lat, np.array(r["node"].pop("plan_times_s", []))
    r["wakes"] = np.array(r["node"].pop("wakes_s", []))
    return r


def put_check(args) -> None:
    """Zenoh's put of a 52-byte command right after a planning iteration, and after a sleep instead."""
    import warp as wp

    wp.config.log_level = wp.LOG_WARNING
    from wmppi.bridge.rmw_zenoh import open_session
    from wmppi.planner import Planner
    from wmppi.task import load_task

    task = load_task(args.task)
    planner = Planner(task, pose=args.pose, samples=args.samples, device=args.device)
    state = planner.sim.initial_state
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    node, robot = open_session(listen=[endpoint]), open_session(connect=[endpoint])
    got = []
    sub = robot.declare_subscriber("wmppi_bench/cmd", lambda sample: got.append(1))
    pub = node.declare_publisher("wmppi_bench/cmd")
    receiver = subprocess.Popen([sys.executable, "-c", (
        "import sys, time; from wmppi.bridge.rmw_zenoh import open_session; "
        f"s = open_session(connect=['{endpoint}']); "
        "sub = s.declare_subscriber('wmppi_bench/cmd', lambda sample: None); time.sleep(float(sys.argv[1])); "
        "sub.undeclare(); s.close()"), "60"])
    time.sleep(3.0)
    for mode in ("after a planning iteration", "after a sleep of 80 ms"):
        d = []
        for _ in range(40):
            if mode.startswith("after a planning"):
                planner.compute_action(state)
            else:
                time.sleep(0.08)
            t = time.perf_counter()
            pub.put(b"0" * 52, attachment=b"1" * 33)
            d.append(time.perf_counter() - t)
        print(f"put {mode}, to a subscriber in this process and one in another: p50 {np.percentile(d, 50) * 1e3:.3f}"
              f" ms, p99 {np.percentile(d, 99) * 1e3:.3f} ms (load average {os.getloadavg()[0]:.2f})", flush=True)
    receiver.kill()
    receiver.wait()
    sub.undeclare()
    pub.undeclare()
    node.close()
    robot.close()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--task", default="push_box")
    ap.add_argument("--pose", default="1")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0, help="seed of the first run; run i uses seed S+i")
    ap.add_argument("--samples", type=int, default=128)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--realtime", action="store_true", help="the sim-robot in real time instead of lockstep")
    ap.add_argument("--timeout", type=float, default=300.0, help="wall-clock limit of one run [s]")
    ap.add_argument("--put-check", action="store_true",
                    help="only time Zenoh's put after a planning iteration against after a sleep")
    args = ap.parse_args()
    if args.put_check:
        put_check(args)
        return 0
    print(f"# bench_bridge: {args.task} pose {args.pose}, K={args.samples}, {args.device}, "
          f"{'real time' if args.realtime else 'lockstep'}, {args.runs} run(s); "
          f"{platform.processor() or platform.machine()}"
          f", {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}", flush=True)
    lat, plan, wake, nodes, successes, ttg = [], [], [], [], 0, []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(args.seed, args.seed + args.runs):
            t0 = time.perf_counter()
            r = one_run(args, seed, Path(tmp))
            lat.append(r["latencies"])
            plan.append(r["plan_times"])
            wake.append(r["wakes"])
            nodes.append(r["node"])
            successes += int(r["success"])
            if r["success"]:
                ttg.append(r["time_to_goal"])
            outcome = f"success in {r['time_to_goal']:.2f} s" if r["success"] else \
                f"failure (distance {r['final_distance']:.3f} m, yaw error {r['final_yaw_error']:.3f} rad)"
            print(f"run {seed}: {outcome}; {r['steps']} steps, {r['node']['commands']} commands, "
                  f"{r['node']['stops']} stop commands, {r['node']['dropped']} dropped; "
                  f"{time.perf_counter() - t0:.1f} s wall with both processes' start", flush=True)
    lat, plan, wake = np.concatenate(lat) * 1e3, np.concatenate(plan) * 1e3, np.concatenate(wake) * 1e3
    over = lat - plan
    print(f"\nclosed loop: {successes}/{args.runs} reached the goal"
          + (f", time to goal {np.mean(ttg):.2f} +- {np.std(ttg):.2f} s" if ttg else ""))
    print("| K | commands | latency p50 | latency p99 | planning p50 | planning p99 | overhead p50 | overhead p99 |")
    print("|---|---|---|---|---|---|---|---|")
    print(f"| {args.samples} | {lat.size} | {np.percentile(lat, 50):.2f} ms | {np.percentile(lat, 99):.2f} ms | "
          f"{np.percentile(plan, 50):.2f} ms | {np.percentile(plan, 99):.2f} ms | {np.percentile(over, 50):.2f} ms | "
          f"{np.percentile(over, 99):.2f} ms |")
    print(f"\nof the overhead, the planning thread's wake-up after the state's arrival (decoding, thread switch): "
          f"p50 {np.percentile(wake, 50):.2f} ms, p99 {np.percentile(wake, 99):.2f} ms; per run p50 [ms] of wake-up, "
          f"assembly, encoding, Zenoh's put: " + "; ".join(
              f"{n['wake_ms_p50']:.2f}, {n['assembly_ms_p50']:.2f}, {n['publication_ms_p50']:.2f}, "
              f"{n['put_ms_p50']:.2f}" for n in nodes)
          + f"; load average now {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
