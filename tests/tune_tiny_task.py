"""A tiny task for the tuning tests: push_sphere with the ball just ahead of the base and the goal 0.3 m on."""

from pathlib import Path

import yaml

from wmppi.schema import load_yaml
from wmppi.task import TASKS_DIR

LAYOUTS = {"base_pose": "1", "clearance": 0.25,
           "actors": {"ball": {"x": [0.42, 0.48], "y": [-0.05, 0.05]}},
           "goal": {"x": [0.7, 0.8], "y": [-0.1, 0.1]}}


def write_tiny_task(folder: Path, *, max_time: float = 1.5, tune=None, layouts=None, name="tiny_push") -> Path:
    """Write the tiny task into ``folder`` (K = 16, one pose) and return its path."""
    data = load_yaml(TASKS_DIR / "push_sphere.yaml")
    data.update(name=name, notes="")
    data["poses"] = {"1": {"actors": {"robot": [0.0, 0.0, 0.0], "ball": [0.45, 0.0, 0.0],
                                      "wall_1": [1.0, 0.7, 0.0], "wall_2": [1.0, -0.7, 0.0]},
                           "goal": [0.75, 0.0, 0.0]}}
    data["mppi"]["samples"] = 16
    data["success"].update(max_time=float(max_time), position_tolerance=0.08)
    if tune is not None:
        data["tune"] = tune
    if layouts is not None:
        data["layouts"] = layouts
    path = Path(folder) / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path
