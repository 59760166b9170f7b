"""Says when Warp compiles kernels, and for how long, so that a first start is never a silent terminal.

Warp compiles a module the first time one of its kernels runs with a kernel cache that lacks it (tens of
seconds on a CPU, minutes on a fresh GPU machine), then reuses the cache. :class:`CompileNotice` watches the
cache folder from a background thread: when a new entry appears it prints that kernels are compiling; when
the watched block ends it prints how long the compile took and how many modules it wrote.
"""

from __future__ import annotations

import os
import re
import sys
import threading
import time
from typing import Self

__all__ = ["CompileNotice"]

_BUILDING = re.compile(r"_p\d+_t\d+$")  # Warp's build folder of a module, renamed when the build is done


def _entries(folder: str) -> set[str]:
    try:
        return set(os.listdir(folder))
    except OSError:
        return set()


class CompileNotice:
    """Context manager: a line when Warp starts compiling inside the block, and one with the duration after.

    Args:
        label: what is being built, e.g. ``"push_box on cpu"``.
        stream: where the lines go (default: standard output).
        poll: seconds between looks at the kernel cache folder.
        cache_dir: the kernel cache folder (default: Warp's ``config.kernel_cache_dir`` once Warp is initialised).
    """

    def __init__(self, label: str, *, stream=None, poll: float = 0.1, cache_dir: str | None = None):
        self.label = label
        self.stream = stream
        self.poll = poll
        self.cache_dir = cache_dir
        self.started_at: float | None = None
        self.seconds: float | None = None
        self.modules = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def _say(self, text: str) -> None:
        print(text, file=self.stream or sys.stdout, flush=True)

    def __enter__(self) -> Self:
        if self.cache_dir is None:
            import warp as wp

            wp.init()
            self.cache_dir = wp.config.kernel_cache_dir
        self._before = _entries(self.cache_dir)
        self._thread = threading.Thread(target=self._watch, name="wmppi-compile-notice", daemon=True)
        self._thread.start()
        return self

    def _watch(self) -> None:
        while not self._stop.wait(self.poll):
            if _entries(self.cache_dir) - self._before:
                self.started_at = time.perf_counter()
                self._say(f"compiling Warp kernels for {self.label} (first use with this kernel cache; "
                          f"later starts reuse {self.cache_dir})...")
                return

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()
        if self.started_at is None and _entries(self.cache_dir) - self._before:  # began after the last look
            self.started_at = time.perf_counter()
            self._say(f"compiling Warp kernels for {self.label}...")
        if self.started_at is not None:
            self.seconds = time.perf_counter() - self.started_at
            new = _entries(self.cache_dir) - self._before
            self.modules = sum(1 for name in new if name.startswith("wp_") and not _BUILDING.search(name))
            if exc[0] is None:
                self._say(f"compiled {self.modules} kernel module(s) in {self.seconds:.1f} s")
