"""Newton's viewers opened for wmppi: a live kind (gl, viser, rerun, usd) or a recording chosen by its extension.

The viewer libraries are the ``viewer`` extra; a missing one gives :class:`ViewerExtraMissing`, naming it.
"""

from __future__ import annotations

import importlib
import os
import socket
import sys
from pathlib import Path

__all__ = ["LIVE_KINDS", "RECORD_FORMATS", "ViewerExtraMissing", "check_available", "has_display",
           "open_live_viewer", "open_recording_viewer", "require"]

LIVE_KINDS = ("gl", "viser", "rerun", "usd")
"""``--viewer`` choices."""

RECORD_FORMATS = {
    ".mp4": "video rendered off-screen (ViewerGL, imageio-ffmpeg)",
    ".png": "the last frame rendered off-screen (ViewerGL)",
    ".rrd": "Rerun recording (ViewerRerun)",
    ".usd": "time-sampled USD (ViewerUSD)",
    ".usda": "time-sampled USD, text (ViewerUSD)",
    ".viser": "Viser recording for its static web player (ViewerViser)",
    ".json": "Newton state recording (ViewerFile; no lines)",
    ".bin": "Newton state recording, CBOR (ViewerFile; no lines)",
}
"""``--record`` formats by extension."""

_MODULES = {  # what each viewer needs: (module, PyPI package)
    "gl": [("pyglet", "pyglet")],
    "video": [("imageio", "imageio"), ("imageio_ffmpeg", "imageio-ffmpeg")],
    "image": [("imageio", "imageio")],
    "rerun": [("rerun", "rerun-sdk")],
    "usd": [("pxr", "usd-core")],
    "viser": [("viser", "viser")],
    "file": [],
    "bin": [("cbor2", "cbor2")],
}


class ViewerExtraMissing(ImportError):
    """A library of the ``viewer`` extra is not installed."""


def require(what: str, needs: str) -> None:
    """Raise :class:`ViewerExtraMissing` unless the modules of ``needs`` (a key of the table above) import.

    ``what`` names the feature in the message (e.g. ``"wmppi run --record x.mp4"``).
    """
    for module, package in _MODULES[needs]:
        try:
            importlib.import_module(module)
        except ImportError:
            raise ViewerExtraMissing(f"{what} needs the viewer extra (module {module!r}, package {package!r} is "
                                     f"missing): pip install 'wmppi[viewer]'") from None


_NEEDS_LIVE = {"gl": ("gl",), "viser": ("viser",), "rerun": ("rerun",), "usd": ("usd",)}
_NEEDS_RECORD = {".mp4": ("gl", "video"), ".png": ("gl", "image"), ".rrd": ("rerun",),
                 ".usd": ("usd",), ".usda": ("usd",), ".viser": ("viser",), ".json": (), ".bin": ("bin",)}


def check_available(*, viewer: str | None = None, record: str | Path | None = None) -> None:
    """Fail early, before anything is built, where ``--viewer`` or ``--record`` cannot work here.

    Raises:
        ViewerExtraMissing: a library of the ``viewer`` extra is missing (named).
        RuntimeError: ``--viewer gl`` without a display (says what to do instead).
        ValueError: an unknown viewer or format.
    """
    if viewer is not None:
        if viewer not in _NEEDS_LIVE:
            raise ValueError(f"--viewer: unknown viewer {viewer!r} (choose from {', '.join(LIVE_KINDS)})")
        if viewer == "gl" and not has_display():
            raise RuntimeError(NO_DISPLAY)
        for needs in _NEEDS_LIVE[viewer]:
            require(f"--viewer {viewer}", needs)
    if record is not None:
        ext = Path(record).suffix.lower()
        if ext not in _NEEDS_RECORD:
            raise ValueError(f"--record {record}: unknown format {ext or '(no extension)'!r} (choose from "
                             f"{', '.join(RECORD_FORMATS)})")
        for needs in _NEEDS_RECORD[ext]:
            require(f"--record {Path(record).name}", needs)


NO_DISPLAY = ("--viewer gl: no display here (DISPLAY and WAYLAND_DISPLAY are unset); record the run off-screen "
              "instead with --record run.mp4 (or run.png for its last frame), or watch it in a browser with "
              "--viewer viser (or rerun)")


def has_display() -> bool:
    """Whether a window can be opened (an X11 or Wayland display on Linux; assumed elsewhere)."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _free_port(host: str) -> int:
    with socket.socket() as s:
        s.bind((host, 0))
        return s.getsockname()[1]


def _gl(*, width: int, height: int, headless: bool):
    if headless:
        import pyglet

        pyglet.options["headless"] = True  # EGL off-screen (Mesa where there is no GPU); before pyglet.window
    from newton.viewer import ViewerGL

    return ViewerGL(width=width, height=height, headless=headless, vsync=False)


def open_live_viewer(kind: str, *, width: int = 1280, height: int = 720, host: str = "127.0.0.1",
                     port: int = 8080, usd_path: str | Path = "wmppi.usda", fps: int = 25):
    """A live viewer: ``gl`` (a window), ``viser`` (a browser view served on ``host:port``), ``rerun`` (Rerun's web
    viewer) or ``usd`` (time-sampled USD written to ``usd_path``).

    Raises:
        ViewerExtraMissing: a library of the ``viewer`` extra is missing.
        RuntimeError: ``gl`` where there is no display.
        ValueError: an unknown kind.
    """
    check_available(viewer=kind)
    if kind == "gl":
        return _gl(width=width, height=height, headless=False)
    if kind == "viser":
        from newton.viewer import ViewerViser

        return ViewerViser(host=host, port=port, verbose=True)
    if kind == "rerun":
        from newton.viewer import ViewerRerun

        return ViewerRerun(app_id="wmppi")
    if kind == "usd":
        from newton.viewer import ViewerUSD

        return ViewerUSD(output_path=str(usd_path), fps=fps, num_frames=None)
    raise AssertionError(kind)


def open_recording_viewer(path: str | Path, *, width: int = 640, height: int = 480, fps: int = 25):
    """The viewer that writes ``path`` without a window, chosen by its extension (see :data:`RECORD_FORMATS`).

    Returns ``(viewer, kind)``, kind one of ``"frames"`` (ViewerGL off-screen: the caller encodes
    ``get_frame()``), ``"rerun"``, ``"usd"``, ``"viser"``, ``"file"``.

    Raises:
        ViewerExtraMissing: a library of the ``viewer`` extra is missing.
        ValueError: an unknown extension.
    """
    path = Path(path)
    ext = path.suffix.lower()
    check_available(record=path)
    if ext in (".mp4", ".png"):
        return _gl(width=width, height=height, headless=True), "frames"
    if ext == ".rrd":
        from newton._src.viewer import viewer_rerun
        from newton.viewer import ViewerRerun

        # Newton 1.8's ViewerRerun always serves, spawns or connects somewhere, and a served or connected sink
        # replaces the file sink (the .rrd kept only static data); as in a notebook, it does neither
        notebook = viewer_rerun.is_jupyter_notebook
        viewer_rerun.is_jupyter_notebook = lambda: True
        try:
            viewer = ViewerRerun(app_id="wmppi", keep_historical_data=True, record_to_rrd=str(path))
        finally:
            viewer_rerun.is_jupyter_notebook = notebook
        return viewer, "rerun"
    if ext in (".usd", ".usda"):
        from newton.viewer import ViewerUSD

        return ViewerUSD(output_path=str(path), fps=fps, num_frames=None), "usd"
    if ext == ".viser":
        from newton.viewer import ViewerViser

        return ViewerViser(host="127.0.0.1", port=_free_port("127.0.0.1"), verbose=False,
                           record_to_viser=str(path)), "viser"
    from newton.viewer import ViewerFile

    return ViewerFile(str(path)), "file"
