"""A trial of ``wmppi tune``: the task with the trial's values, its closed-loop episodes, its score, pruning.

Score (maximised): ``success_rate - mean(penalty) / (n + 1)``, ``n`` the trial's episodes, each episode's
penalty in [0, 1]: ``0.5 * time_to_goal / max_time`` for a success; for a failure, 1 where it touched a
forbidden contact, else ``0.5 + 0.5 * miss`` with ``miss`` how far it stayed from what success asks:
``min(1, d_end / d_start)`` (``d`` the object's distance to the goal), averaged with
``min(1, yaw_error / (pi / yaw_symmetry))`` where the task checks the yaw. One success more is worth ``1 / n``,
more than any change of the penalty term (less than ``1 / (n + 1)``): success rate first; then, at equal
successes, the mean time to goal of the successes and how close the failures came (a study that starts where
nothing succeeds still sees which trials come closer, in every part of the success criterion).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np

from wmppi.schema import from_mapping, load_yaml
from wmppi.tune.space import Parameter, apply_values, search_space

__all__ = ["TrialSettings", "Prepared", "prepare", "episode_penalty", "score", "task_with_values", "episode_pair",
           "run_trial"]


@dataclasses.dataclass(frozen=True)
class TrialSettings:
    """What every trial of a study runs (the same in every worker).

    Attributes:
        task: the task file (path) or a shipped task's name.
        poses: pose names or ``random:N`` (None: every pose of the task).
        episodes: episodes per pose of a trial.
        samples: K (None: the task's).
        max_time: an episode's simulated time limit [s] (None: the task's).
        seed: episode ``i`` of every pose runs with seed ``seed + i``; the layouts of ``random:N`` are drawn
            with it.
        device: the Warp device (None: Warp's default).
        prune_after: the pruner's first rung: a trial may be stopped after this many episodes, and after 3 and 9
            times as many (successive halving; 0: never).
    """

    task: str
    poses: tuple[str, ...] | None = None
    episodes: int = 4
    samples: int | None = None
    max_time: float | None = None
    seed: int = 0
    device: str | None = None
    prune_after: int = 1


@dataclasses.dataclass(frozen=True)
class Prepared:
    """A study's task, read once per worker: the task, its file's mapping, the poses, the search space."""

    task: object
    data: dict
    poses: list[str]
    space: list[Parameter]


def prepare(settings: TrialSettings) -> Prepared:
    """Load the task, draw its random layouts and build the search space (raises ConfigError / ValueError)."""
    from wmppi.evaluation import check_arguments
    from wmppi.layouts import expand_poses
    from wmppi.task import load_task, task_path

    task = load_task(settings.task)
    task, poses = expand_poses(task, settings.poses, seed=settings.seed, name="--poses")
    names = {"runs": "--episodes", "samples": "--samples", "max_time": "--max-time", "poses": "--poses"}
    poses = check_arguments(task, poses, settings.episodes, settings.samples, settings.max_time, names)
    data = load_yaml(task_path(settings.task))
    return Prepared(task=task, data=data, poses=poses, space=search_space(task))


def task_with_values(prepared: Prepared, values: Mapping[str, float], *, label: str = "tuned"):
    """The task with ``values`` set (a :class:`~wmppi.task.TaskConfig`, validated), the drawn layouts kept."""
    from wmppi.task import TaskConfig

    task = prepared.task
    data = apply_values(prepared.data, values, source=task.source)
    source = f"{task.source} ({label})"
    new = from_mapping(TaskConfig, dict(data, source=source, folder=task.folder), source)
    return dataclasses.replace(new, poses={**new.poses, **task.poses})


def episode_penalty(task, pose: str, result, max_time: float) -> float:
    """An episode's penalty in [0, 1] (the module docstring): lower is better."""
    if result.success and result.time_to_goal is not None:
        return 0.5 * min(float(result.time_to_goal) / max_time, 1.0)
    if result.touched_forbidden:
        return 1.0
    p = task.pose(pose)
    start = np.asarray(result.path[0], dtype=np.float64) if len(result.path) else None
    goal = np.array([p.goal[0], p.goal[1], p.goal_height])
    if start is None:
        return 1.0
    d0 = float(np.linalg.norm(start - goal)) if p.goal_height > 0.0 else float(np.hypot(*(start[:2] - goal[:2])))
    d = float(result.final_distance)
    if not (math.isfinite(d) and d0 > 0.0):
        return 1.0
    miss = min(d / d0, 1.0)
    if task.success.yaw_tolerance is not None:
        yaw = float(result.final_yaw_error)
        if not math.isfinite(yaw):
            return 1.0
        miss = 0.5 * (miss + min(abs(yaw) / (math.pi / task.success.yaw_symmetry), 1.0))
    return 0.5 + 0.5 * miss


def score(successes: int, penalties: list[float], total: int) -> float:
    """The score of the episodes so far: ``successes / len(penalties) - mean(penalties) / (total + 1)``."""
    n = len(penalties)
    return successes / n - float(np.mean(penalties)) / (total + 1)


def episode_pair(built: dict, task, pose: str, *, seed: int, samples: int | None, device):
    """The planner and the world for an episode of ``pose`` with ``seed``: the pair ``built`` holds for the pose,
    reset to ``seed`` (:meth:`~wmppi.planner.Planner.reset`, :meth:`~wmppi.world.SimulatedWorld.reset`), or a new
    pair, kept in ``built`` for the pose's next episode."""
    from wmppi.planner import Planner
    from wmppi.world import SimulatedWorld

    if pose in built:
        planner, world = built[pose]
        planner.reset(seed=seed)
        world.reset(seed=seed)
    else:
        planner = Planner(task, pose=pose, samples=samples, seed=seed, device=device)
        world = SimulatedWorld(task, pose=pose, seed=seed, device=device)
        built[pose] = (planner, world)
    return planner, world


def run_trial(trial, prepared: Prepared, settings: TrialSettings) -> float:
    """Run one trial: suggest the values, run ``episodes`` rounds over the poses, report after every episode.

    Episode ``i`` of each pose uses seed ``settings.seed + i`` in every trial (the same worlds for every trial,
    so the pruner compares like with like). A pose's planner and world are built once a trial and reset for
    each later episode (:meth:`~wmppi.planner.Planner.reset`: the same episode as fresh ones, without building
    the K worlds again). The successes, the mean time to goal and the episodes run are kept
    as the trial's user attributes.

    Raises:
        optuna.TrialPruned: the pruner stopped it at one of its rungs (``prune_after`` episodes, 3 times as many...).
    """
    import os

    import optuna

    from wmppi.episode import run_episode

    values = {}
    for p in prepared.space:
        if p.integer:
            values[p.name] = trial.suggest_int(p.name, int(p.low), int(p.high), log=p.log)
        else:
            values[p.name] = trial.suggest_float(p.name, p.low, p.high, log=p.log)
    task = task_with_values(prepared, values, label=f"trial {trial.number}")
    limit = float(task.success.max_time if settings.max_time is None else settings.max_time)
    total = settings.episodes * len(prepared.poses)
    trial.set_user_attr("worker", f"{os.uname().nodename}:{os.getpid()}")
    successes, penalties, times = 0, [], []
    built = {}
    for i in range(settings.episodes):
        for pose in prepared.poses:
            seed = settings.seed + i
            planner, world = episode_pair(built, task, pose, seed=seed, samples=settings.samples,
                                          device=settings.device)
            r = run_episode(task, pose=pose, seed=seed, max_time=limit, planner=planner, world=world)
            successes += bool(r.success)
            if r.success and r.time_to_goal is not None:
                times.append(float(r.time_to_goal))
            penalties.append(episode_penalty(task, pose, r, limit))
            step = len(penalties)
            trial.report(score(successes, penalties, total), step)
            trial.set_user_attr("successes", successes)
            trial.set_user_attr("episodes", step)
            trial.set_user_attr("time_to_goal_mean", float(np.mean(times)) if times else None)
            if settings.prune_after and step >= settings.prune_after and step < total and trial.should_prune():
                raise optuna.TrialPruned(f"pruned after {step} of {total} episodes")
    return score(successes, penalties, total)

