"""The viewer extra is optional: a missing library is named, with the install command, before anything runs."""

import sys

import pytest

from wmppi.cli import main
from wmppi.viewers import ViewerExtraMissing, check_available


def test_import_wmppi_loads_no_viewer_library():
    """Beyond what ``import newton`` loads itself (it tries rerun and pxr)."""
    import subprocess

    code = ("import sys, newton; before = set(sys.modules); "
            "import wmppi, wmppi.planner, wmppi.recorder, wmppi.watch, wmppi.replay, wmppi.cli; "
            "libs = {'pyglet', 'imageio', 'imageio_ffmpeg', 'rerun', 'pxr', 'viser', 'OpenGL'}; "
            "print(sorted(libs & (set(sys.modules) - before)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


@pytest.mark.parametrize("record, module, package", [("run.mp4", "imageio_ffmpeg", "imageio-ffmpeg"),
                                                     ("run.rrd", "rerun", "rerun-sdk"),
                                                     ("run.usd", "pxr", "usd-core"),
                                                     ("run.viser", "viser", "viser")])
def test_a_missing_library_names_the_extra(monkeypatch, record, module, package):
    monkeypatch.setitem(sys.modules, module, None)  # import fails as if it were not installed
    with pytest.raises(ViewerExtraMissing) as e:
        check_available(record=record)
    assert f"package {package!r}" in str(e.value) and "pip install 'wmppi[viewer]'" in str(e.value)


def test_cli_reports_the_missing_extra_before_running(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    out = tmp_path / "run.mp4"
    assert main(["run", "push_box", "--record", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--record run.mp4 needs the viewer extra" in err and "pip install 'wmppi[viewer]'" in err
    assert not out.exists()


def test_viewer_gl_without_a_display_says_what_to_do(monkeypatch, capsys):
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["run", "push_box", "--viewer", "gl"]) == 2
    err = capsys.readouterr().err
    assert "no display" in err and "--record run.mp4" in err and "--viewer viser" in err


@pytest.mark.parametrize("argv, message", [(["--record", "run.avi"], "unknown format '.avi'"),
                                           (["--record", "run.mp4", "--viewer", "usd"], "give one of them"),
                                           (["--traces", "-1"], "--traces: must be >= 0")])
def test_bad_viewer_arguments_are_rejected(argv, message, capsys):
    assert main(["run", "push_box", *argv]) == 2
    assert message in capsys.readouterr().err
