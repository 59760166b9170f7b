"""A recorder any control loop calls each step: the world as controlled, the goal, and what the planner tried.

    recorder = Recorder("run.mp4", world.sim.model, fps=25)        # or a live viewer: Recorder.live("viser", ...)
    for step in range(steps):
        command = planner.compute_action(world.observe())
        ...
        recorder.record(world.sim.state, time=t, traces=planner.trace_frame(), scalars={"min_cost": c})
    recorder.close()

Rollout traces (:class:`~wmppi.traces.TraceFrame`) are drawn with one ``log_lines`` call for all chosen rollouts,
coloured by cost rank (green: low, red: high), with the lowest-cost rollout (yellow) and the weighted plan path
(cyan) apart; scalars go to ``log_scalar`` (plotted by the viewers that plot). A recording also writes
``FILE.traces.npz`` beside it: every frame's traces, readable with :func:`load_traces`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import warp as wp

from wmppi.traces import TraceFrame
from wmppi.viewers import open_live_viewer, open_recording_viewer

__all__ = ["Recorder", "cost_colors", "load_traces", "scene_camera", "traces_path"]

BEST_COLOR = (1.0, 0.85, 0.1)
PLAN_COLOR = (0.1, 0.8, 1.0)


def traces_path(path: str | Path) -> Path:
    """Where a recording's traces go: ``FILE.traces.npz`` beside ``FILE``."""
    path = Path(path)
    return path.with_name(path.name + ".traces.npz")


def load_traces(path: str | Path) -> dict[str, np.ndarray]:
    """A recording's traces: ``time (F,)``, ``paths (F, B, N, T, 3)``, ``costs (F, N)``, ``best (F, B, T, 3)``,
    ``best_index (F,)``, ``plan (F, B, T, 3)``, ``samples (N,)``, ``bodies (B,)`` and each scalar ``(F,)``."""
    with np.load(traces_path(path) if not str(path).endswith(".traces.npz") else path) as data:
        return {k: data[k] for k in data.files}


def cost_colors(costs: np.ndarray) -> np.ndarray:
    """``(N, 3)`` RGB colours by cost rank: green for the lowest, red for the highest (grey for a bad sample)."""
    costs = np.asarray(costs, dtype=np.float64)
    finite = np.isfinite(costs)
    v = np.zeros(costs.shape)
    if finite.sum() > 1:
        ranks = np.argsort(np.argsort(costs[finite]))
        v[finite] = ranks / (finite.sum() - 1)
    colors = np.stack([0.15 + 0.8 * v, 0.85 - 0.7 * v, 0.2 * np.ones_like(v)], axis=-1)
    colors[~finite] = 0.5
    return colors.astype(np.float32)


def scene_camera(points) -> tuple[np.ndarray, np.ndarray]:
    """``(position, target)`` [m] of a camera that sees ``points`` (``(P, 3)``) from the side (-y) and above."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    target = 0.5 * (p.min(axis=0) + p.max(axis=0))
    span = max(float(np.ptp(p[:, :2], axis=0).max()), 0.5) + 0.6
    return target + np.array([0.0, -1.3 * span, 1.0 * span]), target


def _segments(paths: np.ndarray, colors: np.ndarray):
    """Line segments between consecutive points of ``paths`` (``(..., T, 3)``), one colour per path; segments
    with a non-finite end, and points (a body at rest), are dropped."""
    starts = paths[..., :-1, :].reshape(-1, 3)
    ends = paths[..., 1:, :].reshape(-1, 3)
    per_path = paths.shape[-2] - 1
    cols = np.repeat(colors.reshape(-1, 3), per_path, axis=0)
    keep = np.all(np.isfinite(starts), axis=1) & np.all(np.isfinite(ends), axis=1)
    keep[keep] = np.linalg.norm(ends[keep] - starts[keep], axis=1) > 1e-6
    return starts[keep], ends[keep], cols[keep]


class Recorder:
    """Writes (or shows) a controlled world step by step in one of Newton's viewers.

    Args:
        target: a recording's path, its format chosen by the extension (:data:`wmppi.viewers.RECORD_FORMATS`).
        model: the Newton model whose states :meth:`record` draws (e.g. ``SimulatedWorld(...).sim.model``).
        fps: frames per simulated second (the control rate, ``1 / simulation.dt``).
        width, height: off-screen frame size [pixels] (``.mp4``, ``.png``).
        camera: ``(position, target)`` [m] of the camera (default: the viewer's).
        viewer: an already open Newton viewer to draw into instead of ``target`` (see :meth:`live`).
        trace_lift: draw the traces this far above the traced bodies' origins [m] (0: where they are; a short
            path of a box's centre is otherwise hidden inside the box). The recorded traces are not lifted.
    """

    def __init__(self, target: str | Path | None, model, *, fps: int = 25, width: int = 640, height: int = 480,
                 camera=None, viewer=None, trace_lift: float = 0.0):
        if int(fps) < 1 or int(width) < 16 or int(height) < 16:
            raise ValueError(f"Recorder: fps must be >= 1 and width, height >= 16 [pixels], got {fps}, {width}, "
                             f"{height}")
        self.trace_lift = float(trace_lift)
        self.path = None if target is None else Path(target)
        self.fps = int(fps)
        if viewer is None:
            if self.path is None:
                raise ValueError("Recorder: give a recording's path or an open viewer")
            self.path.parent.mkdir(parents=True, exist_ok=True)
            viewer, self.kind = open_recording_viewer(self.path, width=width, height=height, fps=self.fps)
        else:
            self.kind = "live"
        self.viewer = viewer
        self.frames = 0
        self._writer = None
        self._frame = None
        self._still = self.kind == "frames" and self.path.suffix.lower() == ".png"
        self._unrendered = False
        self._width, self._height = int(width), int(height)
        self._traces: list[tuple[float, TraceFrame]] = []
        self._scalars: dict[str, list[float]] = {}
        viewer.set_model(model)
        renderer = getattr(viewer, "renderer", None)
        if hasattr(renderer, "line_width"):
            renderer.line_width = 2.5  # [pixels]
        cam = getattr(viewer, "camera", None)
        if camera is not None and hasattr(cam, "look_at"):  # ViewerGL's camera; the others keep their own
            position, look = camera
            cam.pos = type(cam.pos)(*(float(x) for x in position))
            cam.look_at(type(cam.pos)(*(float(x) for x in look)))
        if self.kind == "frames" and self.path.suffix.lower() == ".mp4":
            import imageio

            self._writer = imageio.get_writer(str(self.path), fps=self.fps, codec="libx264", quality=7,
                                              macro_block_size=8)

    @classmethod
    def live(cls, kind: str, model, *, fps: int = 25, camera=None, host: str = "127.0.0.1", port: int = 8080,
             usd_path: str | Path = "wmppi.usda", trace_lift: float = 0.0) -> Recorder:
        """Draw into a live viewer (``gl``, ``viser``, ``rerun``, ``usd``: :func:`wmppi.viewers.open_live_viewer`)."""
        viewer = open_live_viewer(kind, host=host, port=port, usd_path=usd_path, fps=fps)
        return cls(None, model, fps=fps, camera=camera, viewer=viewer, trace_lift=trace_lift)

    @property
    def is_running(self) -> bool:
        """False once a live viewer's window was closed."""
        return bool(self.viewer.is_running())

    def record(self, state, *, time: float, traces: TraceFrame | None = None,
               scalars: Mapping[str, float] | None = None) -> None:
        """Draw one frame: ``state`` (of the model given), the traces of the last planning step, and scalars.

        Args:
            state: a ``newton.State`` of the model.
            time: the frame's time [s].
            traces: what the planner tried (``Planner.trace_frame()``), or None.
            scalars: named values to plot (min cost, eta, beta, planning rate [Hz], ...).
        """
        v = self.viewer
        v.begin_frame(float(time))
        v.log_state(state)
        if traces is not None:
            self._log_traces(traces)
            if self.path is not None:
                self._traces.append((float(time), traces))
        for name, value in (scalars or {}).items():
            v.log_scalar(f"planner/{name}", float(value))
            if self.path is not None:
                self._scalars.setdefault(name, []).append(float(value))
        self.frames += 1
        if self._still:
            self._unrendered = True  # a still renders only its last frame (at close or last_frame())
            return
        v.end_frame()
        if self._writer is not None:  # a still (.png) reads only the last frame, at close
            self._writer.append_data(self._read_frame())

    def _read_frame(self) -> np.ndarray:
        if self._unrendered:
            self.viewer.end_frame()
            self._unrendered = False
        if self._frame is None:
            self._frame = wp.empty((self._height, self._width, 3), dtype=wp.uint8, device=self.viewer.device)
        return self.viewer.get_frame(output=self._frame).numpy()

    def last_frame(self) -> np.ndarray | None:
        """``(H, W, 3)`` RGB copy of the last off-screen frame (``.mp4``, ``.png``; None for other formats)."""
        return self._read_frame().copy() if self.kind == "frames" and self.frames else None

    def _log_traces(self, f: TraceFrame) -> None:
        v = self.viewer
        d = getattr(v, "device", None) or "cpu"  # where the viewer wants its arrays
        colors = np.broadcast_to(cost_colors(f.costs)[None], f.paths.shape[:2] + (3,))
        for name, paths, cols in (("rollouts", f.paths, colors),
                                  ("best", f.best, np.broadcast_to(np.float32(BEST_COLOR), f.best.shape[:1] + (3,))),
                                  ("plan", f.plan, np.broadcast_to(np.float32(PLAN_COLOR), f.plan.shape[:1] + (3,)))):
            if name == "best" and f.best_index < 0:
                v.log_lines(f"traces/{name}", None, None, None, hidden=True)
                continue
            starts, ends, c = _segments(np.asarray(paths, dtype=np.float32), np.asarray(cols, dtype=np.float32))
            starts[:, 2] += self.trace_lift
            ends[:, 2] += self.trace_lift
            v.log_lines(f"traces/{name}", wp.array(starts, dtype=wp.vec3, device=d),
                        wp.array(ends, dtype=wp.vec3, device=d), wp.array(c, dtype=wp.vec3, device=d))

    def close(self) -> Path | None:
        """Finish the recording (encode, save, write the traces beside it); returns its path."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        if self.kind == "frames" and self.path.suffix.lower() == ".png" and self.frames:
            import imageio

            imageio.imwrite(str(self.path), self._read_frame())
        if self.kind == "rerun":
            import rerun as rr

            rr.disconnect()
        self.viewer.close()
        if self.path is not None and self._traces:
            fr = [t for _, t in self._traces]
            n = len(self._traces)
            extra = {k: np.asarray(v[-n:], dtype=np.float64) for k, v in self._scalars.items() if len(v) >= n}
            np.savez_compressed(traces_path(self.path), time=np.array([t for t, _ in self._traces]),
                                paths=np.stack([f.paths for f in fr]), costs=np.stack([f.costs for f in fr]),
                                best=np.stack([f.best for f in fr]), plan=np.stack([f.plan for f in fr]),
                                best_index=np.array([f.best_index for f in fr]), samples=fr[-1].samples,
                                bodies=np.array(fr[-1].bodies), **extra)
        return self.path
