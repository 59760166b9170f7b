"""A closed-loop episode: the planner controls a world until the task succeeds or time runs out."""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable

import numpy as np

from wmppi.planner import Planner
from wmppi.task import TaskConfig
from wmppi.world import SimulatedWorld

__all__ = ["EpisodeResult", "goal_errors", "is_success", "run_episode", "within_tolerance", "yaw_of"]


def yaw_of(q) -> float:
    """Yaw (rotation about world Z) of an xyzw quaternion [rad]."""
    x, y, z, w = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def goal_errors(task: TaskConfig, pose_name: str | None, object_pose) -> tuple[float, float]:
    """``(distance [m] in x-y (3D if the goal has a height), |yaw error| [rad])`` of the success actor."""
    pose = task.pose(pose_name)
    gx, gy, gyaw = pose.goal
    p = np.asarray(object_pose, dtype=np.float64)
    if pose.goal_height > 0.0:
        dist = float(np.linalg.norm(p[:3] - (gx, gy, pose.goal_height)))
    else:
        dist = float(np.hypot(p[0] - gx, p[1] - gy))
    period = 2.0 * math.pi / task.success.yaw_symmetry
    e = (yaw_of(p[3:7]) - gyaw + 0.5 * period) % period - 0.5 * period
    return dist, abs(e)


def is_success(task: TaskConfig, pose_name: str | None, object_pose, *, touched_forbidden: bool = False) -> bool:
    """The task's success criterion on the success actor's pose (and no forbidden contact so far)."""
    return not touched_forbidden and within_tolerance(task, *goal_errors(task, pose_name, object_pose))


def within_tolerance(task: TaskConfig, distance: float, yaw_error: float) -> bool:
    """Whether goal errors (:func:`goal_errors`: distance [m], |yaw error| [rad]) are within the task's tolerances."""
    s = task.success
    return distance <= s.position_tolerance and (s.yaw_tolerance is None or yaw_error <= s.yaw_tolerance)


@dataclasses.dataclass
class EpisodeResult:
    """What one episode did.

    Attributes:
        success: the criterion was met, and held for the task's ``hold_time``, before ``max_time``.
        time_to_goal: simulated time when it began to hold [s] (None on failure).
        steps: control steps taken.
        plan_time_mean: mean wall time of one planning iteration [s].
        final_distance: the object's distance to the goal at the end [m].
        final_yaw_error: [rad].
        touched_forbidden: a forbidden contact happened.
        path: ``(steps + 1, 3)`` positions of the object [m].
        costs: minimum rollout cost per step.
        etas: eta per step.
        real_time_factor: of the world simulation alone.
        peak_speed: the largest displacement of the object over one control step, divided by the step [m/s]
            (0 when no step ran). A glitch of the world's physics (an object thrown at tens of m/s by a
            contact) shows here; a carried or pushed object moves at the robot's speed.
    """

    success: bool
    time_to_goal: float | None
    steps: int
    plan_time_mean: float
    final_distance: float
    final_yaw_error: float
    touched_forbidden: bool
    path: np.ndarray
    costs: np.ndarray
    etas: np.ndarray
    real_time_factor: float
    peak_speed: float


def run_episode(task: TaskConfig, *, pose: str | None = None, samples: int | None = None, seed: int = 0,
                device=None, max_time: float | None = None, planner: Planner | None = None,
                world: SimulatedWorld | None = None,
                progress: Callable[[float, float, float, float], None] | None = None,
                on_step: Callable[[SimulatedWorld, Planner, float], None] | None = None) -> EpisodeResult:
    """Run the closed loop: observe, plan, apply ``u0*``, advance, until success or ``max_time`` [s].

    ``progress(sim_time, distance, yaw_error, planning_rate_hz)`` is called after every step, and
    ``on_step(world, planner, plan_time)`` (plan_time [s]) after every advance (e.g.
    :class:`wmppi.watch.EpisodeRecorder`, which records the step).
    """
    max_time = task.success.max_time if max_time is None else max_time
    planner = planner or Planner(task, pose=pose, samples=samples, seed=seed, device=device)
    world = world or SimulatedWorld(task, pose=pose, seed=seed, device=device)
    actor = task.success.actor
    path = [world.pose_of(actor)[:3]]
    costs, etas, plan_times = [], [], []
    steps = int(round(max_time / task.simulation.dt))
    success, time_to_goal = False, None
    entered = None  # when the criterion began to hold without a break
    for _ in range(steps):
        t0 = time.perf_counter()
        command = planner.compute_action(world.observe())
        plan_times.append(time.perf_counter() - t0)
        world.apply(command)
        world.advance()
        if on_step is not None:
            on_step(world, planner, plan_times[-1])
        pose_now = world.pose_of(actor)
        path.append(pose_now[:3])
        d = planner.diagnostics()
        costs.append(d.min_cost)
        etas.append(d.eta)
        dist, yaw = goal_errors(task, pose, pose_now)
        if progress is not None:
            progress(world.time, dist, yaw, 1.0 / max(plan_times[-1], 1e-9))
        if not world.touched_forbidden and within_tolerance(task, dist, yaw):  # is_success, errors known
            entered = world.time if entered is None else entered
            if world.time - entered >= task.success.hold_time - 1e-9:
                success, time_to_goal = True, entered
                break
        else:
            entered = None
        if world.touched_forbidden:
            break
    final = world.pose_of(actor)
    dist, yaw = goal_errors(task, pose, final)
    path = np.array(path)
    steps_moved = np.linalg.norm(np.diff(path, axis=0), axis=1)
    return EpisodeResult(success=success, time_to_goal=time_to_goal, steps=len(plan_times),
                         plan_time_mean=float(np.mean(plan_times)), final_distance=dist, final_yaw_error=yaw,
                         touched_forbidden=world.touched_forbidden, path=path, costs=np.array(costs),
                         etas=np.array(etas), real_time_factor=world.real_time_factor,
                         peak_speed=float(steps_moved.max() / task.simulation.dt) if steps_moved.size else 0.0)
