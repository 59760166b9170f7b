"""The Table I evaluation harness: ``wmppi eval`` end to end (CPU, short), the table, the progress bar, errors."""

import io
import json

import numpy as np
import pytest

from wmppi.cli import main
from wmppi.evaluation import EpisodeRecord, EvaluationResult, check_arguments, evaluate, summarize
from wmppi.progress import ProgressBar
from wmppi.report import markdown_table
from wmppi.task import load_task

EPISODE_FIELDS = {"pose", "seed", "success", "time_to_goal", "steps", "plan_time_mean", "final_distance",
                  "final_yaw_error", "touched_forbidden", "real_time_factor", "peak_speed"}


def _record(pose, seed, success, time_to_goal=None):
    return EpisodeRecord(pose=pose, seed=seed, success=success, time_to_goal=time_to_goal, steps=10,
                         plan_time_mean=0.01, final_distance=0.02 if success else 0.8, final_yaw_error=0.05,
                         touched_forbidden=False, real_time_factor=2.0, peak_speed=0.3)


def _result(episodes, poses, runs):
    return EvaluationResult(task_name="push_box", device="cpu", device_name="CPU", samples=64, seed=0,
                            max_time=30.0, dt=0.04, poses=poses, runs=runs, episodes=episodes, commit=None)


def test_the_commit_is_read_before_the_first_episode(monkeypatch):
    # a commit made while a long evaluation runs must not relabel it: the stamp is the HEAD at the start
    import wmppi.episode
    import wmppi.evaluation

    head = ["a" * 40]
    monkeypatch.setattr(wmppi.evaluation, "git_commit", lambda: head[0])
    real = wmppi.episode.run_episode

    def episode(*args, **kwargs):
        result = real(*args, **kwargs)
        head[0] = "b" * 40  # committed while the episode ran
        return result

    monkeypatch.setattr(wmppi.episode, "run_episode", episode)
    calls = []

    class Recorder:  # an EvaluationProgress: told of each episode's start, state and end
        def start(self, label):
            calls.append(("start", label))

        def update(self, sim_time, distance, yaw_error, rate_hz=float("nan")):
            calls.append(("update", sim_time))

        def finish(self, record):
            calls.append(("finish", record.seed))

        def close(self):
            calls.append(("close",))

    result = evaluate("push_box", poses=["1"], runs=1, samples=8, max_time=0.08, progress=Recorder())
    assert head[0] == "b" * 40 and result.commit == "a" * 40
    assert calls[0] == ("start", "pose 1 run 1/1 seed 0") and calls[-2:] == [("finish", 0), ("close",)]
    assert [c[0] for c in calls[1:-2]] == ["update"] * result.episodes[0].steps


def test_wmppi_eval_writes_results_table_and_plot(tmp_path, capsys):
    out = tmp_path / "eval"
    rc = main(["eval", "push_box", "--pose", "1", "--runs", "1", "--samples", "16", "--max-time", "0.4",
               "--out", str(out)])
    assert rc == 0
    data = json.loads((out / "results.json").read_text())
    assert data["task"] == "push_box" and data["samples"] == 16 and data["device"] == "cpu"
    assert data["device_name"] and "commit" in data
    assert data["commit"] is None or len(data["commit"]) == 40
    assert data["poses"] == ["1"] and data["runs"] == 1
    assert len(data["episodes"]) == 1
    episode = data["episodes"][0]
    assert set(episode) == EPISODE_FIELDS
    assert episode["pose"] == "1" and episode["seed"] == 0
    assert 1 <= episode["steps"] <= 10  # 0.4 s / 0.04 s; all 10 unless the episode ended early
    assert episode["success"] or episode["touched_forbidden"] or episode["steps"] == 10
    assert episode["final_distance"] > 0.0 and episode["plan_time_mean"] > 0.0
    assert len(data["summary"]) == 1 and data["summary"][0]["runs"] == 1

    rows = [line for line in (out / "table.md").read_text().splitlines() if line.startswith("|")]
    assert len(rows) == 3  # header, separator, one pose
    assert "success rate" in rows[0] and "time to goal" in rows[0]
    assert "push_box" in rows[2] and ("0/1" in rows[2] or "1/1" in rows[2])
    assert "K = 16" in (out / "table.md").read_text()

    png = out / "push_box.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    captured = capsys.readouterr()
    assert "1/1" in captured.err  # the progress bar (stderr is not a TTY: one line per episode)
    assert "| push_box | 1 |" in captured.out


def test_markdown_table_mean_and_std_over_successes_only():
    episodes = [_record("1", 0, True, 10.0), _record("1", 1, False), _record("1", 2, True, 14.0),
                _record("2", 0, False), _record("2", 1, False)]
    result = _result(episodes, ["1", "2"], 3)
    table = markdown_table(result)
    rows = [line for line in table.splitlines() if line.startswith("|")]
    assert len(rows) == 4
    pose1 = [c.strip() for c in rows[2].strip("|").split("|")]
    pose2 = [c.strip() for c in rows[3].strip("|").split("|")]
    std = np.std([10.0, 14.0], ddof=1)
    assert pose1[:3] == ["push_box", "1", "3"]
    assert pose1[3].startswith("2/3")
    assert pose1[4] == f"12.00 ± {std:.2f}"
    assert pose2[:3] == ["push_box", "2", "2"] and pose2[3].startswith("0/2") and pose2[4] == "-"
    assert "cpu" in table and "K = 64" in table

    summary = summarize("1", episodes[:3])
    assert summary.successes == 2 and summary.success_rate == pytest.approx(2 / 3)
    assert summary.time_to_goal_mean == pytest.approx(12.0) and summary.time_to_goal_std == pytest.approx(std)
    one = summarize("1", [_record("1", 0, True, 7.5)])
    assert one.time_to_goal_mean == 7.5 and one.time_to_goal_std == 0.0
    none = summarize("2", episodes[3:])
    assert none.time_to_goal_mean is None and none.time_to_goal_std is None
    assert json.dumps(result.to_dict(), allow_nan=False)  # strict JSON


def test_progress_bar_in_place_on_a_tty_and_one_line_per_episode_otherwise():
    class Tty(io.StringIO):
        def isatty(self):
            return True

    record = _record("1", 0, True, 3.0)
    plain = io.StringIO()
    bar = ProgressBar(2, plain)
    bar.start("pose 1 run 1/2 seed 0")
    bar.update(0.5, 1.0, 0.1, 50.0)
    bar.finish(record)
    assert plain.getvalue().count("\n") == 1 and "\r" not in plain.getvalue() and "1/2" in plain.getvalue()

    tty = Tty()
    bar = ProgressBar(1, tty, refresh=1e9)
    bar.start("pose 1 run 1/1 seed 0")
    bar.update(0.5, 1.234, 0.1, 50.0)
    bar.finish(record)
    text = tty.getvalue()
    assert text.count("\r") >= 3 and "1.234" in text and text.endswith("\n") and text.count("\n") == 1


def test_cli_rejects_bad_arguments(capsys, tmp_path):
    assert main(["eval", "push_box", "--runs", "0", "--out", str(tmp_path)]) == 2
    assert "wmppi: --runs: must be an integer >= 1, got 0" in capsys.readouterr().err
    assert main(["eval", "push_box", "--pose", "7", "--runs", "1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("wmppi: --pose:") and "'7'" in err and "1, 2" in err
    assert main(["eval", "push_box", "--samples", "1", "--out", str(tmp_path)]) == 2
    assert "wmppi: --samples:" in capsys.readouterr().err
    assert main(["eval", "push_box", "--max-time", "0", "--out", str(tmp_path)]) == 2
    assert "wmppi: --max-time:" in capsys.readouterr().err
    assert not (tmp_path / "results.json").exists()


def test_evaluate_names_the_argument_in_its_errors():
    task = load_task("push_box")
    with pytest.raises(ValueError, match=r"^runs: must be an integer >= 1, got 0"):
        evaluate(task, runs=0)
    with pytest.raises(ValueError, match=r"^poses: unknown pose '3'"):
        evaluate(task, poses=["1", "3"], runs=1)
    with pytest.raises(TypeError, match=r"^progress: must have start, update, finish and close"):
        evaluate(task, runs=1, progress=True)
    assert check_arguments(task, None, 1) == list(task.poses)
    assert check_arguments(task, ["2", "1", "2"], 1) == ["2", "1"]
    assert check_arguments(task, 1, 1) == ["1"]


class _ScriptedPlanner:
    """Stands in for the planner: no planning, a fixed diagnostics record."""

    def compute_action(self, observation):
        return np.zeros(1)

    def diagnostics(self):
        return type("D", (), {"min_cost": 0.0, "eta": 1.0})()


class _ScriptedWorld:
    """A world whose object follows a given path of x positions, one per control step (y = 0, z = 0)."""

    def __init__(self, xs, dt):
        self.xs, self.dt, self.step, self.time = xs, dt, 0, 0.0
        self.touched_forbidden, self.real_time_factor = False, 1.0

    def observe(self):
        return None

    def apply(self, command):
        pass

    def advance(self):
        self.step += 1
        self.time += self.dt

    def pose_of(self, actor):
        return np.array([self.xs[min(self.step, len(self.xs) - 1)], 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])


@pytest.mark.parametrize("hold_time, expected", [(0.0, 3), (0.2, 10)])
def test_success_must_hold_for_the_hold_time(hold_time, expected):
    """An object that passes through the goal for two steps succeeds only without a hold time; with 0.2 s (five
    steps) the episode succeeds when the object arrives to stay, and its time to goal is the arrival."""
    import dataclasses

    from wmppi.episode import run_episode

    task = load_task("push_box")
    goal_x = task.pose("1").goal[0]
    task = dataclasses.replace(task, success=dataclasses.replace(task.success, hold_time=hold_time))
    dt = task.simulation.dt
    # the object at the goal after steps 3 and 4, away, then at the goal from step 10 on (the goal moved to y = 0)
    xs = [goal_x + 1.0] * 3 + [goal_x] * 2 + [goal_x + 1.0] * 5 + [goal_x] * 20
    world = _ScriptedWorld(xs, dt)
    shifted = dataclasses.replace(task, poses={name: dataclasses.replace(p, goal=(p.goal[0], 0.0, p.goal[2]))
                                               for name, p in task.poses.items()})
    result = run_episode(shifted, pose="1", planner=_ScriptedPlanner(), world=world, max_time=2.0)
    assert result.success
    assert result.time_to_goal == pytest.approx(expected * dt)
    if hold_time > 0.0:
        assert result.steps == expected + 5  # it waited out the hold
    assert result.peak_speed == pytest.approx(1.0 / dt)  # its 1 m jumps between two steps


def test_the_peak_speed_is_the_fastest_step_of_the_objects_path():
    """A thrown object stands out: 1 cm a step, then one step of 0.5 m, is a peak of 0.5 m / dt."""
    from wmppi.episode import run_episode

    task = load_task("push_box")
    dt = task.simulation.dt
    xs = [0.01 * i for i in range(10)]
    slow = run_episode(task, pose="1", planner=_ScriptedPlanner(), world=_ScriptedWorld(xs, dt), max_time=0.2)
    assert not slow.success and slow.peak_speed == pytest.approx(0.01 / dt)
    thrown = run_episode(task, pose="1", planner=_ScriptedPlanner(),
                         world=_ScriptedWorld(xs[:3] + [x + 0.5 for x in xs[3:]], dt), max_time=0.2)
    assert thrown.peak_speed == pytest.approx(0.51 / dt)


def test_a_hold_time_is_recorded_and_bounds_the_time_limit():
    import dataclasses

    result = dataclasses.replace(_result([_record("1", 0, True, 4.0)], ["1"], 1), hold_time=0.2)
    assert result.to_dict()["hold_time"] == 0.2
    assert "a success held 0.2 s" in markdown_table(result)
    assert "held" not in markdown_table(dataclasses.replace(result, hold_time=0.0))
    task = load_task("pick")
    assert task.success.hold_time == 0.2
    with pytest.raises(ValueError, match="max_time.*hold_time"):
        check_arguments(task, max_time=0.2)
    check_arguments(task, max_time=0.5)
