"""The stderr progress bar: redraws on a terminal, a line per quarter elsewhere."""

from __future__ import annotations

import io

from handeye.cli.progress import ProgressBar


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_terminal_redraws_one_line():
    """On a terminal the bar redraws with carriage returns and ends with one newline."""
    out = _Tty()
    bar = ProgressBar("detect", width=10, stream=out)
    for i in range(101):
        bar(i, 100)
    text = out.getvalue()
    assert text.count("\n") == 1 and text.endswith("\n")
    # One redraw per step of the bar (11 fill levels, rounding reaches 10 before the end) plus
    # the final one at 100/100: a dozen, not a hundred.
    assert text.count("\r") == 12
    assert "[##########] 100/100" in text


def test_log_stream_gets_a_line_per_quarter():
    """Elsewhere (a log) it writes a line at 0, 25, 50, 75 and 100 percent, no carriage return."""
    out = io.StringIO()
    bar = ProgressBar("held-out", stream=out)
    for i in range(1001):
        bar(i, 1000)
    lines = out.getvalue().splitlines()
    assert [ln.split()[1] for ln in lines] == [
        "0/1000",
        "250/1000",
        "500/1000",
        "750/1000",
        "1000/1000",
    ]
    assert "\r" not in out.getvalue()
    bar(1000, 1000)  # finished bars stay quiet
    assert len(out.getvalue().splitlines()) == 5
