"""The ``wmppi gui`` page: a viser server (through Newton's ViewerViser) that shows the scene with the live rollout
traces and plots, and tunes the task while it plans.

All planning, simulation and drawing runs in the thread of :meth:`GuiApp.serve`; the page's callbacks (viser's
threads) only queue events, which the loop applies between two planning steps. A live value goes into the
planner's device arrays (:mod:`wmppi.gui.live_params`); K, T, the noise's shape and the solver wait for "apply",
which builds a new planner. A value the task refuses is shown on the page and goes nowhere.
"""

from __future__ import annotations

import math
import queue
import time
from pathlib import Path

import numpy as np

from wmppi.config import ConfigError
from wmppi.gui.controls import Control, task_controls
from wmppi.gui.live_params import apply_live, is_live
from wmppi.gui.task_document import TaskDocument
from wmppi.task import TASKS_DIR

__all__ = ["GuiApp", "DRAW_RATE", "DRAW_SHARE"]

DRAW_RATE = 20.0
"""The scene, traces and plots are drawn at most this often [Hz]; planning runs as fast as it can."""
DRAW_SHARE = 0.05
"""...and drawing takes at most this share of the loop's time while planning runs (a slow draw, as on a CPU at a
large K, is drawn less often, so that the page costs planning little)."""


def _shipped_tasks() -> list[str]:
    return sorted(p.stem for p in TASKS_DIR.glob("*.yaml"))


class GuiApp:
    """The page and its planning loop.

    Args:
        task: a shipped task's name or a task YAML path.
        device: the Warp device of the planner and the world.
        host, port: where the page is served (loopback by default).
        samples: K (default: the task's).
        seed: seed of the noise and of the randomization.
        traces: rollouts drawn after each planning step.
        out: folder of saved tasks and recordings.
    """

    def __init__(self, task: str, *, device=None, host: str = "127.0.0.1", port: int = 8080, samples: int | None = None,
                 seed: int = 0, traces: int = 32, out: str | Path = "out/gui"):
        import warp as wp

        from wmppi.viewers import open_live_viewer

        self.device = wp.get_device(device)
        self.seed = int(seed)
        self.traces = int(traces)
        self.out = Path(out)
        self.samples = samples
        self.events: queue.SimpleQueue = queue.SimpleQueue()
        self.tasks = _shipped_tasks()
        self.task_arg = task
        if task not in self.tasks:
            self.tasks.append(task)
        self.doc = self._document(task)
        self.pose = self.doc.task.default_pose
        self.viewer = open_live_viewer("viser", host=host, port=port)
        self.server = self.viewer.server
        for handle in getattr(self.viewer, "_simulation_gui_handles", {}).values():
            handle.visible = False  # the viewer's own pause/step/reset: this page has its own
        self.running = False
        self.step_requested = False
        self.stop_requested = False  # set by Ctrl-C (wmppi gui's handler): serve returns after the current step
        self.file_recorder = None
        self.pending: dict[str, object] = {}  # values waiting for "apply"
        self.handles: dict[str, object] = {}
        self.changes: list[tuple[float, float]] = []  # live changes: (arrival, end of the first step using it) [s]
        self._waiting: list[tuple[str, float]] = []
        self._last_draw = 0.0
        self._draw_time = 0.0  # [s] of the last draw
        self._last_status = 0.0
        self._plan_times: list[float] = []
        self.steps = 0
        self._build_page()
        self._rebuild()

    # ------------------------------------------------------------------------------------------------------------
    def _document(self, task: str) -> TaskDocument:
        return TaskDocument(task, {} if self.samples is None else {"mppi.samples": self.samples})

    @property
    def url(self) -> str:
        """The page's address."""
        host = self.server.get_host()
        return f"http://{'127.0.0.1' if host in ('0.0.0.0', '') else host}:{self.server.get_port()}"

    def log(self, line: str) -> None:
        print(f"wmppi gui: {line}", flush=True)

    def message(self, text: str, *, error: bool = False) -> None:
        """Show ``text`` on the page (and in the log)."""
        self.log(text)
        self.message_box.content = f"**{'Refused' if error else 'OK'}:** {text}"

    # ------------------------------------------------------------------------------------------------------------
    def _build_page(self) -> None:
        gui = self.server.gui
        self.message_box = gui.add_markdown("Ready.", order=-10.0)
        self.status_box = gui.add_markdown("", order=-9.0)
        with gui.add_folder("Run", order=-8.0):
            self.task_pick = gui.add_dropdown("task", self.tasks, initial_value=self.task_arg)
            self.pose_pick = gui.add_dropdown("pose", list(self.doc.task.poses), initial_value=self.pose)
            start = gui.add_button("Start")
            pause = gui.add_button("Pause")
            step = gui.add_button("Step")
            reset = gui.add_button("Reset")
            seed = gui.add_button("New seed")
            self.apply_button = gui.add_button("Apply (new planner)")
            self.save_path = gui.add_text("task file", str(self.out / f"{self.doc.task.name}_tuned.yaml"))
            save = gui.add_button("Save task")
            self.record_path = gui.add_text("recording", str(self.out / f"{self.doc.task.name}.viser"))
            self.record_button = gui.add_button("Record")
        for button, event in ((start, "start"), (pause, "pause"), (step, "step"), (reset, "reset"), (seed, "seed"),
                              (self.apply_button, "apply"), (save, "save"), (self.record_button, "record")):
            button.on_click(lambda _e, name=event: self.events.put((name,)))
        self.task_pick.on_update(lambda e: e.client_id is not None and self.events.put(("task", e.target.value)))
        self.pose_pick.on_update(lambda e: e.client_id is not None and self.events.put(("pose", e.target.value)))
        self._build_controls()

    def _build_controls(self) -> None:
        for handle in self.handles.values():
            handle.remove()
        for folder in getattr(self, "_folders", []):
            folder.remove()
        self.handles, self._folders, folders = {}, [], {}
        gui = self.server.gui
        for i, c in enumerate(task_controls(self.doc.task)):
            if c.folder not in folders:
                folders[c.folder] = gui.add_folder(c.folder, order=20.0 + i, expand_by_default=c.folder == "Temperature"
                                                   or c.folder.startswith("Objective: 1 "))
                self._folders.append(folders[c.folder])
            with folders[c.folder]:
                handle = self._add_control(c)
            self.handles[c.key] = handle
            handle.on_update(lambda e, key=c.key: e.client_id is not None
                             and self.events.put(("set", key, e.target.value, time.perf_counter())))

    def _add_control(self, c: Control):
        gui = self.server.gui
        hint = f"{c.doc}{' [' + c.unit + ']' if c.unit and '[' not in c.doc else ''}" + \
            ("" if c.live else " (needs 'Apply')")
        label = c.label + ("" if c.live else " *")
        if c.kind == "choice":
            return gui.add_dropdown(label, c.choices, initial_value=c.value, hint=hint)
        if c.kind == "int":
            return gui.add_number(label, int(c.value), step=1, hint=hint)
        if c.key.endswith(".weight"):  # a slider over 0 to 4 times the task's weight; any finite value typed
            top = max(1.0, 4.0 * abs(float(c.value)))
            return gui.add_slider(label, min=0.0, max=top, step=top / 200.0, initial_value=float(c.value), hint=hint)
        if c.lower is not None and c.upper is not None:
            return gui.add_slider(label, min=c.lower, max=c.upper, step=(c.upper - c.lower) / 100.0,
                                  initial_value=float(c.value), hint=hint)
        return gui.add_number(label, float(c.value), step=abs(float(c.value)) / 10.0 or 0.1, hint=hint)

    # ------------------------------------------------------------------------------------------------------------
    def _rebuild(self) -> None:
        """A new planner and world from the document (K, T, solver, seed, pose): shows a busy indicator."""
        from wmppi.planner import Planner
        from wmppi.recorder import Recorder, scene_camera
        from wmppi.world import SimulatedWorld

        task = self.doc.task
        self.apply_button.disabled = True
        self.status_box.content = f"**Busy:** building the planner (K={task.mppi_config().samples}) ..."
        t0 = time.perf_counter()
        self.planner = Planner(task, pose=self.pose, seed=self.seed, device=self.device, traces=self.traces)
        self.world = SimulatedWorld(task, pose=self.pose, seed=self.seed, device=self.device)
        p = task.pose(self.pose)
        points = [self.world.pose_of(task.success.actor)[:3], self.world.pose_of(task.robot.name)[:3],
                  (p.goal[0], p.goal[1], p.goal_height)]
        fps = max(1, int(round(1.0 / task.simulation.dt)))
        self.recorder = Recorder(None, self.world.sim.model, fps=fps, viewer=self.viewer,
                                 trace_lift=0.25 if p.goal_height == 0.0 else 0.0)
        self._set_camera(*scene_camera(points))  # after the model: it sets the viewer's up axis
        self.distance, self.yaw_error = self._goal_errors()
        self.pending.clear()
        self.steps = 0
        self._plan_times.clear()
        self.apply_button.disabled = False
        self.log(f"built the planner: {task.name} pose {self.pose}, K={self.planner.config.samples}, "
                 f"T={self.planner.config.horizon}, solver {task.simulation.solver}, seed {self.seed} "
                 f"({time.perf_counter() - t0:.1f} s)")
        self._draw(force=True)

    def _goal_errors(self) -> tuple[float, float]:
        from wmppi.episode import goal_errors

        task = self.doc.task
        return goal_errors(task, self.pose, self.world.pose_of(task.success.actor))

    def _set_camera(self, position, target) -> None:
        import warp as wp

        d = np.asarray(target, dtype=np.float64) - np.asarray(position, dtype=np.float64)
        pitch = math.degrees(math.atan2(d[2], math.hypot(d[0], d[1])))
        yaw = math.degrees(math.atan2(d[1], d[0]))
        self.viewer.set_camera(wp.vec3(*(float(x) for x in position)), pitch=pitch, yaw=yaw)

    # ------------------------------------------------------------------------------------------------------------
    def _handle(self, event) -> None:
        kind = event[0]
        if kind == "start":
            self.running = True
        elif kind == "pause":
            self.running = False
        elif kind == "step":
            self.running, self.step_requested = False, True
        elif kind == "reset":
            self.running = False
            self._rebuild()
        elif kind == "seed":
            self.seed += 1
            self.running = False
            self._rebuild()
            self.message(f"new randomization seed {self.seed}")
        elif kind == "apply":
            self.running = False
            self._rebuild()
            self.message("applied: a new planner")
        elif kind == "save":
            try:
                path = self.doc.save(self.save_path.value)
            except OSError as e:
                self.message(f"cannot write {self.save_path.value}: {e}", error=True)
                return
            self.message(f"saved the task to {path} (wmppi run {path})")
        elif kind == "record":
            self._toggle_recording()
        elif kind == "task":
            self._switch_task(event[1])
        elif kind == "pose":
            self.pose, self.running = event[1], False
            self._rebuild()
        elif kind == "set":
            self._set(*event[1:])

    def _set(self, key: str, value, t_event: float) -> None:
        old_data, old_task = self.doc.data, self.doc.task
        try:
            if isinstance(value, float) and not math.isfinite(value):
                raise ConfigError(f"field '{key}': must be a finite number, got {value}")
            self.doc.set(key, value)
            if is_live(key):
                read_back = apply_live(self.planner, key, value)
                self._waiting.append((key, t_event))
                self.message(f"set {key} = {value:g}; the planner reads {read_back:g} from the next planning step")
            else:
                self.pending[key] = value
                self.message(f"{key} = {value} waits for 'Apply (new planner)'")
        except (ConfigError, ValueError) as e:
            self.doc.data, self.doc.task = old_data, old_task
            handle = self.handles.get(key)
            if handle is not None:
                handle.value = self.doc.get(key)
            self.message(str(e), error=True)

    def _switch_task(self, task: str) -> None:
        try:
            doc = self._document(task)
        except ConfigError as e:
            self.message(str(e), error=True)
            return
        self.doc, self.running = doc, False
        self.pose = doc.task.default_pose
        self.pose_pick.options = list(doc.task.poses)
        self.pose_pick.value = self.pose
        self.save_path.value = str(self.out / f"{doc.task.name}_tuned.yaml")
        self.record_path.value = str(self.out / f"{doc.task.name}.viser")
        self._build_controls()
        self._rebuild()

    def _toggle_recording(self) -> None:
        from wmppi.recorder import Recorder

        if self.file_recorder is None:
            task = self.doc.task
            try:
                self.file_recorder = Recorder(self.record_path.value, self.world.sim.model,
                                              fps=max(1, int(round(1.0 / task.simulation.dt))))
            except (ValueError, ImportError, OSError) as e:
                self.message(str(e), error=True)
                return
            self.record_button.label = "Stop recording"
            self.message(f"recording to {self.record_path.value}")
        else:
            path = self.file_recorder.close()
            frames = self.file_recorder.frames
            self.file_recorder = None
            self.record_button.label = "Record"
            self.message(f"wrote {path} ({frames} frames)")

    # ------------------------------------------------------------------------------------------------------------
    def step(self) -> None:
        """One closed-loop step: plan, apply the command, advance the world, draw (at most :data:`DRAW_RATE`)."""
        t0 = time.perf_counter()
        command = self.planner.compute_action(self.world.observe())
        t1 = time.perf_counter()
        self._plan_times.append(t1 - t0)
        self.world.apply(command)
        self.world.advance()
        self.steps += 1
        for key, t_event in self._waiting:
            self.changes.append((t_event, t1))
            self.log(f"{key}: first planning step using it ended {1e3 * (t1 - t_event):.1f} ms after the change")
        self._waiting.clear()
        self.distance, self.yaw_error = self._goal_errors()
        scalars = self._scalars(t1 - t0)
        if self.file_recorder is not None:
            self.file_recorder.record(self.world.sim.state, time=self.world.time, traces=self.planner.trace_frame(),
                                      scalars=scalars)
        self._draw(scalars=scalars)

    def _scalars(self, plan_time: float) -> dict[str, float]:
        d = self.planner.diagnostics()
        return {"min_cost": d.min_cost, "eta": d.eta, "beta": d.beta, "planning_rate_hz": 1.0 / max(plan_time, 1e-9),
                "distance_m": self.distance, "yaw_error_rad": self.yaw_error}

    def _draw(self, *, scalars: dict | None = None, force: bool = False) -> None:
        now = time.perf_counter()
        interval = max(1.0 / DRAW_RATE, self._draw_time / DRAW_SHARE if self.running else 0.0)
        if not force and now - self._last_draw < interval:
            return
        self._last_draw = now
        traces = self.planner.trace_frame() if self.steps else None
        self.recorder.record(self.world.sim.state, time=self.world.time, traces=traces,
                             scalars=scalars if scalars is not None else {})
        self._status()
        self._draw_time = time.perf_counter() - now

    def _status(self) -> None:
        from wmppi.episode import yaw_of

        task = self.doc.task
        actor = task.success.actor
        p = self.world.pose_of(actor)
        rate = len(self._plan_times[-20:]) / max(sum(self._plan_times[-20:]), 1e-9) if self._plan_times else 0.0
        distance = self.distance
        tol = task.success.position_tolerance
        lines = [f"**{task.name}** pose {self.pose}, seed {self.seed}, K={self.planner.config.samples}, "
                 f"{'running' if self.running else 'paused'}",
                 f"t = {self.world.time:.2f} s, step {self.steps}, planning {rate:.1f} Hz",
                 f"{actor}: x = {p[0]:.3f} m, y = {p[1]:.3f} m, yaw = {yaw_of(p[3:7]):.3f} rad",
                 f"distance to goal {distance:.3f} m (tolerance {tol:g} m)"
                 f"{', touched an obstacle' if self.world.touched_forbidden else ''}"]
        if self.pending:
            lines.append("waiting for Apply: " + ", ".join(f"{k} = {v}" for k, v in self.pending.items()))
        self.status_box.content = "  \n".join(lines)

    # ------------------------------------------------------------------------------------------------------------
    def serve(self, *, max_steps: int | None = None) -> None:
        """Run until :attr:`stop_requested` (Ctrl-C) or ``max_steps`` planning steps: apply the page's events between
        steps. The stop is checked between steps, so that no library call is cut off halfway (a lock left held)."""
        while not self.stop_requested and self.viewer.is_running() and (max_steps is None or self.steps < max_steps):
            self.handle_events()
            if self.running or self.step_requested:
                self.step_requested = False
                self.step()
            else:
                self._draw()
                time.sleep(0.02)

    def handle_events(self) -> None:
        """Apply the page's queued events (call it between planning steps)."""
        while True:
            try:
                event = self.events.get_nowait()
            except queue.Empty:
                return
            try:
                self._handle(event)
            except Exception as e:  # noqa: BLE001 - one bad event must not stop the server
                self.message(f"{event[0]} failed: {type(e).__name__}: {e}", error=True)

    def close(self) -> None:
        if self.file_recorder is not None:
            self.file_recorder.close()
            self.file_recorder = None
        self.viewer.close()
