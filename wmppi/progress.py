"""The command line's progress bar of an evaluation: episodes done / total and the running episode's state."""

from __future__ import annotations

import math
import shutil
import sys
import time
from typing import TextIO

from wmppi.evaluation import EpisodeRecord

__all__ = ["ProgressBar", "goal_error_text"]


def goal_error_text(success, distance: float, yaw_error: float) -> str:
    """What a task's success criterion (``success``, a :class:`~wmppi.task.SuccessConfig`) measures, for a progress
    line: the distance to the goal [m], and the yaw error [rad] only where the criterion has a yaw tolerance."""
    text = f"distance {distance:6.3f} m"
    if success.yaw_tolerance is not None:
        text += f"  yaw error {yaw_error:5.3f} rad"
    return text


class ProgressBar:
    """A plain-text progress bar: episodes done / total and the running episode's state (an
    :class:`~wmppi.evaluation.EvaluationProgress` for :func:`~wmppi.evaluation.evaluate`).

    On a TTY the line is redrawn in place with ``'\\r'`` (at most ``refresh`` times a second); otherwise one
    line is written per finished episode.

    Args:
        total: episodes in all.
        stream: where to write (default: ``sys.stderr``).
        width: characters of the bar.
        refresh: redraws per second on a TTY.
    """

    def __init__(self, total: int, stream: TextIO | None = None, *, width: int = 20, refresh: float = 10.0):
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.period = 1.0 / refresh
        try:
            self.tty = bool(self.stream.isatty())
        except (AttributeError, ValueError):
            self.tty = False
        self.done = 0
        self.label = ""
        self._last_draw = -math.inf
        self._last_len = 0
        self._successes = 0

    def _bar(self) -> str:
        filled = int(round(self.width * self.done / max(self.total, 1)))
        return f"[{'#' * filled}{'.' * (self.width - filled)}] {self.done}/{self.total}"

    def _draw(self, text: str) -> None:
        columns = shutil.get_terminal_size((120, 24)).columns
        text = text[:max(columns - 1, 20)]  # a wrapped line cannot be redrawn in place
        pad = max(self._last_len - len(text), 0)
        self.stream.write("\r" + text + " " * pad)
        self.stream.flush()
        self._last_len = len(text)

    def start(self, label: str) -> None:
        """A new episode begins; ``label`` names it (pose, run, seed)."""
        self.label = label
        if self.tty:
            self._draw(f"{self._bar()}  {label}  starting")
            self._last_draw = time.monotonic()

    def update(self, sim_time: float, distance: float, yaw_error: float, rate_hz: float = float("nan")) -> None:
        """The running episode's state (``run_episode``'s progress callback)."""
        if not self.tty:
            return
        now = time.monotonic()
        if now - self._last_draw < self.period:
            return
        self._last_draw = now
        self._draw(f"{self._bar()}  {self.label}  t={sim_time:6.2f} s  distance {distance:6.3f} m  "
                   f"yaw error {yaw_error:5.3f} rad  {rate_hz:6.1f} Hz")

    def finish(self, record: EpisodeRecord) -> None:
        """The running episode has ended with ``record``."""
        self.done += 1
        self._successes += bool(record.success)
        outcome = f"success in {record.time_to_goal:.2f} s" if record.success else \
            f"failure{' (forbidden contact)' if record.touched_forbidden else ''}"
        text = (f"{self._bar()}  {self.label}  {outcome}, distance {record.final_distance:.3f} m, "
                f"yaw error {record.final_yaw_error:.3f} rad, {record.plan_time_mean * 1e3:.1f} ms/step, "
                f"peak speed {record.peak_speed:.2f} m/s"
                f"  ({self._successes} successes so far)")
        if self.tty:
            self._draw(text)
            if self.done == self.total:
                self.stream.write("\n")
                self.stream.flush()
        else:
            self.stream.write(text + "\n")
            self.stream.flush()

    def close(self) -> None:
        """End the line if an interrupted bar left it open."""
        if self.tty and self.done != self.total and self._last_len:
            self.stream.write("\n")
            self.stream.flush()
            self._last_len = 0
