"""Bad command-line arguments of ``wmppi run`` end with a message that names them, before any planning."""

import pytest

from wmppi.cli import main


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "-1", "0"])
def test_run_rejects_a_max_time_that_is_not_a_positive_finite_time(capsys, value):
    assert main(["run", "push_box", f"--max-time={value}", "--device", "cpu"]) == 2
    captured = capsys.readouterr()
    assert "--max-time: must be > 0 [s]" in captured.err
    assert "wmppi run push_box" not in captured.out  # refused before the banner and the planner


def test_run_rejects_a_max_time_within_the_hold_time(capsys, tmp_path):
    from wmppi.task import task_path

    text = task_path("push_box").read_text().replace("max_time:", "hold_time: 0.5\n  max_time:", 1)
    path = tmp_path / "held.yaml"
    path.write_text(text)
    assert main(["run", str(path), "--max-time", "0.5", "--device", "cpu"]) == 2
    assert "--max-time: must exceed the task's success.hold_time" in capsys.readouterr().err


def test_run_rejects_an_unknown_pose(capsys):
    assert main(["run", "push_box", "--pose", "nine", "--device", "cpu"]) == 2
    assert "--pose: unknown pose 'nine'" in capsys.readouterr().err


def test_run_rejects_a_seed_out_of_range(capsys):
    assert main(["run", "push_box", "--seed", str(2**40), "--device", "cpu"]) == 2
    assert "seed" in capsys.readouterr().err


def test_run_rejects_a_max_time_below_one_control_period(capsys):
    assert main(["run", "push_box", "--max-time", "0.01", "--device", "cpu"]) == 2
    assert "--max-time: must be at least one control period" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["run", "eval"])
def test_an_unknown_device_names_the_argument(capsys, command):
    assert main([command, "push_box", "--device", "tpu", "--max-time", "1"]) == 2
    assert "--device:" in capsys.readouterr().err


def test_check_arguments_of_run_episode():
    from wmppi.episode import run_episode
    from wmppi.task import load_task

    task = load_task("push_box")
    for bad in (float("nan"), float("inf"), -1.0, 0.0, 0.01, "1", True):
        with pytest.raises(ValueError, match="run_episode: max_time"):
            run_episode(task, max_time=bad, samples=8, device="cpu")


def test_samples_beyond_int32_are_refused():
    from wmppi.config import ConfigError, MPPIConfig

    with pytest.raises(ConfigError, match="field 'samples': must be at most 2147483647"):
        MPPIConfig(samples=2**40)
