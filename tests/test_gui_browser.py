"""``wmppi gui push_box --device cpu`` used as a person would, in headless Chromium (Debian's package, driven by
Playwright): the page draws the scene, Start moves the box, a weight slider changes the planner's weight, a bad value
is refused on the page, "Save task" writes a task that loads with the new weight, a closed tab leaves the server
running and Ctrl-C stops it without a traceback."""

import io
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
if CHROMIUM is None:
    pytest.skip("no Chromium on this machine (Debian: apt-get install -y chromium; .ci/run installs it)",
                allow_module_level=True)
playwright = pytest.importorskip("playwright.sync_api", reason="Playwright is missing: pip install 'wmppi[gui-test]'")
pytest.importorskip("viser", reason="the gui extra is missing: pip install 'wmppi[gui]'")

BROWSER_ARGS = ["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """``wmppi gui`` as a subprocess, its output collected line by line."""

    def __init__(self, out: Path):
        self.port = _free_port()
        self.lines: list[str] = []
        self.proc = subprocess.Popen(
            [sys.executable, "-X", "faulthandler", "-m", "wmppi.cli", "gui", "push_box", "--device", "cpu",
             "--samples", "32", "--traces", "8", "--port", str(self.port), "--out", str(out)],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=dict(os.environ, PYTHONUNBUFFERED="1"))
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))

    def wait_for(self, pattern: str, timeout: float = 60.0) -> re.Match:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for line in list(self.lines):
                m = re.search(pattern, line)
                if m:
                    return m
            if self.proc.poll() is not None:
                break
            time.sleep(0.1)
        raise AssertionError(f"no line matching {pattern!r} in the server's output:\n" + "\n".join(self.lines))

    @property
    def output(self) -> str:
        return "\n".join(self.lines)


def _box_pose(page) -> tuple[float, float]:
    m = re.search(r"box: x = (-?[\d.]+) m, y = (-?[\d.]+) m", page.inner_text("body"))
    assert m, page.inner_text("body")[:2000]
    return float(m.group(1)), float(m.group(2))


def _folder(page, title: str):
    """The page's folder whose title starts with ``title``, opened."""
    legend = page.get_by_text(title, exact=False).first
    folder = legend.locator("xpath=..")  # the folder's title is the first child of its frame
    if folder.locator("input:visible").count() == 0:
        legend.click()
        page.wait_for_timeout(300)
    return folder


def _canvas_pixels(page) -> np.ndarray:
    from PIL import Image

    box = page.locator("canvas").first.bounding_box()
    png = page.screenshot(clip=box)
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.float64)


def test_the_page_tunes_push_box_live_in_a_real_browser(tmp_path):
    from wmppi.task import load_task

    server = Server(tmp_path)
    try:
        url = server.wait_for(r"open (http://127\.0\.0\.1:\d+)", timeout=240).group(1)
        assert "this machine only (loopback)" in server.output
        with playwright.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=BROWSER_ARGS)
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            # a planner running beside the page on two cores can hold a key press past Playwright's 30 s default
            page.set_default_timeout(120000)
            page.goto(url)
            page.get_by_role("button", name="Start").wait_for(timeout=60000)
            page.wait_for_function("document.body.innerText.includes('box: x =')", timeout=60000)
            page.wait_for_timeout(2000)  # the scene's meshes arrive

            # the 3D canvas is drawn: many colours, not one cleared colour
            pixels = _canvas_pixels(page)
            assert pixels.shape[0] > 200 and pixels.shape[1] > 200
            assert pixels.std() > 10.0, pixels.std()
            assert len(np.unique(pixels.reshape(-1, 3)[::7], axis=0)) > 50

            # Start moves the box (its reported pose)
            start = _box_pose(page)
            page.get_by_role("button", name="Start").click()
            deadline = time.monotonic() + 90.0
            while _box_pose(page) == start and time.monotonic() < deadline:
                page.wait_for_timeout(250)
            moved = _box_pose(page)
            assert moved != start, (start, moved)

            # moving the goal_distance weight slider (keyboard on its thumb) changes the planner's weight
            folder = _folder(page, "Objective: 1 goal_distance")
            thumb = folder.get_by_role("slider").first
            thumb.focus()
            thumb.press("Home")  # the slider's lowest value: 0
            m = server.wait_for(r"set objective\.1\.weight = ([\d.e+-]+); the planner reads ([\d.e+-]+)")
            assert float(m.group(1)) == 0.0 and float(m.group(2)) == 0.0  # read back from the device
            thumb.press("ArrowRight")  # one step of 16 / 200
            m = server.wait_for(r"set objective\.1\.weight = 0\.08; the planner reads ([\d.e+-]+)")
            assert float(m.group(1)) == pytest.approx(0.08, rel=1e-6)
            server.wait_for(r"objective\.1\.weight: first planning step using it ended [\d.]+ ms after the change")
            page.wait_for_function("document.body.innerText.includes('the planner reads 0.08')", timeout=20000)

            # an invalid value is refused with a visible message, and the planner keeps its sigma
            noise = _folder(page, "Noise")
            sigma = noise.locator("input[type=text], input:not([type])").first
            sigma.fill("-1")
            sigma.press("Enter")
            page.wait_for_function("document.body.innerText.includes('Refused:')", timeout=20000)
            text = page.inner_text("body")
            assert "noise_sigma" in text and "must be >= 0" in text
            assert "set robots.0.controls.0.noise_sigma" not in server.output

            # "Save task" writes a YAML that loads and holds the new weight
            target = tmp_path / "tuned.yaml"
            box = page.get_by_text("task file", exact=True).locator(
                "xpath=ancestor::div[contains(@class, 'mantine-Flex-root')][1]").locator("input")
            box.fill(str(target))
            box.press("Enter")
            page.wait_for_timeout(300)
            page.get_by_role("button", name="Save task").click()
            server.wait_for(r"saved the task to .*tuned\.yaml")
            task = load_task(target)
            assert task.objective[1].weight == pytest.approx(0.08) and task.mppi["samples"] == 32
            page.close()  # a closed tab
            browser.close()
        time.sleep(2.0)
        assert server.proc.poll() is None, server.output  # the server keeps running
        steps = server.output.count("first planning step")
        assert steps >= 1
    finally:
        if server.proc.poll() is None:
            server.proc.send_signal(signal.SIGINT)  # Ctrl-C
            try:
                server.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                server.proc.send_signal(signal.SIGABRT)  # -X faulthandler: every thread's stack into the output
                time.sleep(3.0)
                server.proc.kill()
                raise AssertionError("Ctrl-C did not stop wmppi gui in 30 s:\n" + server.output) from None
    time.sleep(0.2)
    assert server.proc.returncode == 0, server.output
    assert "Traceback" not in server.output and "wmppi gui: stopped" in server.output, server.output
