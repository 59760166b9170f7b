"""Planning rate with ``wmppi gui``'s page open in a browser against ``wmppi run`` alone, and the latency from a
slider change to the first planning step that uses it.

    python benchmarks/bench_gui.py --device cpu --samples 128 --steps 150

Both loops plan push_box pose 1 from the same seed on the same device. "run alone" is :func:`wmppi.episode.run_episode`
(what ``wmppi run`` calls); "gui" is :class:`wmppi.gui.server.GuiApp` with headless Chromium connected (Debian's
``chromium``, driven by Playwright in a thread), which presses the goal_distance weight slider's arrow key every
``--change-every`` steps; the browser runs at nice 19 (``--browser-nice``), as if it were on another machine:
here its WebGL is software rendering on the planner's cores. Runs alone and with the page interleave
(``--rounds``). Printed: the planning rate (iterations per second of ``compute_action``'s time) and the
closed loop's steps per wall second of each, and the latency from the key press in the browser (and from the
server's receipt of the change) to the end of the first planning step that uses the new weight [ms].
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


def run_gui(args) -> dict:
    from playwright.sync_api import sync_playwright

    from wmppi.gui.server import GuiApp

    app = GuiApp("push_box", device=args.device, port=_free_port(), samples=args.samples, seed=args.seed,
                 traces=args.traces)
    presses: list[float] = []
    ready, done = threading.Event(), threading.Event()

    def browser():
        with sync_playwright() as p:
            b = p.chromium.launch(executable_path=args.chromium,
                                  args=["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader"])
            page = b.new_page(viewport={"width": 1280, "height": 800})
            page.goto(app.url)
            page.get_by_role("button", name="Start").wait_for(timeout=60000)
            title = page.get_by_text("Objective: 1 goal_distance").first
            thumb = title.locator("xpath=..").get_by_role("slider").first
            ready.set()
            pressed = 0
            while not done.is_set():
                if app.steps >= args.warmup + (pressed + 1) * args.change_every and pressed < args.changes:
                    presses.append(time.perf_counter())
                    thumb.press("ArrowRight" if pressed % 2 == 0 else "ArrowLeft")
                    pressed += 1
                page.wait_for_timeout(5)
            b.close()

    def no_browser():  # the page's events put straight into the server's queue, as viser's thread does
        ready.set()
        pressed, value = 0, app.doc.get("objective.1.weight")
        while not done.is_set():
            if app.steps >= args.warmup + (pressed + 1) * args.change_every and pressed < args.changes:
                value += 0.08 if pressed % 2 == 0 else -0.08
                t = time.perf_counter()
                presses.append(t)
                app.events.put(("set", "objective.1.weight", value, t))
                pressed += 1
            time.sleep(0.005)

    thread = threading.Thread(target=no_browser if args.no_browser else browser, daemon=True)
    thread.start()
    while not ready.is_set():  # serve the page while the browser loads it
        app.handle_events()
        app._draw(force=True)
        time.sleep(0.05)
    app.running = True
    app.serve(max_steps=args.warmup)
    app._plan_times.clear()
    first = app.steps
    t0 = time.perf_counter()
    app.serve(max_steps=args.warmup + args.steps)
    wall = time.perf_counter() - t0
    plan_times = list(app._plan_times)
    done.set()
    thread.join(timeout=30)
    app.close()
    server_ms = [1e3 * (used - arrived) for arrived, used in app.changes]
    browser_ms = [1e3 * (used - pressed) for pressed, (_, used) in zip(presses, app.changes, strict=False)]
    return {"plan_rate": len(plan_times) / sum(plan_times), "loop_rate": (app.steps - first) / wall,
            "server_ms": server_ms, "browser_ms": browser_ms, "presses": len(presses)}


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
    parser.add_argument("--no-browser", action="store_true",
                        help="no page open: the server alone, its slider events put into its queue directly")
    parser.add_argument("--rounds", type=int, default=2, help="gui runs, each followed by a run alone (default 2)")
    args = parser.parse_args(argv)
    import warp as wp

    wp.config.log_level = wp.LOG_WARNING
    device = wp.get_device(args.device)
    print(f"bench_gui: push_box pose 1 on {device.alias} ({device.name}), K={args.samples}, {args.steps} steps "
          f"after {args.warmup} warm-up steps, {args.traces} traces drawn", flush=True)
    if args.browser_nice and not args.no_browser:
        # the browser (software WebGL here) yields the cores to the planner, as if it ran on another machine
        wrapper = Path(tempfile.mkdtemp()) / "chromium"
        wrapper.write_text(f"#!/bin/sh\nexec nice -n {args.browser_nice} {args.chromium} \"$@\"\n")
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
    what = "gui, no page" if args.no_browser else "gui + page "
    print("run alone   planning " + ", ".join(f"{a[0]:.1f}" for a in alone) + f" it/s (median {alone_plan:.1f}); "
          "closed loop " + ", ".join(f"{a[1]:.1f}" for a in alone) + f" steps/s (median {alone_loop:.1f})")
    print(f"{what} planning " + ", ".join(f"{g['plan_rate']:.1f}" for g in guis) + f" it/s (median {gui_plan:.1f}, "
          f"{100 * (gui_plan / alone_plan - 1):+.1f} %); closed loop "
          + ", ".join(f"{g['loop_rate']:.1f}" for g in guis)
          + f" steps/s (median {gui_loop:.1f}, {100 * (gui_loop / alone_loop - 1):+.1f} %)")
    for name in ("server_ms",) if args.no_browser else ("browser_ms", "server_ms"):
        v = np.concatenate([np.asarray(g[name], dtype=np.float64) for g in guis])
        if v.size:
            print(f"latency from the {'key press in the browser' if name == 'browser_ms' else 'server receiving it'} "
                  f"to the end of the first planning step using it: median {np.median(v):.1f} ms, max {v.max():.1f} ms "
                  f"({v.size} changes)")
        else:
            print(f"latency ({name}): no change arrived")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
