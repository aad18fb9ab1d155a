"""A few chart elements written as SVG text, for the report's figures (:mod:`.plots`).

The report's three figures (bars with limit marks, scatter panels, step lines) need axes, ticks,
labels and a legend, not a plotting library: writing them as SVG takes milliseconds, where
importing and running matplotlib took most of the report's time (issue 23). The browser lays
the text out, so no font is measured here; margins are fixed, in pixels.

Every series carries its data in ``data-`` attributes (``data-value``, ``data-x``,
``data-y``), exactly as given (``repr`` of the float), so that tests read what a figure shows
without inverting its pixel mapping. Coordinates are pixels, y pointing down.
"""

from __future__ import annotations

import html
import math
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

__all__ = ["Chart", "Panel", "padded", "tick_labels", "ticks"]

FONT = 11  #: tick and legend text, px
SMALL = 10  #: view names under the bars, px
#: Pixels per character of :data:`SMALL` text, for the room the view names need below a panel.
SMALL_CHAR_PX = 6.0
#: Pixels per character of :data:`FONT` text (digits of a sans-serif face: about 0.6 em).
FONT_CHAR_PX = 6.6


def _esc(text: str) -> str:
    return html.escape(text, quote=True)


def _num(v: float) -> str:
    """A pixel coordinate: a tenth of a pixel is below what a screen shows."""
    return f"{v:.1f}".rstrip("0").rstrip(".")


def _data(values: Iterable[float]) -> str:
    """Data values for a ``data-`` attribute, each exactly (``repr``), space-separated."""
    return " ".join(repr(float(v)) for v in values)


def padded(lo: float, hi: float, margin: float = 0.05) -> tuple[float, float]:
    """``[lo, hi]`` widened by ``margin`` of its length each side (by 1 % of ``|lo|``, or 1,
    when the range is a point), so that no point sits on the frame."""
    span = hi - lo
    if span <= 0:
        span = abs(lo) * 0.02 or 2.0
        return lo - span / 2, hi + span / 2
    return lo - margin * span, hi + margin * span


def ticks(lo: float, hi: float, target: int = 5) -> np.ndarray:
    """About ``target`` round values within ``[lo, hi]``: steps of 1, 2, 2.5 or 5 times a
    power of ten."""
    raw = (hi - lo) / max(target, 1)
    mag = 10.0 ** math.floor(math.log10(raw))
    step = mag * next(m for m in (1.0, 2.0, 2.5, 5.0, 10.0) if m * mag >= raw)
    first = math.ceil(lo / step - 1e-9)
    values = step * np.arange(first, math.floor(hi / step + 1e-9) + 1)
    values[np.abs(values) < 1e-9 * step] = 0.0  # no "-0" from rounding at zero
    return values


def tick_labels(values: np.ndarray) -> tuple[list[str], str]:
    """Ticks in plain notation (no offset such as ``1e-15+3.678e-3``) with as many decimals
    as their step needs, and the axis' multiplier (``"1e-05"``; ``""`` for none), which only
    ticks whose largest magnitude is below 1e-4 or from 1e5 on get."""
    top = float(np.max(np.abs(values))) if len(values) else 0.0
    power = math.floor(math.log10(top)) if top > 0 and not 1e-4 <= top < 1e5 else 0
    scaled = values / 10.0**power
    step = float(np.min(np.diff(scaled))) if len(scaled) > 1 else 1.0
    decimals = max(0, -math.floor(math.log10(step) + 1e-9))
    # More where the step's digits do not suffice: 2.5 times a power of ten, or round ticks
    # far from zero under a multiplier (-1.206575e6 in steps of 25).
    while decimals < 17 and not np.allclose(
        np.round(scaled, decimals), scaled, rtol=0, atol=1e-6 * step
    ):
        decimals += 1
    return [f"{v:.{decimals}f}" for v in scaled], (f"1e{power:+03d}" if power else "")


@dataclass(frozen=True)
class Panel:
    """One set of axes: its box in the figure (pixels) and the data range it shows."""

    left: float
    top: float
    width: float
    height: float
    xlim: tuple[float, float]
    ylim: tuple[float, float]

    def x(self, v) -> np.ndarray:
        """Data x to pixels."""
        (a, b) = self.xlim
        return self.left + (np.asarray(v, dtype=float) - a) / (b - a) * self.width

    def y(self, v) -> np.ndarray:
        """Data y to pixels (up in data is down in pixels)."""
        (a, b) = self.ylim
        return self.top + (b - np.asarray(v, dtype=float)) / (b - a) * self.height

    @property
    def bottom(self) -> float:
        return self.top + self.height

    @property
    def right(self) -> float:
        return self.left + self.width


class Chart:
    """An SVG figure built element by element; :meth:`svg` gives its text.

    Parameters
    ----------
    width, height : float
        Its size, pixels (it scales down to the page's width: ``viewBox``).
    label : str
        What it shows, for screen readers (``aria-label``).
    """

    def __init__(self, width: float, height: float, label: str):
        self.width, self.height, self.label = width, height, label
        self._parts: list[str] = []

    def svg(self) -> str:
        """The figure as one ``<svg>`` element, for inline use in HTML (whose parser puts it
        in the SVG namespace: no ``xmlns``, so the page holds no address)."""
        w, h = _num(self.width), _num(self.height)
        return (
            f'<svg class="figure" role="img" width="{w}" '
            f'height="{h}" viewBox="0 0 {w} {h}" aria-label="{_esc(self.label)}" '
            f'font-family="sans-serif" font-size="{FONT}">' + "".join(self._parts) + "</svg>"
        )

    @contextmanager
    def group(self, cls: str) -> Iterator[None]:
        """The elements drawn inside the block in one ``<g class="cls">`` (a panel: what a
        reader, or a test, takes as one set of axes)."""
        self._parts.append(f'<g class="{cls}">')
        yield
        self._parts.append("</g>")

    def text(self, x: float, y: float, s: str, cls: str = "label", **attrs: str) -> None:
        """Text at ``(x, y)`` pixels; ``attrs`` are SVG attributes (``_`` written ``-``)."""
        extra = "".join(f' {k.replace("_", "-")}="{_esc(v)}"' for k, v in attrs.items())
        self._parts.append(
            f'<text class="{cls}" x="{_num(x)}" y="{_num(y)}"{extra}>{_esc(s)}</text>'
        )

    def axes(
        self, p: Panel, xlabel: str = "", ylabel: str = "", grid: str = "", xticks: bool = True
    ) -> None:
        """The frame, ticks and tick labels of panel ``p``; ``grid`` is ``"x"``, ``"y"`` or
        ``"xy"``: the axes whose ticks get a light line across the panel. ``xticks=False``
        leaves the x axis unlabelled (categories labelled by :meth:`categories`)."""
        chars = self._yticks(p, "y" in grid)
        if xticks:
            self._xticks(p, "x" in grid)
        r = f'x="{_num(p.left)}" y="{_num(p.top)}" width="{_num(p.width)}"'
        self._parts.append(f'<rect class="frame" {r} height="{_num(p.height)}" fill="none" '
                           'stroke="#000" stroke-width="0.8"/>')  # fmt: skip
        if xlabel:
            self.text(p.left + p.width / 2, p.bottom + 32, xlabel, text_anchor="middle")
        if ylabel:
            self._ylabel(p.left - 14 - FONT_CHAR_PX * chars, p.top + p.height / 2, ylabel)

    def _ylabel(self, x: float, y: float, label: str) -> None:
        """``label`` read upwards, its right edge at ``x``; one longer than about 30
        characters broken before its parenthesis, on two lines (else it outgrows a panel)."""
        lines = [label]
        if len(label) > 30 and " (" in label:
            head, tail = label.split(" (", 1)
            lines = [head, "(" + tail]
        spans = "".join(
            f'<tspan x="{_num(x)}" dy="{0 if k == 0 else FONT + 2}">{_esc(s)}</tspan>'
            for k, s in enumerate(lines)
        )
        shift = (FONT + 2) * (len(lines) - 1)  # the last line's baseline at x
        self._parts.append(
            f'<text class="label" x="{_num(x)}" y="{_num(y)}" text-anchor="middle" '
            f'transform="rotate(-90 {_num(x)} {_num(y)}) translate(0 {-shift})">{spans}</text>'
        )

    def _yticks(self, p: Panel, grid: bool) -> int:
        """The y ticks; returns the longest label's length, characters."""
        values = ticks(*p.ylim)
        labels, power = tick_labels(values)
        for v, s in zip(values, labels, strict=True):
            y = float(p.y(v))
            if grid:
                self._line(p.left, y, p.right, y, "#ddd")
            self._line(p.left - 4, y, p.left, y, "#000")
            self.text(p.left - 6, y + 4, s, cls="ytick", text_anchor="end")
        if power:
            self.text(p.left, p.top - 4, power, cls="multiplier")
        return max((len(s) for s in labels), default=0)

    def _xticks(self, p: Panel, grid: bool) -> None:
        """The x ticks, their labels under the panel and the multiplier (if any) below them."""
        values = ticks(*p.xlim)
        labels, power = tick_labels(values)
        for v, s in zip(values, labels, strict=True):
            x = float(p.x(v))
            if grid:
                self._line(x, p.top, x, p.bottom, "#ddd")
            self._line(x, p.bottom, x, p.bottom + 4, "#000")
            self.text(x, p.bottom + 15, s, cls="xtick", text_anchor="middle")
        if power:
            self.text(p.right, p.bottom + 28, power, cls="multiplier", text_anchor="end")

    def categories(self, p: Panel, names: Sequence[str]) -> None:
        """Names under panel ``p`` at x = 0, 1, ..., read upwards (rotated 90 degrees)."""
        for i, name in enumerate(names):
            x, y = float(p.x(i)), p.bottom + 6
            self._line(x, p.bottom, x, p.bottom + 4, "#000")
            self.text(x + SMALL / 3, y, name, cls="xtick", text_anchor="end", font_size=str(SMALL),
                      transform=f"rotate(-90 {_num(x)} {_num(y)})")  # fmt: skip

    def _line(
        self, x0: float, y0: float, x1: float, y1: float, colour: str, w: float = 0.8,
        dash: str = "", attrs: str = "",
    ) -> None:  # fmt: skip
        """A line in pixels, ``w`` px wide, dashed by ``dash`` (``stroke-dasharray``);
        ``attrs``: more attributes, as written."""
        extra = (f' stroke-dasharray="{dash}"' if dash else "") + (f" {attrs}" if attrs else "")
        self._parts.append(
            f'<line x1="{_num(x0)}" y1="{_num(y0)}" x2="{_num(x1)}" y2="{_num(y1)}" '
            f'stroke="{colour}" stroke-width="{w}"{extra}/>'
        )

    def hline(self, p: Panel, y: float, colour: str, cls: str, dash: bool = False) -> None:
        """A line across panel ``p`` at data ``y``, its value in ``data-value``."""
        yp = float(p.y(y))
        attrs = f'class="{cls}" data-value="{_data([y])}"'
        self._line(p.left, yp, p.right, yp, colour, 1, "5 3" if dash else "", attrs)

    def vline(self, p: Panel, x: float, colour: str, cls: str) -> None:
        """A line down panel ``p`` at data ``x``, its value in ``data-value``."""
        xp = float(p.x(x))
        attrs = f'class="{cls}" data-value="{_data([x])}"'
        self._line(xp, p.top, xp, p.bottom, colour, attrs=attrs)

    def bars(self, p: Panel, values: np.ndarray, colours: Sequence[str], width: float) -> None:
        """A bar from 0 to each value at x = 0, 1, ..., ``width`` in data units; one element
        per bar, its value in ``data-value``."""
        half = width / 2 * p.width / (p.xlim[1] - p.xlim[0])
        zero = float(p.y(0.0))
        for i, (v, c) in enumerate(zip(values, colours, strict=True)):
            top = float(p.y(v))
            y, h = min(top, zero), abs(zero - top)
            self._parts.append(
                f'<rect class="bar" data-value="{_data([v])}" x="{_num(float(p.x(i)) - half)}" '
                f'y="{_num(y)}" width="{_num(2 * half)}" height="{_num(h)}" fill="{c}"/>'
            )

    def marks(
        self, p: Panel, x, y, colour: str, cls: str, shape: str = "dot", size: float = 5.0
    ) -> None:
        """One element for a series of marks at data ``(x, y)``: ``"dot"`` (disc of diameter
        ``size`` px) or ``"dash"`` (horizontal stroke ``size`` px long); its data in ``data-x``
        and ``data-y``."""
        xs, ys = p.x(x), p.y(y)
        if shape == "dash":
            d = "".join(
                f"M{_num(a - size / 2)} {_num(b)}h{_num(size)}"
                for a, b in zip(xs, ys, strict=True)
            )
            pen = 'stroke-width="2" stroke-linecap="butt"'
        else:  # a zero-length segment with a round cap is a disc
            d = "".join(f"M{_num(a)} {_num(b)}h0" for a, b in zip(xs, ys, strict=True))
            pen = f'stroke-width="{_num(size)}" stroke-linecap="round"'
        self._parts.append(
            f'<path class="{cls}" data-x="{_data(np.ravel(x))}" data-y="{_data(np.ravel(y))}" '
            f'd="{d}" fill="none" stroke="{colour}" {pen}/>'
        )

    def steps(self, p: Panel, x: np.ndarray, y: np.ndarray, colour: str) -> None:
        """A line stepping after each point (y holds until the next x), with a dot per point."""
        xs, ys = p.x(x), p.y(y)
        d = f"M{_num(xs[0])} {_num(ys[0])}" + "".join(
            f"H{_num(a)}V{_num(b)}" for a, b in zip(xs[1:], ys[1:], strict=True)
        )
        self._parts.append(
            f'<path class="steps" d="{d}" fill="none" stroke="{colour}" stroke-width="1.5"/>'
        )
        self.marks(p, x, y, colour, "points", size=4.0)

    def legend(self, x: float, y: float, entries: Sequence[tuple[str, str, str]]) -> None:
        """Entries ``(label, colour, shape)`` from ``(x, y)`` pixels down, each a sample of
        its series (``"dash"``: a mark, ``"dashed"``: a dashed line) and its label."""
        for k, (label, colour, shape) in enumerate(entries):
            yk = y + 8 + 16 * k
            dashed = shape == "dashed"
            self._line(x, yk, x + 18, yk, colour, 1 if dashed else 2, "5 3" if dashed else "")
            self.text(x + 24, yk + 4, label, cls="legend")
