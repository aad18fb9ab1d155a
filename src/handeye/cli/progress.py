"""A minimal progress bar on stderr (no dependency): ``bar = ProgressBar("detect"); bar(i, n)``."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO

#: Seconds between redraws on a terminal when the bar does not move (the clock and the estimate
#: of the time left keep moving), and between lines in a log when no quarter is passed.
TERMINAL_TICK_S = 0.5
LOG_TICK_S = 2.0


class ProgressBar:
    """Redraws ``label [#####.....] i/n  t s, ~r s left`` on one line of ``stream``; ends it
    at ``i == n``.

    It redraws when the bar moves, and at least every :data:`TERMINAL_TICK_S` of calls while it
    does not, so that a slow step never looks hung. The time left is the elapsed time per step
    times the steps to go (shown once a step is done). On a stream that is not a terminal (a log
    file, CI) carriage returns would pile up into one long line, so there it writes a line at each
    quarter, and between quarters every :data:`LOG_TICK_S`.

    Parameters
    ----------
    label : str
        Shown before the bar.
    width : int
        Characters of the bar.
    stream : file, optional
        Default ``sys.stderr``.
    clock : callable, optional
        Seconds, monotonic (default ``time.perf_counter``; a test's own clock).
    """

    def __init__(
        self,
        label: str,
        width: int = 30,
        stream: TextIO | None = None,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        self.label = label
        self.width = width
        self.stream = stream if stream is not None else sys.stderr
        self.clock = clock
        self.t0 = clock()
        self._drawn = self.t0
        self.done = False
        self._last = -1
        isatty = getattr(self.stream, "isatty", None)
        self.tty = bool(isatty and isatty())

    def _times(self, i: int, n: int, now: float) -> str:
        dt = now - self.t0
        if 0 < i < n:
            return f"{dt:5.1f} s, ~{dt * (n - i) / i:.0f} s left"
        return f"{dt:5.1f} s"

    def __call__(self, i: int, n: int) -> None:
        if self.done or n <= 0:
            return
        i = min(max(i, 0), n)
        now = self.clock()
        if not self.tty:
            quarter = (4 * i) // n
            if quarter > self._last or i == n or now - self._drawn >= LOG_TICK_S:
                self._last, self._drawn = quarter, now
                self.stream.write(f"{self.label:<9} {i}/{n} {self._times(i, n, now)}\n")
                self.stream.flush()
            self.done = i == n
            return
        filled = int(round(self.width * i / n))
        if filled == self._last and i != n and now - self._drawn < TERMINAL_TICK_S:
            return  # redraw when the bar moves, or the clock has moved on
        self._last, self._drawn = filled, now
        bar = "#" * filled + "." * (self.width - filled)
        # Padded: a shorter line must cover the end of the longer one before it.
        self.stream.write(f"\r{self.label:<9} [{bar}] {i}/{n} {self._times(i, n, now):<24}")
        if i == n:
            self.stream.write("\n")
            self.done = True
        self.stream.flush()


def make_progress(quiet: bool):
    """A ``progress(step, i, n)`` callback drawing one bar per step on stderr (or None)."""
    if quiet:
        return None
    bars: dict[str, ProgressBar] = {}

    def progress(step: str, i: int, n: int) -> None:
        if step not in bars:
            bars[step] = ProgressBar(step)
        bars[step](i, n)

    return progress
