"""The evaluation harness of the paper's Table I: many closed-loop episodes per pose, their records and summaries.

Every episode ``i`` of a pose runs with seed ``seed + i``: the simulated world and the K rollout worlds are
randomized afresh (see :func:`wmppi.episode.run_episode`). :mod:`wmppi.report` writes the result as
``results.json`` (every episode and a summary per pose), ``table.md`` (the paper's Table I: success rate and
time to goal) and ``TASK.png`` (the object's paths, the minimum cost and eta over time).

```python
from wmppi.evaluation import evaluate
from wmppi.report import write_results

result = evaluate("push_box", runs=5, samples=64, device="cpu")
print(write_results(result, "out/eval/push_box"))
```
"""

from __future__ import annotations

import dataclasses
import math
import subprocess
import time
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from wmppi.task import TaskConfig, load_task

__all__ = ["EpisodeRecord", "PoseSummary", "EvaluationResult", "EvaluationProgress", "check_arguments", "evaluate",
           "summarize", "git_commit"]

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


@runtime_checkable
class EvaluationProgress(Protocol):
    """What :func:`evaluate` reports to while it runs (the command line's :class:`~wmppi.progress.ProgressBar`)."""

    def start(self, label: str) -> None:
        """A new episode begins; ``label`` names it (pose, run, seed)."""

    def update(self, sim_time: float, distance: float, yaw_error: float, rate_hz: float = float("nan")) -> None:
        """The running episode's state: simulated time [s], distance [m] and yaw error [rad] to the goal,
        planning rate [Hz] (``run_episode``'s progress callback)."""

    def finish(self, record: EpisodeRecord) -> None:
        """The running episode has ended with ``record``."""

    def close(self) -> None:
        """The evaluation has ended, completed or interrupted."""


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
             progress: EvaluationProgress | None = None, episode_runner=None) -> EvaluationResult:
    """Run ``runs`` closed-loop episodes per pose, episode ``i`` with seed ``seed + i``.

    Args:
        task: a :class:`~wmppi.task.TaskConfig`, a shipped task's name or a task YAML file.
        poses: pose names (default: every pose of the task, in file order).
        runs: episodes per pose, >= 1.
        samples: K (default: the task's ``mppi.samples``).
        seed: seed of the first episode of each pose.
        device: Warp device (default: Warp's default device).
        max_time: simulated time limit of an episode [s] (default: the task's ``success.max_time``).
        progress: told of each episode's start, state and end (e.g. a :class:`wmppi.progress.ProgressBar`);
            None: nothing is reported.
        episode_runner: called instead of :func:`~wmppi.episode.run_episode`, with its arguments (e.g. one that
            records the episode: :func:`wmppi.watch.recording_runner`).

    Returns:
        The :class:`EvaluationResult` with every episode.

    Raises:
        ValueError: ``runs < 1``, ``samples < 2``, ``max_time <= 0`` or an unknown pose; the message names the
            argument.
        TypeError: ``progress`` lacks a method of :class:`EvaluationProgress`.
    """
    import warp as wp

    from wmppi.episode import run_episode

    if not isinstance(task, TaskConfig):
        task = load_task(task)
    selected = check_arguments(task, poses, runs, samples, max_time)
    if progress is not None and not isinstance(progress, EvaluationProgress):
        raise TypeError(f"progress: must have start, update, finish and close (an EvaluationProgress) or be None, "
                        f"got {type(progress).__name__}")
    k = task.mppi_config(**({} if samples is None else {"samples": int(samples)})).samples
    limit = float(task.success.max_time if max_time is None else max_time)
    dev = wp.get_device(device)
    episodes: list[EpisodeRecord] = []
    commit = git_commit()  # the code the runs use: a commit made during a long evaluation does not relabel it
    t0 = time.perf_counter()
    try:
        for pose in selected:
            for i in range(runs):
                s = int(seed) + i
                if progress is not None:
                    progress.start(f"pose {pose} run {i + 1}/{runs} seed {s}")
                r = (episode_runner or run_episode)(task, pose=pose, samples=k, seed=s, device=dev, max_time=limit,
                                                    progress=progress.update if progress is not None else None)
                record = EpisodeRecord.from_result(pose, s, r)
                episodes.append(record)
                if progress is not None:
                    progress.finish(record)
    finally:
        if progress is not None:
            progress.close()
    return EvaluationResult(task_name=task.name, device=str(dev.alias), device_name=str(dev.name), samples=int(k),
                            seed=int(seed), max_time=limit, dt=float(task.simulation.dt), poses=selected,
                            runs=int(runs), episodes=episodes, commit=commit,
                            wall_time=time.perf_counter() - t0, task=task, hold_time=task.success.hold_time)
