"""benchmarks/bench_soak.py: its counts could catch a drift (a NaN, a warning), at a few steps."""

import importlib.util
import re
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "benchmarks" / "bench_soak.py"


@pytest.fixture(scope="module")
def soak():
    spec = importlib.util.spec_from_file_location("bench_soak", BENCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


ARGS = ["--steps", "8", "--episode-steps", "2", "--samples", "16"]


def test_a_short_soak_over_every_pushing_task(soak, capsys):
    assert soak.main(ARGS) == 0
    out = capsys.readouterr().out
    assert "steps 8, episodes 4 (push_box 2, push_box_diffdrive 2)" in out, out
    assert "NaN count: 0" in out
    assert re.search(r"RSS: start [0-9.]+ MiB, end [0-9.]+ MiB", out), out
    assert "push_sphere pose 2" in out  # every pushing task's every pose has its planner


def test_a_nan_and_a_warning_are_counted(soak, capsys, monkeypatch):
    import warnings

    import numpy as np

    from wmppi.planner import Planner

    real = Planner.compute_action
    calls = [0]

    def failing(self, state):
        calls[0] += 1
        if calls[0] == 4:  # after the two planners' first steps: the second step of the soak
            warnings.warn("a drift", RuntimeWarning)
            return np.full(self.config.nu, np.nan)
        return real(self, state)

    monkeypatch.setattr(Planner, "compute_action", failing)
    assert soak.main(ARGS + ["--tasks", "push_sphere"]) == 1
    out = capsys.readouterr().out
    assert "NaN count: 1" in out
    assert "warnings: 1\n  1 x RuntimeWarning: a drift" in out
