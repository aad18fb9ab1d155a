"""The report's figures, as SVG text (:mod:`.svg`).

Every figure names views by their view name, draws tick labels in plain notation (no offset such
as ``1e-15+3.678e-3``), and says what it shows: the per-view residuals with the limits beyond
which a view is named a suspect, the spread of the constant transform's per-view estimates, and
the convergence of the refiners that moved (a refiner whose objective did not change is said so
in words instead of drawn as a flat line).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from handeye.calibration import constant_transform_estimates
from handeye.geometry.averaging import mean_transform
from handeye.geometry.se3 import invert
from handeye.report.names import plot_label
from handeye.report.suspects import residual_tests
from handeye.report.svg import SMALL_CHAR_PX, Chart, Panel, padded

__all__ = [
    "MOVED_REL",
    "convergence_figure",
    "convergence_runs",
    "residuals_figure",
    "spread_figure",
]

#: A refiner "moved" when its best objective changed by more than this fraction of its start:
#: a smaller change does not show at the 3 to 4 significant digits the report prints its
#: figures with, and its plot would be a flat line labelled with 9-digit ticks.
MOVED_REL = 1e-4

_OK, _BAD, _LIMIT = "#1f77b4", "#d62728", "#d62728"  # matplotlib's tab:blue and tab:red
_PANEL_PX = 190  #: height of a residual panel, px
_LEFT, _RIGHT = 72, 216  #: residual figure's margins, px (the legends go right of the panels)
_TOP = 27  #: residual figure's top margin, px: room for the first panel's title
_GAP = 85  #: between two residual panels, px: the next one's title and the multiplier


def residuals_figure(result) -> str:
    """Per-view residuals the suspect tests judge, each with its limit (SVG text).

    One panel per test of :func:`handeye.report.suspects.residual_tests`: a bar per view (red:
    beyond the limit, i.e. named a suspect), the limit as a dashed line, or as a mark per view
    where each view has its own; the view names under the last panel.
    """
    tests = residual_tests(result)
    names = [plot_label(v.name) for v in result.views]
    n = len(names)
    below = 20 + SMALL_CHAR_PX * max((len(s) for s in names), default=0)
    width = min(1260, max(990, 22 * n + 360))
    step = _PANEL_PX + _GAP
    chart = Chart(width, _TOP + step * len(tests) - _GAP + below, "per-view residuals")
    for k, t in enumerate(tests):
        values = np.asarray(t.values, dtype=float)
        limit = 0.0 if t.limits is None else float(t.limits.max())
        top = max(float(values.max(initial=0.0)), limit)
        p = Panel(
            _LEFT, _TOP + step * k, width - _LEFT - _RIGHT, _PANEL_PX,
            padded(-0.35, n - 0.65), (min(0.0, float(values.min(initial=0.0))), top * 1.05 or 1.0),
        )  # fmt: skip
        with chart.group("panel"):
            chart.axes(p, ylabel=f"[{t.unit}]", grid="y", xticks=False)
            chart.bars(p, values, [_BAD if b else _OK for b in t.beyond()], 0.7)
            _limits(chart, p, t)
            chart.text(p.left, p.top - 6, t.what, cls="title", font_size="12")
    if tests:
        chart.categories(p, names)
    return chart.svg()


def _limits(chart: Chart, p: Panel, t) -> None:
    """Test ``t``'s limit on panel ``p``: one dashed line when every view has the same, else a
    mark per view; and its legend entry right of the panel."""
    if t.limits is None:
        return
    if np.ptp(t.limits) <= 1e-9 * t.limits.max():
        chart.hline(p, float(t.limits[0]), _LIMIT, "limit", dash=True)
        entry = (f"limit: {t.rule}", _LIMIT, "dashed")
    else:
        chart.marks(p, np.arange(len(t.limits)), t.limits, _LIMIT, "limit", "dash", 12.0)
        entry = ("this view's limit", _LIMIT, "dash")
    chart.legend(p.right + 10, p.top, [entry])


def spread_figure(result) -> str:
    """Each view's estimate of the constant transform about their mean, translation in the
    mean's frame, millimetres (SVG text); the views named as suspects in red, labelled."""
    Yv = constant_transform_estimates(
        result.T_base_flange, result.T_cam_target, result.X, result.setup
    )
    t = 1e3 * (invert(mean_transform(Yv)) @ Yv)[:, :3, 3]
    bad = np.array([v.suspect is not None for v in result.views], dtype=bool)
    names = [plot_label(v.name) for v in result.views]
    chart = Chart(990, 342, "spread")
    size = 245.0  # each panel's width, px; 270 px high, equal scales on both axes
    for k, (a, b) in enumerate(((0, 1), (0, 2), (1, 2))):
        xlim, ylim = _equal_scales(t[:, a], t[:, b], size, 270.0)
        p = Panel(63 + k * 1.35 * size, 18, size, 270, xlim, ylim)
        with chart.group("panel"):
            _spread_panel(chart, p, t[:, a], t[:, b], bad, names)
            chart.axes(p, f"{'xyz'[a]} [mm]", f"{'xyz'[b]} [mm]")
    return chart.svg()


def _spread_panel(chart: Chart, p: Panel, x, y, bad, names: list[str]) -> None:
    """The points ``(x, y)`` mm on panel ``p`` about the origin's lines; the suspects (``bad``)
    in red, each labelled by its name."""
    chart.hline(p, 0.0, "#b3b3b3", "zero")
    chart.vline(p, 0.0, "#b3b3b3", "zero")
    chart.marks(p, x[~bad], y[~bad], _OK, "views", size=5.0)
    chart.marks(p, x[bad], y[bad], _BAD, "suspects", size=6.0)
    for i in np.flatnonzero(bad):
        xp, yp = float(p.x(x[i])), float(p.y(y[i]))
        chart.text(xp + 4, yp - 4, names[i], cls="name", fill=_BAD, font_size="10")


def _equal_scales(x, y, width: float, height: float):
    """Limits showing every point and the origin with one millimetre the same length on both
    axes of a ``width`` x ``height`` px panel: the range needing more millimetres per pixel
    padded 5 %, the other widened about its centre to the same scale."""
    xlim = padded(min(0.0, float(np.min(x))), max(0.0, float(np.max(x))))
    ylim = padded(min(0.0, float(np.min(y))), max(0.0, float(np.max(y))))
    scale = max((xlim[1] - xlim[0]) / width, (ylim[1] - ylim[0]) / height)

    def widened(lim, px):
        mid, half = (lim[0] + lim[1]) / 2, scale * px / 2
        return mid - half, mid + half

    return widened(xlim, width), widened(ylim, height)


def convergence_runs(result) -> tuple[list[tuple[str, dict[str, Any]]], list[str]]:
    """The refiners whose best objective moved (``(name, info)``), and a sentence for each one
    that did not (its objective and evaluation count)."""
    moved, still = [], []
    for name, m in result.methods.items():
        h = m.info.get("history")
        if h is None or not len(h):
            continue
        h = np.asarray(h, dtype=float)
        f0, f1 = h[0, 1], h[-1, 1]
        if abs(f1 - f0) > MOVED_REL * max(abs(f0), np.finfo(float).tiny):
            moved.append((name, m.info))
        else:
            still.append(
                f"{name}: not drawn, its {m.info.get('objective', 'objective')} changed by less "
                f"than {100 * MOVED_REL:g} % (from {f0:.6g} to {f1:.6g}) over "
                f"{m.info.get('nfev', int(h[-1, 0]))} evaluations: the closed form it started "
                "from was already at this objective's minimum, to the report's precision"
            )
    return moved, still


def convergence_figure(result) -> str | None:
    """Best-so-far objective against evaluations of every refiner that moved (SVG text), or
    None when none did."""
    runs, _ = convergence_runs(result)
    if not runs:
        return None
    size = 250.0  # each panel's width, px
    chart = Chart(342 * len(runs) + 18, 290, "refinement convergence")
    for k, (name, info) in enumerate(runs):
        h = np.asarray(info["history"], dtype=float)
        p = Panel(92 + 342 * k, 30, size, 200, padded(h[:, 0].min(), h[:, 0].max()),
                  padded(h[:, 1].min(), h[:, 1].max()))  # fmt: skip
        with chart.group("panel"):
            chart.axes(p, "objective evaluations", info.get("objective", "objective"), "xy")
            chart.steps(p, h[:, 0], h[:, 1], _OK)
            chart.text(p.left + size / 2, p.top - 8, name, cls="title", text_anchor="middle",
                       font_size="12")  # fmt: skip
    return chart.svg()
