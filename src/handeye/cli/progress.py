"""A minimal progress bar on stderr (no dependency): ``bar = ProgressBar("detect"); bar(i, n)``."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class ProgressBar:
    """Redraws ``label [#####.....] i/n  t s`` on one line of ``stream``; ends it at ``i == n``.

    On a stream that is not a terminal (a log file, CI) carriage returns would pile up into one
    long line, so there it writes a line at each quarter instead.

    Parameters
    ----------
    label : str
        Shown before the bar.
    width : int
        Characters of the bar.
    stream : file, optional
        Default ``sys.stderr``.
    """

    def __init__(self, label: str, width: int = 30, stream: TextIO | None = None) -> None:
        self.label = label
        self.width = width
        self.stream = stream if stream is not None else sys.stderr
        self.t0 = time.perf_counter()
        self.done = False
        self._last = -1
        isatty = getattr(self.stream, "isatty", None)
        self.tty = bool(isatty and isatty())

    def __call__(self, i: int, n: int) -> None:
        if self.done or n <= 0:
            return
        i = min(max(i, 0), n)
        if not self.tty:
            quarter = (4 * i) // n
            if quarter > self._last or i == n:
                self._last = quarter
                dt = time.perf_counter() - self.t0
                self.stream.write(f"{self.label:<9} {i}/{n} {dt:5.1f} s\n")
                self.stream.flush()
            self.done = i == n
            return
        filled = int(round(self.width * i / n))
        if filled == self._last and i != n:
            return  # redraw only when the bar moves
        self._last = filled
        bar = "#" * filled + "." * (self.width - filled)
        dt = time.perf_counter() - self.t0
        self.stream.write(f"\r{self.label:<9} [{bar}] {i}/{n} {dt:5.1f} s")
        if i == n:
            self.stream.write("\n")
            self.done = True
        self.stream.flush()
