"""The search space of wmppi tune: the defaults from a task, the tune section (fix, bound, add) and its errors,
values written back into a task file's mapping, the score's order. No episodes run."""

import math

import pytest
from tune_tiny_task import write_tiny_task

from wmppi.config import ConfigError
from wmppi.schema import load_yaml
from wmppi.task import load_task, task_path
from wmppi.tune.space import apply_values, default_space, search_space, start_values
from wmppi.tune.trial import score


def test_the_default_space_spans_each_weight_sigma_option_and_the_eta_band():
    task = load_task("push_box")
    space = {p.name: p for p in default_space(task)}
    weights = [n for n in space if n.endswith(".weight")]
    assert len(weights) == len(task.objective)  # every term's weight
    goal = space["objective[1].weight"]
    assert (goal.low, goal.high, goal.log, goal.start) == pytest.approx((0.4, 40.0, True, 4.0))
    assert "objective[2].radius" in space and "objective[0].radius" not in space  # only options in use
    sigma = space["robots[0].controls[2].noise_sigma"]
    assert sigma.low == pytest.approx(0.2) and sigma.high == pytest.approx(1.8) and sigma.log
    assert space["mppi.eta_lower"].start == 5.0 and space["mppi.eta_ratio"].start == pytest.approx(2.0)
    assert all(p.low <= p.start <= p.high for p in space.values())


def test_fix_bound_and_add_change_the_space(tmp_path):
    tune = {"fix": ["objective[3].weight"],
            "bound": {"objective[1].weight": {"low": 0.05, "high": 2.0, "log": False}},
            "add": {"mppi.horizon": {"low": 4, "high": 12}, "objective[0].radius": [0.1, 0.5]}}
    task = load_task(write_tiny_task(tmp_path, tune=tune))
    space = {p.name: p for p in search_space(task)}
    assert "objective[3].weight" not in space
    bound = space["objective[1].weight"]
    assert (bound.low, bound.high, bound.log) == (0.05, 2.0, False)
    horizon = space["mppi.horizon"]
    assert horizon.integer and (horizon.low, horizon.high, horizon.start) == (4, 12, 8)
    assert space["objective[0].radius"].start == 0.0 and space["objective[0].radius"].log
    assert start_values(task, list(space.values()))["objective[0].radius"] == 0.1  # clipped into its bounds


@pytest.mark.parametrize("tune, field, words", [
    ({"fixx": []}, "tune.fixx", "unknown key"),
    ({"fix": ["objective[9].weight"]}, "tune.fix[0]", "not in the default search space"),
    ({"bound": {"objective[1].weight": [2.0, 1.0]}}, "tune.bound.objective[1].weight", "low must be < high"),
    ({"bound": {"objective[1].weight": [0.0, 1.0]}}, "tune.bound.objective[1].weight.low", "log scale"),
    ({"bound": {"mppi.horizon": [4, 9]}}, "tune.bound.mppi.horizon", "use add"),
    ({"add": {"mppi.horizon": [4.5, 9]}}, "tune.add.mppi.horizon.low", "an integer"),
    ({"add": {"mppi.noise": [1, 2]}}, "tune.add.mppi.noise", "unknown parameter"),
    ({"add": {"objective[1].weight": [1, 2]}}, "tune.add.objective[1].weight", "use bound"),
    ({"fix": ["mppi.eta_lower"], "bound": {"mppi.eta_lower": [2, 4]}}, "tune.bound.mppi.eta_lower", "also fixed"),
])
def test_a_bad_tune_section_names_the_file_and_field(tmp_path, tune, field, words):
    path = write_tiny_task(tmp_path, tune=tune)
    with pytest.raises(ConfigError) as e:
        load_task(path)
    assert str(path) in str(e.value) and f"field '{field}'" in str(e.value) and words in str(e.value)


def test_values_are_written_into_the_task_files_mapping():
    data = load_yaml(task_path("push_box"))
    new = apply_values(data, {"objective[1].weight": 7.5, "robots[0].controls[1].noise_sigma": 0.3,
                              "mppi.eta_lower": 4.0, "mppi.eta_ratio": 3.0, "mppi.horizon": 10})
    assert new["objective"][1]["weight"] == 7.5 and data["objective"][1]["weight"] == 4.0  # a copy
    assert new["robots"][0]["controls"][1]["noise_sigma"] == 0.3
    assert new["mppi"]["eta_lower"] == 4.0 and new["mppi"]["eta_upper"] == pytest.approx(12.0)
    assert new["mppi"]["horizon"] == 10 and isinstance(new["mppi"]["horizon"], int)
    # a tuned eta_lower without a tuned ratio keeps the file's ratio (10 / 5)
    assert apply_values(data, {"mppi.eta_lower": 8.0})["mppi"]["eta_upper"] == pytest.approx(16.0)


def test_a_trial_of_an_added_term_option_loads_with_the_same_search_space(tmp_path):
    from wmppi.tune.trial import TrialSettings, prepare, task_with_values

    tune = {"add": {"mppi.horizon": {"low": 4, "high": 12}, "objective[0].radius": [0.1, 0.5]}}
    path = write_tiny_task(tmp_path, tune=tune)
    prepared = prepare(TrialSettings(task=str(path), episodes=1, device="cpu"))
    before = {p.name: (p.low, p.high, p.log) for p in prepared.space}
    values = {**start_values(prepared.task, prepared.space), "objective[0].radius": 0.3}
    task = task_with_values(prepared, values)  # the radius, now > 0, is in the default space: bound, not add
    assert task.objective[0].radius == 0.3
    assert task.tune == {"add": {"mppi.horizon": {"low": 4, "high": 12}}, "bound": {"objective[0].radius": [0.1, 0.5]}}
    assert {p.name: (p.low, p.high, p.log) for p in search_space(task)} == before
    # the study's first trial (the radius clipped into its bounds) loads too; the file's own mapping is unchanged
    assert task_with_values(prepared, start_values(prepared.task, prepared.space)).objective[0].radius == 0.1
    assert prepared.data["tune"] == tune


def test_the_score_ranks_success_rate_first_then_time_then_distance():
    n = 4
    # 2 slow successes beat 1 fast success and three failures that came close
    assert score(2, [0.5, 0.5, 1.0, 1.0], n) > score(1, [0.0, 0.5, 0.5, 0.5], n)
    # equal successes: the faster wins; equal times: the failure that came closer wins
    assert score(2, [0.1, 0.1, 1.0, 1.0], n) > score(2, [0.3, 0.3, 1.0, 1.0], n)
    assert score(1, [0.1, 0.6, 1.0, 1.0], n) > score(1, [0.1, 0.9, 1.0, 1.0], n)
    assert math.isclose(score(4, [0.0] * 4, n), 1.0)


def test_the_tuning_pages_sections_load():
    # docs/tuning.md's tune section on push_box_diffdrive (its goal_yaw term has no fade radius to add), its
    # layouts section on push_box (which ships it)
    import re
    from pathlib import Path

    import yaml

    from wmppi.schema import from_mapping
    from wmppi.task import TaskConfig

    page = (Path(__file__).resolve().parent.parent / "docs" / "tuning.md").read_text()
    blocks = [yaml.safe_load(b) for b in re.findall(r"```yaml\n(.*?)```", page, re.S)]
    alone = [b["tune"] for b in blocks if "tune" in b and "objective" not in b]
    # each key's first block (a later one written first, then overwritten)
    sections = {key: b[key] for b in blocks[::-1] for key in ("tune", "layouts") if key in b and "objective" not in b}
    for name, key in (("push_box_diffdrive", "tune"), ("push_box", "layouts")):
        data = dict(load_yaml(task_path(name)), **{key: sections[key]})
        source = str(task_path(name))
        task = from_mapping(TaskConfig, dict(data, source=source, folder=str(task_path(name).parent)), source)
        if key == "tune":
            names = {p.name for p in search_space(task)}
            assert {"mppi.horizon", "mppi.n_knots", "objective[2].radius"} <= names
            assert "objective[4].weight" not in names
        else:
            assert task.layouts == load_task("push_box").layouts
    # the objective alone: the noise sigmas and the eta band fixed, every weight and the contact margin searched
    data = dict(load_yaml(task_path("push_box_diffdrive")), tune=alone[1])
    source = str(task_path("push_box_diffdrive"))
    task = from_mapping(TaskConfig, dict(data, source=source, folder=str(task_path("push_box_diffdrive").parent)),
                        source)
    assert [p.name for p in search_space(task)] == [f"objective[{i}].weight" for i in range(5)] + [
        "objective[4].margin"]
    # the candidate term at weight 0, appended to push_box_diffdrive's five terms: its weight is searched from 0
    candidate = next(b for b in blocks if "objective" in b and "tune" in b)
    data = load_yaml(task_path("push_box_diffdrive"))
    data = dict(data, objective=data["objective"] + candidate["objective"], tune=candidate["tune"])
    source = "candidate.yaml"
    task = from_mapping(TaskConfig, dict(data, source=source, folder=str(task_path("push_box_diffdrive").parent)),
                        source)
    space = {p.name: p for p in search_space(task)}
    weight = space["objective[5].weight"]
    assert (weight.low, weight.high, weight.log, weight.start) == (0.0, 20.0, False, 0.0)
    assert start_values(task, list(space.values()))["objective[5].weight"] == 0.0  # the first trial: the file's cost
    tuned = apply_values(data, {"objective[5].weight": 3.0}, source=source)  # now > 0: bound, the same range
    assert tuned["objective"][5]["weight"] == 3.0 and tuned["tune"] == {"bound": candidate["tune"]["add"]}
    task = from_mapping(TaskConfig, dict(tuned, source=source, folder=str(task_path("push_box_diffdrive").parent)),
                        source)
    assert {p.name: (p.low, p.high, p.log) for p in search_space(task)} == {
        n: (p.low, p.high, p.log) for n, p in space.items()}


def test_wmppi_tune_without_the_extra_names_it(monkeypatch, capsys):
    import sys

    from wmppi.cli import main

    monkeypatch.setitem(sys.modules, "optuna", None)  # import optuna fails as if it were not installed
    assert main(["tune", "push_box"]) == 2
    assert "pip install 'wmppi[tune]'" in capsys.readouterr().err


@pytest.mark.parametrize("args, words", [
    (["--trials", "0"], "--trials: must be >= 1"),
    (["--episodes", "0"], "--episodes: must be >= 1"),
    (["--poses", "7"], "--poses: unknown pose '7'"),
    (["--poses", "random:3"], "--poses: 'random:3'"),
    (["--prune-after", "-1"], "--prune-after"),
])
def test_wmppi_tune_rejects_bad_arguments_before_any_trial(tmp_path, monkeypatch, capsys, args, words):
    from wmppi.cli import main

    monkeypatch.chdir(tmp_path)

    task = write_tiny_task(tmp_path)  # no layouts section: random:N is an error
    assert main(["tune", str(task), "--out", str(tmp_path / "t.yaml"), *args]) == 2
    assert words in capsys.readouterr().err


def test_a_failure_is_scored_by_how_far_it_stayed_from_every_part_of_success():
    import dataclasses

    import numpy as np

    from wmppi.episode import EpisodeResult
    from wmppi.tune.trial import episode_penalty

    task = load_task("push_box")  # position and yaw checked, yaw_symmetry 4
    start = [0.6, 0.0, 0.15]  # the box in pose 1; the goal 1.43 m away
    r = EpisodeResult(success=False, time_to_goal=None, steps=10, plan_time_mean=0.01, final_distance=0.0,
                      final_yaw_error=0.0, touched_forbidden=False, path=np.array([start, start]), costs=np.zeros(10),
                      etas=np.zeros(10), real_time_factor=1.0, peak_speed=0.0)
    at_goal = episode_penalty(task, "1", r, 30.0)
    wrong_yaw = episode_penalty(task, "1", dataclasses.replace(r, final_yaw_error=0.6), 30.0)
    far = episode_penalty(task, "1", dataclasses.replace(r, final_distance=0.7), 30.0)
    hit = episode_penalty(task, "1", dataclasses.replace(r, touched_forbidden=True), 30.0)
    success = episode_penalty(task, "1", dataclasses.replace(r, success=True, time_to_goal=6.0), 30.0)
    assert success == pytest.approx(0.1) and at_goal == pytest.approx(0.5)
    # the yaw error counts as much as the distance: pi / 4 of yaw error is as bad as not moving the box
    assert wrong_yaw == pytest.approx(0.5 + 0.25 * 0.6 / (math.pi / 4))
    assert far == pytest.approx(0.5 + 0.25 * 0.7 / math.hypot(2.0 - 0.6, 0.3))
    assert hit == 1.0 and success < at_goal < far < hit and at_goal < wrong_yaw < hit
    # a task that does not check the yaw scores the distance alone
    no_yaw = dataclasses.replace(task, success=dataclasses.replace(task.success, yaw_tolerance=None))
    assert episode_penalty(no_yaw, "1", dataclasses.replace(r, final_distance=0.7, final_yaw_error=0.6), 30.0) == \
        pytest.approx(0.5 + 0.5 * 0.7 / math.hypot(2.0 - 0.6, 0.3))
