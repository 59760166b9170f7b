"""The wmppi run command."""

from wmppi.cli import main


def test_run_prints_progress_and_the_outcome(capsys):
    code = main(["run", "push_box", "--samples", "8", "--max-time", "0.4", "--device", "cpu"])
    out = capsys.readouterr().out.strip().splitlines()
    assert code == 1  # 0.4 s cannot reach the goal: failure
    assert out[0].startswith("wmppi run push_box pose 1 on cpu") and "K=8" in out[0]
    assert any(line.startswith("t=") and "box distance" in line for line in out)
    assert out[-1].startswith("failure: not reached in 0.40 s") and "ms per step" in out[-1]


def test_run_rejects_bad_arguments(capsys):
    assert main(["run", "push_boxx"]) == 2
    assert "unknown task 'push_boxx'" in capsys.readouterr().err
    assert main(["run", "push_box", "--samples", "1"]) == 2
    assert "--samples" in capsys.readouterr().err
