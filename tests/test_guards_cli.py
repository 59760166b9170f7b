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
