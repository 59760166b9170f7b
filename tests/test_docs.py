"""The documentation's code runs: docs/new_robot.md adds a robot, an objective and a pushing arm that wmppi does
not ship."""

import re
import runpy
from pathlib import Path

import numpy as np
import pytest

DOCS = Path(__file__).resolve().parent.parent / "docs"


def test_new_robot_page_runs_and_reaches(tmp_path, capsys):
    src = (DOCS / "new_robot.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", src, re.S)
    assert len(blocks) == 5
    page = tmp_path / "new_robot_page.py"  # Warp reads kernel source from a real file
    page.write_text("\n".join(blocks))
    namespace = runpy.run_path(str(page))
    out = capsys.readouterr().out
    distances = [float(m) for m in re.findall(r"distance to goal ([0-9.eE+-]+)", out)]
    assert len(distances) == 2, out
    # the arm starts with its tip 0.7 m out along x, 0.5 m from the goal: both objectives bring it close
    assert all(d < 0.1 for d in distances), out
    assert np.all(np.isfinite(namespace["tip"]))
    # the second robot: the paddle arm pushes the box from 0.36 m towards its goal
    pushed = re.findall(r"box to goal: start ([0-9.eE+-]+) end ([0-9.eE+-]+)", out)
    assert len(pushed) == 1, out
    start, end = map(float, pushed[0])
    assert start == pytest.approx(0.36, abs=0.01)
    assert end < 0.5 * start, out
