"""docs/viewer.md's recorder example runs and writes what it says."""

import re
import runpy
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parent.parent / "docs"


def test_recorder_example_runs(tmp_path, monkeypatch):
    for module in ("pyglet", "imageio_ffmpeg"):
        pytest.importorskip(module, reason="the viewer extra")
    (block,) = re.findall(r"```python\n(.*?)```", (DOCS / "viewer.md").read_text(), re.S)
    monkeypatch.chdir(tmp_path)
    page = tmp_path / "viewer_page.py"
    page.write_text(block)
    namespace = runpy.run_path(str(page))
    T = namespace["planner"].config.horizon
    assert namespace["traces"]["paths"].shape == (20, 2, 32, T, 3)
    assert (tmp_path / "run.mp4").stat().st_size > 0 and namespace["recorder"].frames == 20
