"""Random layouts: drawn deterministically from a seed within the declared ranges and clearance; the layouts
section's errors; wmppi eval --pose random:N."""

import dataclasses
import json
import math

import pytest
from tune_tiny_task import LAYOUTS, write_tiny_task

from wmppi.cli import main
from wmppi.config import ConfigError
from wmppi.layouts import draw_layouts, expand_poses
from wmppi.task import load_task


def test_layouts_are_drawn_from_the_seed_within_the_ranges_and_apart(tmp_path):
    task = load_task(write_tiny_task(tmp_path, layouts=LAYOUTS))
    a = draw_layouts(task, 6, seed=3)
    assert list(a) == [f"r3-{i}" for i in range(6)]
    assert draw_layouts(task, 6, seed=3) == a  # deterministic
    assert list(draw_layouts(task, 3, seed=3).values()) == list(a.values())[:3]  # random:3 starts random:6
    assert draw_layouts(task, 1, seed=4)["r4-0"] != a["r3-0"]
    base = task.poses["1"]
    for pose in a.values():
        x, y, yaw = pose.actors["ball"]
        assert 0.42 <= x <= 0.48 and -0.05 <= y <= 0.05 and yaw == 0.0
        assert pose.actors["robot"] == base.actors["robot"] and pose.actors["wall_1"] == base.actors["wall_1"]
        assert 0.7 <= pose.goal[0] <= 0.8 and pose.goal[2] == base.goal[2]
        points = [p[:2] for p in pose.actors.values()] + [pose.goal[:2]]
        assert all(math.dist(p, q) >= 0.25 for i, p in enumerate(points) for q in points[i + 1:])


def test_the_clearance_is_kept_by_rejection_and_an_impossible_one_is_an_error(tmp_path):
    tight = dict(LAYOUTS, clearance=0.3)  # the ball must be 0.3 m from the goal: x-ranges allow it only sometimes
    task = load_task(write_tiny_task(tmp_path, layouts=tight))
    for pose in draw_layouts(task, 10, seed=0).values():
        assert math.dist(pose.actors["ball"][:2], pose.goal[:2]) >= 0.3
    task = dataclasses.replace(task, layouts=dataclasses.replace(task.layouts, clearance=5.0))
    with pytest.raises(ConfigError, match="layouts.clearance"):
        draw_layouts(task, 1, seed=0)


@pytest.mark.parametrize("layouts, field", [
    (dict(LAYOUTS, actors={"ghost": {"x": [0, 1]}}), "layouts.actors.ghost"),
    (dict(LAYOUTS, base_pose="7"), "layouts.base_pose"),
    (dict(LAYOUTS, goal={"x": [1.0, 0.5]}), "layouts.goal.x"),
    (dict(LAYOUTS, clearance=-1.0), "layouts.clearance"),
])
def test_a_bad_layouts_section_names_the_file_and_field(tmp_path, layouts, field):
    path = write_tiny_task(tmp_path, layouts=layouts)
    with pytest.raises(ConfigError, match=f"field '{field}") as e:
        load_task(path)
    assert str(path) in str(e.value)


def test_random_poses_need_a_layouts_section_and_n_at_least_one(tmp_path):
    task = load_task(write_tiny_task(tmp_path))
    with pytest.raises(ValueError, match="--pose: 'random:2'.*declares no layouts"):
        expand_poses(task, ["random:2"], seed=0, name="--pose")
    task = load_task(write_tiny_task(tmp_path, layouts=LAYOUTS))
    with pytest.raises(ValueError, match="N must be >= 1"):
        expand_poses(task, ["random:0"], seed=0, name="--pose")
    with pytest.raises(ValueError, match="random:N"):
        expand_poses(task, ["random"], seed=0, name="--pose")
    new, names = expand_poses(task, ["1", "random:2"], seed=5)
    assert names == ["1", "r5-0", "r5-1"] and set(names) <= set(new.poses) and "r5-0" not in task.poses


def test_wmppi_eval_runs_random_layouts_drawn_from_its_seed(tmp_path):
    path = write_tiny_task(tmp_path, layouts=LAYOUTS)
    out = tmp_path / "eval"
    assert main(["eval", str(path), "--pose", "random:2", "--runs", "1", "--seed", "7", "--max-time", "0.12",
                 "--out", str(out)]) == 0
    data = json.loads((out / "results.json").read_text())
    assert data["poses"] == ["r7-0", "r7-1"] and [e["seed"] for e in data["episodes"]] == [7, 7]
    assert main(["eval", str(path), "--pose", "random:x", "--out", str(out)]) == 2
