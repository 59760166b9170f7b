"""Newton's viewers opened for wmppi: a live kind (gl, viser, rerun, usd) or a recording chosen by its extension.

The viewer libraries are the ``viewer`` extra; a missing one gives :class:`ViewerExtraMissing`, naming it.
"""

from __future__ import annotations

import importlib
import os
import socket
import sys
from pathlib import Path

__all__ = ["LIVE_KINDS", "RECORD_FORMATS", "ViewerExtraMissing", "has_display", "open_live_viewer",
           "open_recording_viewer", "require"]

LIVE_KINDS = ("gl", "viser", "rerun", "usd")
"""``--viewer`` choices."""

RECORD_FORMATS = {
    ".mp4": "video rendered off-screen (ViewerGL, imageio-ffmpeg)",
    ".gif": "animation rendered off-screen (ViewerGL, imageio)",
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
    "gl": [("pyglet", "pyglet"), ("OpenGL", "pyopengl")],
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
    what = f"--viewer {kind}"
    if kind == "gl":
        if not has_display():
            raise RuntimeError("--viewer gl: no display here (DISPLAY and WAYLAND_DISPLAY are unset); record the run "
                               "off-screen instead with --record run.mp4 (or .png, .gif), or watch it in a browser "
                               "with --viewer viser (or rerun)")
        require(what, "gl")
        return _gl(width=width, height=height, headless=False)
    if kind == "viser":
        require(what, "viser")
        from newton.viewer import ViewerViser

        return ViewerViser(host=host, port=port, verbose=True)
    if kind == "rerun":
        require(what, "rerun")
        from newton.viewer import ViewerRerun

        return ViewerRerun(app_id="wmppi")
    if kind == "usd":
        require(what, "usd")
        from newton.viewer import ViewerUSD

        return ViewerUSD(output_path=str(usd_path), fps=fps, num_frames=None)
    raise ValueError(f"--viewer: unknown viewer {kind!r} (choose from {', '.join(LIVE_KINDS)})")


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
    what = f"--record {path.name}"
    if ext not in RECORD_FORMATS:
        raise ValueError(f"--record {path}: unknown format {ext or '(no extension)'!r} (choose from "
                         f"{', '.join(RECORD_FORMATS)})")
    if ext in (".mp4", ".gif", ".png"):
        require(what, "gl")
        require(what, "video" if ext == ".mp4" else "image")
        return _gl(width=width, height=height, headless=True), "frames"
    if ext == ".rrd":
        require(what, "rerun")
        import rerun as rr
        from newton.viewer import ViewerRerun

        # an address that is never reached keeps the viewer from serving or spawning anything; rr.save then makes
        # the file the recording's only sink (the constructor's sink would otherwise be replaced)
        viewer = ViewerRerun(app_id="wmppi", keep_historical_data=True, address=f"rerun+http://127.0.0.1:{_free_port('127.0.0.1')}/proxy")
        rr.save(str(path), default_blueprint=viewer._get_blueprint())
        return viewer, "rerun"
    if ext in (".usd", ".usda"):
        require(what, "usd")
        from newton.viewer import ViewerUSD

        return ViewerUSD(output_path=str(path), fps=fps, num_frames=None), "usd"
    if ext == ".viser":
        require(what, "viser")
        from newton.viewer import ViewerViser

        return ViewerViser(host="127.0.0.1", port=_free_port("127.0.0.1"), verbose=False,
                           record_to_viser=str(path)), "viser"
    require(what, "bin" if ext == ".bin" else "file")
    from newton.viewer import ViewerFile

    return ViewerFile(str(path)), "file"
