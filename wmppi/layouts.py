"""Random layouts: a task's distribution of problem configurations, drawn deterministically from a seed.

A task may declare, in a ``layouts`` section, ranges for the planar poses of some actors and of the goal and a
minimum clearance between them::

    layouts:
      base_pose: "1"     # actors and heights not listed below keep this pose's values
      clearance: 0.45    # [m] least x-y distance between the centres of any two actors and the goal
      actors:
        box: {x: [0.5, 0.7], y: [-0.2, 0.2]}
        obstacle_1: {x: [1.1, 1.5], y: [0.6, 1.0]}
      goal: {x: [1.7, 2.1], y: [-0.4, 0.4], yaw: [-0.8, 0.8]}

``wmppi eval --pose random:N`` and ``wmppi tune --poses random:N`` then draw N layouts: layout ``i`` of seed
``s`` is named ``r{s}-{i}`` and depends on ``(s, i)`` only (``random:5`` is the start of ``random:10``).
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np

from wmppi.config import ConfigError
from wmppi.schema import check

__all__ = ["RangeConfig", "LayoutConfig", "draw_layouts", "expand_poses", "RANDOM_POSES"]

RANDOM_POSES = re.compile(r"^random:(\d+)$")
"""A pose argument that asks for N random layouts: ``random:N``."""

_MAX_TRIES = 1000


@dataclasses.dataclass(frozen=True, kw_only=True)
class RangeConfig:
    """Uniform ranges of a planar pose; a missing range keeps the base pose's value.

    Attributes:
        x: ``[low, high]`` [m].
        y: ``[low, high]`` [m].
        yaw: ``[low, high]`` [rad].
    """

    x: tuple[float, float] | None = None
    y: tuple[float, float] | None = None
    yaw: tuple[float, float] | None = None

    def validate(self, source, path):
        for name in ("x", "y", "yaw"):
            r = getattr(self, name)
            check(r is None or r[0] <= r[1], source, f"{path}.{name}", f"must be [low, high] with low <= high, got {r}")

    def draw(self, rng: np.random.Generator, base) -> tuple[float, float, float]:
        """A pose ``(x, y, yaw)`` drawn from the ranges, ``base``'s value where a range is missing."""
        return tuple(float(v if r is None else rng.uniform(r[0], r[1]))
                     for v, r in zip(base, (self.x, self.y, self.yaw), strict=True))


@dataclasses.dataclass(frozen=True, kw_only=True)
class LayoutConfig:
    """A task's distribution of layouts (the ``layouts`` section).

    Attributes:
        base_pose: the pose whose actors, heights and goal height every layout starts from (default: the task's
            ``default_pose``).
        clearance: least x-y distance between the centres of any two of the base pose's actors and the goal [m].
        actors: ranges of the actors' start poses, by name.
        goal: ranges of the goal pose.
    """

    base_pose: str | None = None
    clearance: float = 0.0
    actors: dict[str, RangeConfig] = dataclasses.field(default_factory=dict)
    goal: RangeConfig = RangeConfig()

    def validate(self, source, path):
        check(self.clearance >= 0.0, source, f"{path}.clearance", f"must be >= 0 [m], got {self.clearance}")

    def check_task(self, task) -> None:
        """Check the names against ``task`` (its poses and actors); the message names the file and field."""
        base = task.default_pose if self.base_pose is None else self.base_pose
        check(base in task.poses, task.source, "layouts.base_pose",
              f"{base!r} is not among the poses {list(task.poses)}")
        placed = task.poses[base].actors
        for name in self.actors:
            check(name in placed, task.source, f"layouts.actors.{name}",
                  f"not placed by the base pose {base!r} (its actors: {', '.join(placed)})")


def draw_layouts(task, n: int, seed: int) -> dict:
    """``n`` random layouts of ``task`` as :class:`~wmppi.task.PoseConfig` by name (``r{seed}-{i}``).

    Layout ``i`` is drawn from ``numpy.random.default_rng([seed, i])`` by rejection until every pair of the
    base pose's actors and the goal lies ``clearance`` apart in x-y.

    Raises:
        ConfigError: the task has no ``layouts`` section, or no layout with the clearance was found in 1000 draws.
    """
    from wmppi.task import PoseConfig

    spec = task.layouts
    if spec is None:
        raise ConfigError(f"{task.source}: field 'layouts': missing; random layouts need a layouts section "
                          f"(see docs/tuning.md)")
    base = task.poses[task.default_pose if spec.base_pose is None else spec.base_pose]
    out = {}
    for i in range(int(n)):
        rng = np.random.default_rng([int(seed) % 2**63, i])
        for _ in range(_MAX_TRIES):
            actors = {name: (spec.actors[name].draw(rng, p) if name in spec.actors else tuple(p))
                      for name, p in base.actors.items()}
            goal = spec.goal.draw(rng, base.goal)
            points = [p[:2] for p in actors.values()] + [goal[:2]]
            if all(math.dist(a, b) >= spec.clearance for j, a in enumerate(points) for b in points[j + 1:]):
                break
        else:
            raise ConfigError(f"{task.source}: field 'layouts.clearance': no layout {spec.clearance} m apart found "
                              f"in {_MAX_TRIES} draws (widen the ranges or lower the clearance)")
        out[f"r{int(seed)}-{i}"] = PoseConfig(actors=actors, goal=goal, goal_height=base.goal_height,
                                              heights=dict(base.heights))
    return out


def expand_poses(task, poses, *, seed: int, name: str = "poses"):
    """Replace each ``random:N`` among ``poses`` by N layouts drawn with ``seed`` and add them to the task.

    Args:
        task: the task.
        poses: pose names (or None: every pose of the task, unchanged).
        seed: the layouts' seed.
        name: the argument's name in messages (``--pose``).

    Returns:
        ``(task, poses)``: the task with the drawn layouts among its poses, and the pose names.

    Raises:
        ValueError: ``random:0``, or a task without a ``layouts`` section (the message names the argument).
    """
    if poses is None:
        return task, None
    if isinstance(poses, (str, int)):
        poses = [poses]
    names, drawn = [], {}
    for p in map(str, poses):
        m = RANDOM_POSES.match(p)
        if m is None:
            if p.startswith("random"):
                raise ValueError(f"{name}: {p!r}: random layouts are asked for as random:N, N >= 1")
            names.append(p)
            continue
        if int(m.group(1)) < 1:
            raise ValueError(f"{name}: {p!r}: N must be >= 1")
        if task.layouts is None:
            raise ValueError(f"{name}: {p!r}: task {task.name} ({task.source}) declares no layouts section")
        layouts = draw_layouts(task, int(m.group(1)), seed)
        drawn.update(layouts)
        names.extend(layouts)
    if drawn:
        task = dataclasses.replace(task, poses={**task.poses, **drawn})
    return task, names
