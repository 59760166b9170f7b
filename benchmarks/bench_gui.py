"""Planning rate with ``wmppi gui``'s page open against ``wmppi run`` alone, and the latency from a slider change
to the first planning step that uses it.

    python benchmarks/bench_gui.py --device cpu --samples 128 --steps 150 [--page browser|socket|none] [--pin]

Both loops plan push_box pose 1 from the same seed on the same device. "run alone" is
:func:`wmppi.episode.run_episode` (what ``wmppi run`` calls); "gui" is :class:`wmppi.gui.server.GuiApp` with a page
connected, which moves the goal_distance weight slider every ``--change-every`` steps. ``--page``:

- ``browser`` (default): headless Chromium (Debian's ``chromium``, driven by Playwright from a process of its own)
  on this machine, pressing the slider's arrow key; its WebGL is software rendering on the planner's cores. It
  runs at nice 19 (``--browser-nice``); ``--pin`` puts it on the last core and the planner on the others.
- ``socket``: a page on another machine, as the server sees it: a websocket client in a process of its own
  (on the last core with ``--pin``) that receives every message the page would and sends the slider's updates
  as the page does, and draws nothing.
- ``none``: no page; the slider's updates put straight into the server's queue.

Runs alone and with the page interleave (``--rounds``); each gui round is also compared with the runs alone just
before and after it, as the machine's speed drifts. Printed: the planning rate (iterations per second of
``compute_action``'s time) and the closed loop's steps per wall second of each, and the latency from the change
leaving the page (and from the server's receipt of it) to the end of the first planning step that uses it [ms].
"""

from __future__ import annotations

import argparse
import socket
import statistics
import tempfile
import threading
import time
from pathlib import Path

import numpy as np


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def run_alone(args) -> tuple[float, float]:
    from wmppi.episode import run_episode
    from wmppi.planner import Planner
    from wmppi.task import load_task
    from wmppi.world import SimulatedWorld

    task = load_task("push_box")
    planner = Planner(task, samples=args.samples, seed=args.seed, device=args.device)
    world = SimulatedWorld(task, seed=args.seed, device=args.device)
    for _ in range(args.warmup):
        world.apply(planner.compute_action(world.observe()))
        world.advance()
    t0 = time.perf_counter()
    r = run_episode(task, samples=args.samples, seed=args.seed, device=args.device, planner=planner, world=world,
                    max_time=args.steps * task.simulation.dt)
    wall = time.perf_counter() - t0
    return 1.0 / r.plan_time_mean, r.steps / wall


def _pin_browser_threads(chromium: str, core: int) -> None:
    """Every thread of every browser process onto ``core``. SwiftShader's worker threads (Chromium's software
    WebGL) set their own affinity, which would put them on the planner's core despite ``taskset``."""
    import os

    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                if b"chrom" not in f.read().split(b"\0")[0]:
                    continue
            for tid in os.listdir(f"/proc/{pid}/task"):
                os.sched_setaffinity(int(tid), {core})
        except OSError:  # gone, or not ours
            continue


SLIDER_STEP = 0.08
"""How far the socket page and the queue move the goal_distance weight a change: the browser slider's arrow-key
step (its range 0 to 4 times the task's weight 4.0, in 200 steps)."""


def _move_slider(step_count, warmup, change_every, changes, done, move, tick=None) -> None:
    """Until ``done`` is set, call ``move(i)`` for the i-th change once ``step_count()`` (the server's planning
    steps) reaches ``warmup + (i + 1) * change_every``, at most ``changes`` times; ``tick()`` after every poll."""
    moved = 0
    while not done.is_set():
        if moved < changes and step_count() >= warmup + (moved + 1) * change_every:
            move(moved)
            moved += 1
        if tick is not None:
            tick()
        time.sleep(0.005)


def drive_browser(url, chromium, steps, warmup, change_every, changes, presses, ready, done, core=None) -> None:
    """The browser's side, in a process of its own as a user's browser would be: opens the page, then presses the
    goal_distance weight slider's arrow key every ``change_every`` planning steps (``steps``: the server's count,
    shared), putting each press's time into ``presses``. ``core``: the one core it runs on (None: any)."""
    import os

    from playwright.sync_api import sync_playwright

    if core is not None:
        os.sched_setaffinity(0, {core})
    last_pin = [0.0]

    def repin():
        if core is not None and time.perf_counter() - last_pin[0] > 0.5:
            _pin_browser_threads(chromium, core)  # its software renderer's workers pin themselves anew
            last_pin[0] = time.perf_counter()

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium,
                              args=["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader"])
        page = b.new_page(viewport={"width": 1280, "height": 800})
        page.goto(url)
        page.get_by_role("button", name="Start").wait_for(timeout=60000)
        title = page.get_by_text("Objective: 1 goal_distance").first
        thumb = title.locator("xpath=..").get_by_role("slider").first
        ready.set()

        def press(i):
            presses.put(time.perf_counter())  # CLOCK_MONOTONIC: the server's clock too
            thumb.press("ArrowRight" if i % 2 == 0 else "ArrowLeft")

        _move_slider(lambda: steps.value, warmup, change_every, changes, done, press, repin)
        b.close()


def drive_socket(url, uuid, value, steps, warmup, change_every, changes, presses, ready, done, core=None) -> None:
    """A page on another machine, in a process of its own: receives every message the server sends a page, and
    sends the slider ``uuid``'s new value (``value`` +- :data:`SLIDER_STEP` in turn) every ``change_every`` planning
    steps as the page does, putting each send's time into ``presses``; draws nothing."""
    import os

    import msgspec
    import viser
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    if core is not None:
        os.sched_setaffinity(0, {core})
    received = [0, 0]  # messages, bytes

    def receive(ws):
        try:
            while True:
                m = ws.recv()
                received[0] += 1
                received[1] += len(m)
        except ConnectionClosed:
            return

    with connect(url.replace("http://", "ws://"), subprotocols=[f"viser-v{viser.__version__}"],
                 max_size=None) as ws:
        reader = threading.Thread(target=receive, args=(ws,), daemon=True)
        reader.start()
        # a page counts as connected once it has sent its camera, as the browser's page does on load
        ws.send(msgspec.msgpack.encode({"type": "ViewerCameraMessage", "wxyz": [1.0, 0.0, 0.0, 0.0],
                                        "position": [3.0, 3.0, 3.0], "fov": 1.0, "image_height": 800,
                                        "image_width": 1280, "near": 0.01, "far": 100.0,
                                        "look_at": [0.0, 0.0, 0.0], "up_direction": [0.0, 0.0, 1.0]}))
        while received[0] == 0:
            time.sleep(0.01)
        ready.set()

        def send(i):
            presses.put(time.perf_counter())
            update = {"value": value + (SLIDER_STEP if i % 2 == 0 else 0.0)}
            ws.send(msgspec.msgpack.encode({"type": "GuiUpdateMessage", "uuid": uuid, "updates": update}))

        _move_slider(lambda: steps.value, warmup, change_every, changes, done, send)
    print(f"socket page: received {received[0]} messages, {received[1] / 1e6:.1f} MB", flush=True)


def _other_threads_cpu() -> float:
    """CPU time [s] of this process's threads but the calling one, from /proc (0 where there is none)."""
    import os

    me, total = threading.get_native_id(), 0.0
    tasks = "/proc/self/task"
    for tid in os.listdir(tasks) if os.path.isdir(tasks) else []:
        if int(tid) == me:
            continue
        try:
            with open(f"{tasks}/{tid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:  # the thread ended
            continue
        total += (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    return total


def run_gui(args) -> dict:
    import multiprocessing

    from wmppi.gui.server import GuiApp

    app = GuiApp("push_box", device=args.device, port=_free_port(), samples=args.samples, seed=args.seed,
                 traces=args.traces)
    presses: list[float] = []
    ctx = multiprocessing.get_context("spawn")
    steps, queue = ctx.Value("i", 0), ctx.Queue()
    ready, done = ctx.Event(), ctx.Event()
    step, plan = app.step, app.planner.compute_action
    plan_clock = [0.0, 0.0]  # compute_action's wall and thread CPU time [s] over the measured steps

    def counted_step():
        step()
        steps.value = app.steps

    def timed_plan(*a, **k):
        wall, cpu = time.perf_counter(), time.thread_time()
        out = plan(*a, **k)
        plan_clock[0] += time.perf_counter() - wall
        plan_clock[1] += time.thread_time() - cpu
        return out

    app.step, app.planner.compute_action = counted_step, timed_plan

    def no_browser():  # the page's events put straight into the server's queue, as viser's thread does
        ready.set()
        value = app.doc.get("objective.1.weight")

        def put(i):
            t = time.perf_counter()
            presses.append(t)
            app.events.put(("set", "objective.1.weight", value + (SLIDER_STEP if i % 2 == 0 else 0.0), t))

        _move_slider(lambda: app.steps, args.warmup, args.change_every, args.changes, done, put)

    if args.page == "none":
        worker = threading.Thread(target=no_browser, daemon=True)
    elif args.page == "socket":
        slider = app.handles["objective.1.weight"]
        worker = ctx.Process(target=drive_socket, args=(app.url, slider._impl.uuid, float(slider.value), steps,
                                                        args.warmup, args.change_every, args.changes, queue, ready,
                                                        done, args.browser_core))
    else:
        worker = ctx.Process(target=drive_browser, args=(app.url, args.chromium, steps, args.warmup,
                                                         args.change_every, args.changes, queue, ready, done,
                                                         args.browser_core))
    worker.start()
    while not ready.is_set():  # serve the page while the browser loads it
        app.handle_events()
        app._draw(force=True)
        time.sleep(0.05)
    app.running = True
    app.serve(max_steps=args.warmup)
    app._plan_times.clear()
    first = app.steps
    plan_clock[:] = [0.0, 0.0]
    others = _other_threads_cpu()
    t0 = time.perf_counter()
    app.serve(max_steps=args.warmup + args.steps)
    wall = time.perf_counter() - t0
    others = _other_threads_cpu() - others
    plan_times = list(app._plan_times)
    done.set()
    worker.join(timeout=30)
    while not queue.empty():
        presses.append(queue.get())
    app.close()
    server_ms = [1e3 * (used - arrived) for arrived, used in app.changes]
    browser_ms = [1e3 * (used - pressed) for pressed, (_, used) in zip(presses, app.changes, strict=False)]
    return {"plan_rate": len(plan_times) / sum(plan_times), "loop_rate": (app.steps - first) / wall,
            "server_ms": server_ms, "browser_ms": browser_ms, "presses": len(presses),
            "plan_on_cpu": plan_clock[1] / plan_clock[0], "other_threads": others / wall}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--samples", type=int, default=128)
    parser.add_argument("--steps", type=int, default=150, help="measured closed-loop steps of each loop")
    parser.add_argument("--warmup", type=int, default=10)
    parser.add_argument("--traces", type=int, default=32)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--change-every", type=int, default=15, help="steps between two slider key presses")
    parser.add_argument("--changes", type=int, default=8)
    parser.add_argument("--chromium", default="/usr/bin/chromium")
    parser.add_argument("--browser-nice", type=int, default=19,
                        help="run the browser at this nice level (0: as the planner; default 19)")
    parser.add_argument("--pin", action="store_true",
                        help="the browser on the last core (its threads re-pinned every 0.5 s), this process "
                             "(planner and server) on the others")
    parser.add_argument("--page", choices=("browser", "socket", "none"), default="browser",
                        help="browser: headless Chromium here; socket: a page elsewhere, as the server sees it "
                             "(a websocket client that draws nothing); none: no page (the module docstring)")
    parser.add_argument("--rounds", type=int, default=2, help="gui runs, each followed by a run alone (default 2)")
    args = parser.parse_args(argv)
    import warp as wp

    wp.config.log_level = wp.LOG_WARNING
    device = wp.get_device(args.device)
    print(f"bench_gui: push_box pose 1 on {device.alias} ({device.name}), K={args.samples}, {args.steps} steps "
          f"after {args.warmup} warm-up steps, {args.traces} traces drawn", flush=True)
    pin, args.browser_core = "", None
    if args.pin and args.page != "none":
        import os

        cores = sorted(os.sched_getaffinity(0))
        if len(cores) < 2:
            parser.error("--pin needs at least two cores")
        os.sched_setaffinity(0, cores[:-1])
        args.browser_core = cores[-1]
        pin = f"taskset -c {cores[-1]} "
        print(f"the page on core {cores[-1]}, the planner and the server on {cores[:-1]}", flush=True)
    if (args.browser_nice or pin) and args.page == "browser":
        # the browser (software WebGL here) yields the cores to the planner, as if it ran on another machine
        wrapper = Path(tempfile.mkdtemp()) / "chromium"
        wrapper.write_text(f"#!/bin/sh\nexec {pin}nice -n {args.browser_nice} {args.chromium} \"$@\"\n")
        wrapper.chmod(0o755)
        args.chromium = str(wrapper)
    alone, guis = [run_alone(args)], []
    for _ in range(args.rounds):  # interleaved, so that a change of the machine's load shows in both
        guis.append(run_gui(args))
        alone.append(run_alone(args))
    alone_plan = statistics.median([a[0] for a in alone])
    alone_loop = statistics.median([a[1] for a in alone])
    gui_plan = statistics.median([g["plan_rate"] for g in guis])
    gui_loop = statistics.median([g["loop_rate"] for g in guis])
    what = {"none": "gui, no page", "socket": "gui + socket", "browser": "gui + page "}[args.page]
    print("run alone   planning " + ", ".join(f"{a[0]:.1f}" for a in alone) + f" it/s (median {alone_plan:.1f}); "
          "closed loop " + ", ".join(f"{a[1]:.1f}" for a in alone) + f" steps/s (median {alone_loop:.1f})")
    print(f"{what} planning " + ", ".join(f"{g['plan_rate']:.1f}" for g in guis) + f" it/s (median {gui_plan:.1f}, "
          f"{100 * (gui_plan / alone_plan - 1):+.1f} %); closed loop "
          + ", ".join(f"{g['loop_rate']:.1f}" for g in guis)
          + f" steps/s (median {gui_loop:.1f}, {100 * (gui_loop / alone_loop - 1):+.1f} %)")
    # the machine's speed drifts between rounds: each gui round against the runs alone just before and after it
    pairs = [g["plan_rate"] / a[0] for i, g in enumerate(guis) for a in (alone[i], alone[i + 1])]
    print(f"{what} planning against the runs alone on either side: " + ", ".join(f"{r:.3f}" for r in pairs)
          + f" (median {statistics.median(pairs):.3f})")
    print(f"{what} planning thread on the CPU for " + ", ".join(f"{g['plan_on_cpu']:.2f}" for g in guis)
          + " of compute_action's wall time; the process's other threads used "
          + ", ".join(f"{g['other_threads']:.3f}" for g in guis) + " of a core")
    for name in ("server_ms",) if args.page == "none" else ("browser_ms", "server_ms"):
        v = np.concatenate([np.asarray(g[name], dtype=np.float64) for g in guis])
        if v.size:
            print(f"latency from the {'change leaving the page' if name == 'browser_ms' else 'server receiving it'} "
                  f"to the end of the first planning step using it: median {np.median(v):.1f} ms, max {v.max():.1f} ms "
                  f"({v.size} changes)")
        else:
            print(f"latency ({name}): no change arrived")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
