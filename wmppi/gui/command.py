"""``wmppi gui [TASK] [--device ...] [--host 127.0.0.1] [--port 8080]``: the parser and the command's body."""

from __future__ import annotations

import argparse
import signal
import sys
import threading

__all__ = ["add_parser", "run"]


def add_parser(sub) -> argparse.ArgumentParser:
    """Add the ``gui`` subcommand to ``sub`` (the ``wmppi`` parser's subparsers)."""
    p = sub.add_parser("gui", help="a browser page that tunes a task live while it plans (the gui extra)")
    p.add_argument("task", nargs="?", default="push_box", help="a shipped task or a task YAML file (default: push_box)")
    p.add_argument("--device", default=None, help="cpu or cuda (default: Warp's default device)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1, this machine only; 0.0.0.0: every interface)")
    p.add_argument("--port", type=int, default=8080, help="port of the page (default 8080)")
    p.add_argument("--samples", type=int, default=None, help="K, the number of samples (default: the task's)")
    p.add_argument("--seed", type=int, default=0, help="seed of the noise and of the randomization")
    p.add_argument("--traces", type=int, default=32, metavar="N", help="rollouts drawn per step (default 32)")
    p.add_argument("--out", default="out/gui", metavar="DIR", help="folder of saved tasks and recordings")
    p.add_argument("--start", action="store_true", help="start planning at once (default: paused)")
    return p


def _stop_at_the_next_step(app):
    """A SIGINT handler: the first Ctrl-C asks ``app`` to stop after its current step; a second interrupts at once."""

    def handler(signum, frame):
        if app.stop_requested:
            raise KeyboardInterrupt
        app.stop_requested = True

    return handler


def run(args) -> int:
    """Serve the page until Ctrl-C; 2 on a bad argument or a missing extra."""
    import warp as wp

    from wmppi.config import ConfigError
    from wmppi.viewers import ViewerExtraMissing, require

    wp.config.log_level = wp.LOG_WARNING
    try:
        require("wmppi gui", "viser")
    except ViewerExtraMissing as e:
        print(f"wmppi: {str(e).replace('viewer extra', 'gui extra').replace('wmppi[viewer]', 'wmppi[gui]')}",
              file=sys.stderr)
        return 2
    if not 1 <= args.port <= 65535:
        print(f"wmppi: --port: must be 1 to 65535, got {args.port}", file=sys.stderr)
        return 2
    if args.traces < 0:
        print(f"wmppi: --traces: must be >= 0, got {args.traces}", file=sys.stderr)
        return 2
    from wmppi.gui.server import GuiApp

    app = None
    try:
        app = GuiApp(args.task, device=args.device, host=args.host, port=args.port, samples=args.samples,
                     seed=args.seed, traces=args.traces, out=args.out)
        where = "this machine only (loopback); --host to listen elsewhere" if args.host in ("127.0.0.1", "localhost") \
            else f"{args.host}: reachable from other machines"
        print(f"wmppi gui: {app.doc.task.name} on {app.device.alias}; open {app.url} (listening on {where}); "
              "Ctrl-C stops", flush=True)
        app.running = bool(args.start)
        main = threading.current_thread() is threading.main_thread()  # only the main thread may set a handler
        previous = signal.signal(signal.SIGINT, _stop_at_the_next_step(app)) if main else None
        try:
            app.serve()
        finally:
            if main:
                signal.signal(signal.SIGINT, previous)
        print("\nwmppi gui: stopped", flush=True)
    except (ConfigError, ValueError, RuntimeError) as e:
        print(f"wmppi: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\nwmppi gui: stopped", flush=True)
    finally:
        if app is not None:
            try:
                app.close()
            except KeyboardInterrupt:
                pass
    return 0
