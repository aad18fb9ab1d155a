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


class _Clock:
    """A clock the test moves by hand."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_a_slow_step_keeps_the_clock_and_the_estimate_moving():
    """A bar that does not move is redrawn with the elapsed time and the time left, so a slow
    stage never looks hung; the estimate is the time per step times the steps to go."""
    out, clock = _Tty(), _Clock()
    bar = ProgressBar("held-out", width=10, stream=out, clock=clock)
    bar(0, 1000)
    clock.t = 4.0
    bar(1, 1000)  # the bar does not move, but 4 s passed
    assert out.getvalue().count("\r") == 2
    assert "1/1000   4.0 s, ~3996 s left" in out.getvalue()
    bar(2, 1000)  # no time passed, the bar did not move: no redraw
    assert out.getvalue().count("\r") == 2


def test_a_log_gets_a_line_every_few_seconds_between_quarters():
    """In a log a long quarter still shows progress: a line every LOG_TICK_S."""
    out, clock = io.StringIO(), _Clock()
    bar = ProgressBar("detect", stream=out, clock=clock)
    bar(0, 100)
    for i in range(1, 10):
        clock.t = 2.5 * i
        bar(i, 100)
    lines = out.getvalue().splitlines()
    assert len(lines) == 10 and lines[-1].startswith("detect    9/100  22.5 s, ~228 s left")
