"""The evaluation harness of the seed paper's Table I: many closed-loop episodes per pose, summarised.

Every episode ``i`` of a pose runs with seed ``seed + i``: the simulated world and the K rollout worlds are
randomized afresh (see :func:`wmppi.episode.run_episode`). The result is written as ``results.json``
(every episode and a summary per pose), ``table.md`` (the paper's Table I: success rate and time to goal)
and ``TASK.png`` (the object's paths, the minimum cost and eta over time).

```python
from wmppi.evaluation import evaluate, write_results

result = evaluate("push_box", runs=5, samples=64, device="cpu")
print(write_results(result, "out/eval/push_box"))
```
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from wmppi.task import TaskConfig, load_task

__all__ = ["EpisodeRecord", "PoseSummary", "EvaluationResult", "ProgressBar", "check_arguments", "evaluate",
           "summarize", "markdown_table", "write_results", "plot", "git_commit"]

_PY_NAMES = {"runs": "runs", "samples": "samples", "max_time": "max_time", "poses": "poses"}
_RECORD_FIELDS = ("pose", "seed", "success", "time_to_goal", "steps", "plan_time_mean", "final_distance",
                  "final_yaw_error", "touched_forbidden", "real_time_factor", "peak_speed")


@dataclasses.dataclass
class EpisodeRecord:
    """One episode of an evaluation.

    Attributes:
        pose: the problem configuration.
        seed: the episode's seed (noise, world and rollout randomization).
        success: the task's criterion was met, and held for its ``hold_time``, before the time limit.
        time_to_goal: simulated time when it began to hold [s]; None on failure.
        steps: control steps taken.
        plan_time_mean: mean wall time of one planning iteration [s].
        final_distance: the object's distance to the goal at the end [m].
        final_yaw_error: the object's yaw error at the end [rad].
        touched_forbidden: a forbidden contact happened.
        real_time_factor: of the world simulation alone.
        peak_speed: the object's largest displacement over one control step, divided by the step [m/s] (a
            physics glitch shows here).
        path: ``(steps + 1, 3)`` positions of the object [m] (not written to JSON).
        costs: minimum rollout cost per step (not written to JSON).
        etas: eta per step (not written to JSON).
    """

    pose: str
    seed: int
    success: bool
    time_to_goal: float | None
    steps: int
    plan_time_mean: float
    final_distance: float
    final_yaw_error: float
    touched_forbidden: bool
    real_time_factor: float
    peak_speed: float
    path: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 3)), repr=False)
    costs: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0), repr=False)
    etas: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0), repr=False)

    @classmethod
    def from_result(cls, pose: str, seed: int, result) -> EpisodeRecord:
        """The record of one :func:`~wmppi.episode.run_episode` result (an ``EpisodeResult``), with pose and seed."""
        from wmppi.episode import EpisodeResult

        values = {f.name: getattr(result, f.name) for f in dataclasses.fields(EpisodeResult)}
        return cls(pose=pose, seed=seed, **values)

    def to_dict(self) -> dict[str, Any]:
        """The JSON record: the scalar fields, non-finite numbers as None."""
        return {name: _jsonable(getattr(self, name)) for name in _RECORD_FIELDS}


@dataclasses.dataclass(frozen=True)
class PoseSummary:
    """The Table I row of one pose.

    Attributes:
        pose: the problem configuration.
        runs: episodes run.
        successes: episodes that succeeded.
        success_rate: ``successes / runs``.
        time_to_goal_mean: mean time to goal over the successful episodes [s]; None when none succeeded.
        time_to_goal_std: sample standard deviation (``ddof=1``) of the same [s]; 0 for one success, None for none.
        plan_time_mean: mean planning time per step over all episodes [s].
        touched_forbidden: episodes with a forbidden contact.
    """

    pose: str
    runs: int
    successes: int
    success_rate: float
    time_to_goal_mean: float | None
    time_to_goal_std: float | None
    plan_time_mean: float | None
    touched_forbidden: int

    def to_dict(self) -> dict[str, Any]:
        """The JSON summary, non-finite numbers as None."""
        return {k: _jsonable(v) for k, v in dataclasses.asdict(self).items()}


@dataclasses.dataclass
class EvaluationResult:
    """All episodes of one evaluation of a task.

    Attributes:
        task_name: the task's name.
        device: the Warp device's alias (``cpu``, ``cuda:0``).
        device_name: the device's name (the CPU or GPU model).
        samples: K, the number of MPPI samples.
        seed: the seed of the first episode of every pose.
        max_time: the simulated time limit of an episode [s].
        dt: the control period [s] (time of step ``i`` is ``i * dt``).
        poses: the poses evaluated, in order.
        runs: episodes per pose.
        episodes: every episode, pose by pose.
        commit: ``git rev-parse HEAD`` of the code, None when unknown.
        wall_time: wall time of the whole evaluation [s].
        task: the task configuration (for the goals and obstacles of the plot); None for a hand-made result.
        hold_time: how long the success criterion had to hold [s] (the task's ``success.hold_time``).
    """

    task_name: str
    device: str
    device_name: str
    samples: int
    seed: int
    max_time: float
    dt: float
    poses: list[str]
    runs: int
    episodes: list[EpisodeRecord]
    commit: str | None = None
    wall_time: float = 0.0
    task: TaskConfig | None = dataclasses.field(default=None, repr=False)
    hold_time: float = 0.0

    def summaries(self) -> list[PoseSummary]:
        """One :class:`PoseSummary` per pose, in :attr:`poses` order."""
        poses = list(self.poses) or list(dict.fromkeys(e.pose for e in self.episodes))
        return [summarize(p, [e for e in self.episodes if e.pose == p]) for p in poses]

    def to_dict(self) -> dict[str, Any]:
        """The content of ``results.json``."""
        return {
            "task": self.task_name,
            "device": self.device,
            "device_name": self.device_name,
            "samples": self.samples,
            "seed": self.seed,
            "max_time": self.max_time,
            "hold_time": self.hold_time,
            "dt": self.dt,
            "runs": self.runs,
            "poses": list(self.poses),
            "commit": self.commit,
            "wall_time": _jsonable(self.wall_time),
            "summary": [s.to_dict() for s in self.summaries()],
            "episodes": [e.to_dict() for e in self.episodes],
        }


def _jsonable(value):
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def summarize(pose: str, episodes: list[EpisodeRecord]) -> PoseSummary:
    """The Table I row of ``episodes`` (all of one pose).

    Args:
        pose: the pose's name.
        episodes: its episodes.

    Returns:
        Success rate over all episodes; time to goal mean and std over the successful ones only.
    """
    times = [float(e.time_to_goal) for e in episodes if e.success and e.time_to_goal is not None]
    plan = [e.plan_time_mean for e in episodes if math.isfinite(e.plan_time_mean)]
    return PoseSummary(
        pose=str(pose), runs=len(episodes), successes=len(times),
        success_rate=len(times) / len(episodes) if episodes else 0.0,
        time_to_goal_mean=float(np.mean(times)) if times else None,
        time_to_goal_std=(float(np.std(times, ddof=1)) if len(times) > 1 else 0.0) if times else None,
        plan_time_mean=float(np.mean(plan)) if plan else None,
        touched_forbidden=sum(bool(e.touched_forbidden) for e in episodes))


def git_commit(path: str | Path | None = None) -> str | None:
    """``git rev-parse HEAD`` in ``path`` (default: this package's folder); None if git or the repository is missing."""
    cwd = Path(path) if path is not None else Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=cwd, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    commit = out.stdout.strip()
    return commit if out.returncode == 0 and commit else None


class ProgressBar:
    """A plain-text progress bar: episodes done / total and the running episode's state.

    On a TTY the line is redrawn in place with ``'\\r'`` (at most ``refresh`` times a second); otherwise one
    line is written per finished episode.

    Args:
        total: episodes in all.
        stream: where to write (default: ``sys.stderr``).
        width: characters of the bar.
        refresh: redraws per second on a TTY.
    """

    def __init__(self, total: int, stream: TextIO | None = None, *, width: int = 20, refresh: float = 10.0):
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.period = 1.0 / refresh
        try:
            self.tty = bool(self.stream.isatty())
        except (AttributeError, ValueError):
            self.tty = False
        self.done = 0
        self.label = ""
        self._last_draw = -math.inf
        self._last_len = 0
        self._successes = 0

    def _bar(self) -> str:
        filled = int(round(self.width * self.done / max(self.total, 1)))
        return f"[{'#' * filled}{'.' * (self.width - filled)}] {self.done}/{self.total}"

    def _draw(self, text: str) -> None:
        columns = shutil.get_terminal_size((120, 24)).columns
        text = text[:max(columns - 1, 20)]  # a wrapped line cannot be redrawn in place
        pad = max(self._last_len - len(text), 0)
        self.stream.write("\r" + text + " " * pad)
        self.stream.flush()
        self._last_len = len(text)

    def start(self, label: str) -> None:
        """A new episode begins; ``label`` names it (pose, run, seed)."""
        self.label = label
        if self.tty:
            self._draw(f"{self._bar()}  {label}  starting")
            self._last_draw = time.monotonic()

    def update(self, sim_time: float, distance: float, yaw_error: float, rate_hz: float = float("nan")) -> None:
        """The running episode's state (``run_episode``'s progress callback)."""
        if not self.tty:
            return
        now = time.monotonic()
        if now - self._last_draw < self.period:
            return
        self._last_draw = now
        self._draw(f"{self._bar()}  {self.label}  t={sim_time:6.2f} s  distance {distance:6.3f} m  "
                   f"yaw error {yaw_error:5.3f} rad  {rate_hz:6.1f} Hz")

    def finish(self, record: EpisodeRecord) -> None:
        """The running episode has ended with ``record``."""
        self.done += 1
        self._successes += bool(record.success)
        outcome = f"success in {record.time_to_goal:.2f} s" if record.success else \
            f"failure{' (forbidden contact)' if record.touched_forbidden else ''}"
        text = (f"{self._bar()}  {self.label}  {outcome}, distance {record.final_distance:.3f} m, "
                f"yaw error {record.final_yaw_error:.3f} rad, {record.plan_time_mean * 1e3:.1f} ms/step, "
                f"peak speed {record.peak_speed:.2f} m/s"
                f"  ({self._successes} successes so far)")
        if self.tty:
            self._draw(text)
            if self.done == self.total:
                self.stream.write("\n")
                self.stream.flush()
        else:
            self.stream.write(text + "\n")
            self.stream.flush()

    def close(self) -> None:
        """End the line if an interrupted bar left it open."""
        if self.tty and self.done != self.total and self._last_len:
            self.stream.write("\n")
            self.stream.flush()
            self._last_len = 0


def check_arguments(task: TaskConfig, poses=None, runs: int = 20, samples: int | None = None,
                    max_time: float | None = None, names: dict[str, str] | None = None) -> list[str]:
    """Check the arguments of :func:`evaluate` before anything runs.

    Args:
        task: the task.
        poses: pose names, one name, or None for every pose of the task.
        runs: episodes per pose.
        samples: K, or None.
        max_time: [s], or None.
        names: how to call the arguments in messages (the CLI passes ``{"runs": "--runs", ...}``).

    Returns:
        The poses to evaluate, in order, without repeats.

    Raises:
        ValueError: the message starts with the argument's name.
    """
    names = dict(_PY_NAMES, **(names or {}))
    if isinstance(runs, bool) or not isinstance(runs, (int, np.integer)) or runs < 1:
        raise ValueError(f"{names['runs']}: must be an integer >= 1, got {runs!r}")
    if samples is not None and (isinstance(samples, bool) or not isinstance(samples, (int, np.integer))
                                or samples < 2):
        raise ValueError(f"{names['samples']}: must be an integer >= 2, got {samples!r}")
    if max_time is not None and not (math.isfinite(max_time) and max_time > 0.0):
        raise ValueError(f"{names['max_time']}: must be > 0 [s], got {max_time!r}")
    if max_time is not None and max_time <= task.success.hold_time:
        raise ValueError(f"{names['max_time']}: must exceed the task's success.hold_time "
                         f"({task.success.hold_time:g} s), got {max_time!r}")
    if poses is None:
        selected = list(task.poses)
    else:
        if isinstance(poses, (str, int)):
            poses = [poses]
        selected = list(dict.fromkeys(str(p) for p in poses))
        if not selected:
            raise ValueError(f"{names['poses']}: no pose given (poses of {task.name}: {', '.join(task.poses)})")
        unknown = [p for p in selected if p not in task.poses]
        if unknown:
            raise ValueError(f"{names['poses']}: unknown pose {', '.join(map(repr, unknown))} of task {task.name} "
                             f"(poses: {', '.join(task.poses)})")
    return selected


def evaluate(task: TaskConfig | str | Path, *, poses=None, runs: int = 20, samples: int | None = None,
             seed: int = 0, device=None, max_time: float | None = None,
             progress: bool | TextIO = True, episode_runner=None) -> EvaluationResult:
    """Run ``runs`` closed-loop episodes per pose, episode ``i`` with seed ``seed + i``.

    Args:
        task: a :class:`~wmppi.task.TaskConfig`, a shipped task's name or a task YAML file.
        poses: pose names (default: every pose of the task, in file order).
        runs: episodes per pose, >= 1.
        samples: K (default: the task's ``mppi.samples``).
        seed: seed of the first episode of each pose.
        device: Warp device (default: Warp's default device).
        max_time: simulated time limit of an episode [s] (default: the task's ``success.max_time``).
        progress: a progress bar on stderr (True), none (False), or a stream to write it to.
        episode_runner: called instead of :func:`~wmppi.episode.run_episode`, with its arguments (e.g. one that
            records the episode: :func:`wmppi.watch.recording_runner`).

    Returns:
        The :class:`EvaluationResult` with every episode.

    Raises:
        ValueError: ``runs < 1``, ``samples < 2``, ``max_time <= 0`` or an unknown pose; the message names the
            argument.
    """
    import warp as wp

    from wmppi.episode import run_episode

    if not isinstance(task, TaskConfig):
        task = load_task(task)
    selected = check_arguments(task, poses, runs, samples, max_time)
    k = task.mppi_config(**({} if samples is None else {"samples": int(samples)})).samples
    limit = float(task.success.max_time if max_time is None else max_time)
    dev = wp.get_device(device)
    bar = None
    if progress:
        bar = ProgressBar(len(selected) * runs, stream=None if progress is True else progress)
    episodes: list[EpisodeRecord] = []
    commit = git_commit()  # the code the runs use: a commit made during a long evaluation does not relabel it
    t0 = time.perf_counter()
    try:
        for pose in selected:
            for i in range(runs):
                s = int(seed) + i
                if bar is not None:
                    bar.start(f"pose {pose} run {i + 1}/{runs} seed {s}")
                r = (episode_runner or run_episode)(task, pose=pose, samples=k, seed=s, device=dev, max_time=limit,
                                                    progress=bar.update if bar is not None else None)
                record = EpisodeRecord.from_result(pose, s, r)
                episodes.append(record)
                if bar is not None:
                    bar.finish(record)
    finally:
        if bar is not None:
            bar.close()
    return EvaluationResult(task_name=task.name, device=str(dev.alias), device_name=str(dev.name), samples=int(k),
                            seed=int(seed), max_time=limit, dt=float(task.simulation.dt), poses=selected,
                            runs=int(runs), episodes=episodes, commit=commit,
                            wall_time=time.perf_counter() - t0, task=task, hold_time=task.success.hold_time)


def _fmt_time(summary: PoseSummary) -> str:
    if summary.time_to_goal_mean is None:
        return "-"
    return f"{summary.time_to_goal_mean:.2f} ± {summary.time_to_goal_std:.2f}"


def markdown_table(result: EvaluationResult) -> str:
    """The paper's Table I as Markdown: one row per pose, then a line with the device and K.

    Time to goal is the mean ± sample standard deviation over the successful runs only, ``-`` when none
    succeeded.

    Args:
        result: the evaluation.

    Returns:
        The table, ending in a newline.
    """
    lines = ["| task | pose | runs | success rate | time to goal [s] |",
             "|---|---|---|---|---|"]
    for s in result.summaries():
        lines.append(f"| {result.task_name} | {s.pose} | {s.runs} | {s.successes}/{s.runs} "
                     f"({100.0 * s.success_rate:.0f}%) | {_fmt_time(s)} |")
    commit = f", commit {result.commit[:12]}" if result.commit else ""
    lines += ["", f"Device: {result.device} ({result.device_name}), K = {result.samples}, "
              f"time limit {result.max_time:g} s, seeds {result.seed}..{result.seed + result.runs - 1} per pose"
              f"{commit}. Time to goal: mean ± std over the successful runs"
              + (f"; a success held {result.hold_time:g} s." if result.hold_time > 0.0 else ".")]
    return "\n".join(lines) + "\n"


def _footprint(half, yaw):
    hx, hy = half[0], half[1]
    corners = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy], [-hx, -hy]])
    c, s = math.cos(yaw), math.sin(yaw)
    return corners @ np.array([[c, s], [-s, c]])


def plot(result: EvaluationResult, path: str | Path) -> Path:
    """Draw the evaluation into a PNG: the object's x-y paths, and its minimum cost and eta over time.

    The top panel shows every episode's path of the success actor (solid: success, dashed: failure), its start
    (circle) and the goal (star), and the task's fixed obstacles where the task is known; the bottom panels
    show the minimum rollout cost and eta against simulated time (``step * dt``).

    Args:
        result: the evaluation.
        path: the PNG file to write.

    Returns:
        ``path``.
    """
    # The Agg canvas directly, without pyplot: no GUI backend, no global figure state, the caller's backend
    # is left alone.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    path = Path(path)
    fig = Figure(figsize=(11, 9), layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(2, 2, height_ratios=(1.4, 1.0))
    ax_xy = fig.add_subplot(grid[0, :])
    ax_cost = fig.add_subplot(grid[1, 0])
    ax_eta = fig.add_subplot(grid[1, 1])
    poses = list(result.poses) or list(dict.fromkeys(e.pose for e in result.episodes))
    colors = {p: f"C{i % 10}" for i, p in enumerate(poses)}
    task = result.task
    if task is not None:
        for p in poses:
            pose = task.poses.get(p)
            if pose is None:
                continue
            for obj in task.objects:
                if obj.fixed and obj.name in pose.actors:
                    x, y, yaw = pose.actors[obj.name]
                    xy = _footprint(obj.half_extents, yaw) + (x, y)
                    ax_xy.fill(xy[:, 0], xy[:, 1], color=colors[p], alpha=0.15, lw=1.0, ec=colors[p])
            gx, gy, _ = pose.goal
            ax_xy.plot([gx], [gy], marker="*", ms=16, color=colors[p], mec="k", ls="none", zorder=5)
    for e in result.episodes:
        c = colors.get(e.pose, "k")
        ls = "-" if e.success else "--"
        if len(e.path):
            ax_xy.plot(e.path[:, 0], e.path[:, 1], ls=ls, color=c, lw=1.0, alpha=0.8)
            ax_xy.plot([e.path[0, 0]], [e.path[0, 1]], marker="o", ms=6, color=c, mec="k", ls="none", zorder=4)
        t = (np.arange(len(e.costs)) + 1) * result.dt
        if len(e.costs):
            ax_cost.plot(t, e.costs, ls=ls, color=c, lw=0.8, alpha=0.8)
        t = (np.arange(len(e.etas)) + 1) * result.dt
        if len(e.etas):
            ax_eta.plot(t, e.etas, ls=ls, color=c, lw=0.8, alpha=0.8)
    handles = [Line2D([], [], color=colors[p], label=f"pose {p}") for p in poses]
    handles += [Line2D([], [], color="k", ls="-", label="success"),
                Line2D([], [], color="k", ls="--", label="failure"),
                Line2D([], [], color="grey", marker="o", ls="none", mec="k", label="start"),
                Line2D([], [], color="grey", marker="*", ms=12, ls="none", mec="k", label="goal")]
    ax_xy.legend(handles=handles, loc="best", fontsize="small")
    ax_xy.set_aspect("equal", adjustable="datalim")
    ax_xy.set_xlabel("x [m]")
    ax_xy.set_ylabel("y [m]")
    ax_xy.grid(True, alpha=0.3)
    summary = ", ".join(f"pose {s.pose}: {s.successes}/{s.runs}" for s in result.summaries())
    ax_xy.set_title(f"{result.task_name}: object paths ({summary}; K = {result.samples}, {result.device})")
    costs = np.concatenate([e.costs for e in result.episodes if len(e.costs)] or [np.zeros(0)])
    if costs.size and np.all(np.isfinite(costs)) and np.all(costs > 0.0):
        ax_cost.set_yscale("log")
    ax_cost.set_xlabel("time [s]")
    ax_cost.set_ylabel("min rollout cost")
    ax_cost.grid(True, alpha=0.3)
    ax_cost.set_title("minimum cost")
    if task is not None:
        cfg = task.mppi_config()
        for bound in (cfg.eta_lower, cfg.eta_upper):
            ax_eta.axhline(bound, color="grey", ls=":", lw=1.0)
    ax_eta.set_xlabel("time [s]")
    ax_eta.set_ylabel("eta")
    ax_eta.grid(True, alpha=0.3)
    ax_eta.set_title("eta (dotted: target band)" if task is not None else "eta")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png", dpi=100)
    return path


def write_results(result: EvaluationResult, out_dir: str | Path) -> dict[str, Path]:
    """Write ``results.json``, ``table.md`` and ``TASK.png`` into ``out_dir`` (created if missing).

    Args:
        result: the evaluation.
        out_dir: the folder.

    Returns:
        ``{"json": ..., "table": ..., "plot": ...}``: the paths written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"json": out / "results.json", "table": out / "table.md", "plot": out / f"{result.task_name}.png"}
    tmp = paths["json"].with_suffix(".json.tmp")
    tmp.write_text(json.dumps(result.to_dict(), indent=2, allow_nan=False) + "\n")
    os.replace(tmp, paths["json"])
    paths["table"].write_text(markdown_table(result))
    plot(result, paths["plot"])
    return paths
