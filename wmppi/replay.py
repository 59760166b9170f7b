"""``wmppi replay FILE``: play back a recording as far as its format allows, and read recordings back.

- ``.viser``: writes ``FILE.html``, a self-contained page with Viser's player that plays the recording.
- ``.rrd``: opens Rerun's viewer on it (where there is a display).
- ``.json`` / ``.bin`` (Newton's recordings): played in a ViewerGL window (where there is a display).
- ``.mp4``, ``.png``, ``.usd``: summarised (frames, duration); they open in any video player, image viewer or USD
  viewer.

Every format: the traces written beside it (``FILE.traces.npz``) are summarised.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from wmppi.recorder import load_traces, traces_path
from wmppi.viewers import RECORD_FORMATS, has_display, require

__all__ = ["add_parser", "read_recording", "run", "viser_html"]


def _viser_payload(path: Path) -> dict:
    """The decoded metadata of a ``.viser`` recording (zstd-compressed msgpack, Viser's own layout)."""
    import msgspec
    import zstandard

    data = path.read_bytes()
    size = int.from_bytes(data[:8], "little")
    inner = zstandard.ZstdDecompressor().decompress(data[8:], max_output_size=size)
    n = int.from_bytes(inner[:8], "little")
    return msgspec.msgpack.decode(inner[8:8 + n])


def read_recording(path: str | Path) -> dict:
    """What a recording holds: ``frames`` (its own count: video frames, time samples of the USD's trace lines,
    Rerun rows of the trace lines, Newton's frames; None for Viser, which keeps its ``duration`` [s]), ``lines``
    (``{name: segments per frame}`` where the format keeps lines) and ``traces``
    (:func:`~wmppi.recorder.load_traces`, or None).

    Raises:
        ValueError: an unknown format.
    """
    path = Path(path)
    ext = path.suffix.lower()
    out: dict = {"frames": None, "lines": {}, "traces": None}  # lines: segments per frame, by batch
    if traces_path(path).exists():
        out["traces"] = load_traces(path)
    if ext == ".mp4":
        require(f"reading {path.name}", "video")
        import imageio_ffmpeg

        reader = imageio_ffmpeg.read_frames(str(path))
        meta = next(reader)
        out["size"] = tuple(meta["size"])
        out["fps"] = meta["fps"]
        out["frames"] = sum(1 for _ in reader)
    elif ext == ".png":
        require(f"reading {path.name}", "image")
        import imageio

        out["image"] = np.asarray(imageio.imread(str(path)))
        out["frames"] = 1
    elif ext in (".usd", ".usda"):
        require(f"reading {path.name}", "usd")
        from pxr import Usd, UsdGeom

        stage = Usd.Stage.Open(str(path))
        out["time_codes"] = (stage.GetStartTimeCode(), stage.GetEndTimeCode())
        for prim in stage.Traverse():
            if prim.IsA(UsdGeom.PointInstancer) and "/traces/" in str(prim.GetPath()) + "/":
                positions = UsdGeom.PointInstancer(prim).GetPositionsAttr()
                times = positions.GetTimeSamples()
                out["lines"][prim.GetName()] = [len(positions.Get(t)) for t in times]
        out["frames"] = max((len(v) for v in out["lines"].values()), default=0)
    elif ext == ".rrd":
        require(f"reading {path.name}", "rerun")
        import rerun as rr

        rows: dict[str, list[int]] = {}
        for chunk in rr.chunk.RrdReader(str(path)).stream():
            name = chunk.entity_path
            if not name.startswith("/traces/") or chunk.is_static:
                continue
            batch = chunk.to_record_batch()
            column = next(c for c in batch.schema.names if c.endswith("LineStrips3D:strips"))
            rows.setdefault(name.rsplit("/", 1)[-1], []).extend(
                0 if v is None else len(v) for v in batch.column(column).to_pylist())
        out["lines"] = rows
        out["frames"] = max((len(v) for v in rows.values()), default=0)
    elif ext == ".viser":
        require(f"reading {path.name}", "viser")
        payload = _viser_payload(path)
        out["duration"] = float(payload["durationSeconds"])
        names = [m.get("name", "") for _, m in payload["messages"] if m.get("type") == "LineSegmentsMessage"]
        # a batch whose size changes is re-sent as a new node (NAME__line_I)
        out["lines"] = {n.rsplit("/", 1)[-1].split("__")[0]: None for n in names if n.startswith("/traces/")}
    elif ext in (".json", ".bin"):
        from newton.viewer import ViewerFile

        vf = ViewerFile(str(path))
        vf.load_recording()
        out["frames"] = vf.get_frame_count()
    else:
        raise ValueError(f"wmppi replay: {path}: unknown format {ext!r} (choose from {', '.join(RECORD_FORMATS)})")
    return out


def viser_html(path: str | Path) -> Path:
    """Write ``FILE.html`` beside a ``.viser`` recording: Viser's static player with the recording inside."""
    import base64

    require("wmppi replay FILE.viser", "viser")
    import viser

    path = Path(path)
    page = Path(viser.__file__).parent / "client" / "build" / "index.html"
    html = page.read_text()
    inject = (f'<script>window.__VISER_EMBED_DATA__="{base64.b64encode(path.read_bytes()).decode("ascii")}";'
              f"window.__VISER_EMBED_CONFIG__={{darkMode:false}};</script>")
    head = html.index("</head>")
    out = path.with_suffix(".html")
    out.write_text(html[:head] + inject + html[head:])
    return out


def add_parser(sub) -> None:
    """The ``replay`` subcommand's parser."""
    p = sub.add_parser("replay", help="play back a recording of wmppi run --record")
    p.add_argument("file", help=f"a recording ({', '.join(RECORD_FORMATS)})")


def run(args) -> int:
    path = Path(args.file)
    if not path.exists():
        print(f"wmppi replay: {path}: no such file", file=sys.stderr)
        return 2
    try:
        info = read_recording(path)
    except (ValueError, ImportError) as e:
        print(f"wmppi: {e}", file=sys.stderr)
        return 2
    ext = path.suffix.lower()
    frames = info["frames"]
    print(f"{path}: {RECORD_FORMATS[ext]}" + (f", {frames} frame(s)" if frames is not None else "")
          + (f", {info['duration']:.2f} s" if "duration" in info else ""))
    t = info["traces"]
    if t is not None:
        N, T = t["paths"].shape[2:4]
        best = int(np.argmin(t["costs"].min(axis=1)))
        print(f"traces: {len(t['time'])} planning steps, {N} rollouts x {T} steps of {', '.join(t['bodies'])}; "
              f"lowest cost {float(np.min(t['costs'])):.3f} at t = {float(t['time'][best]):.2f} s")
    if ext == ".viser":
        print(f"wrote {viser_html(path)}: open it in a browser to play the recording")
    elif ext == ".rrd":
        if has_display():
            return subprocess.call([sys.executable, "-m", "rerun", str(path)])
        print(f"no display here: open it with Rerun's viewer elsewhere (rerun {path.name}) or in a browser at "
              f"app.rerun.io")
    elif ext in (".json", ".bin"):
        if not has_display():
            print("no display here: a window is needed to play a Newton recording (newton's example_replay_viewer)")
            return 0
        return _play_newton_recording(path)
    return 0


def _play_newton_recording(path: Path) -> int:
    import newton
    from newton.viewer import ViewerFile

    from wmppi.viewers import open_live_viewer

    vf = ViewerFile(str(path))
    vf.load_recording()
    model = newton.Model()
    vf.load_model(model)
    state = model.state()
    viewer = open_live_viewer("gl")
    viewer.set_model(model)
    for i in range(vf.get_frame_count()):
        if not viewer.is_running():
            break
        vf.load_state(state, i)
        viewer.begin_frame(i / 25.0)
        viewer.log_state(state)
        viewer.end_frame()
    viewer.close()
    return 0
