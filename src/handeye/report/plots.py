"""The report's figures (matplotlib, imported inside the functions that draw), as base64 PNG.

Every figure names views by their view name, draws tick labels in plain notation (no offset such
as ``1e-15+3.678e-3``), and says what it shows: the per-view residuals with the limits beyond
which a view is named a suspect, the spread of the constant transform's per-view estimates, and
the convergence of the refiners that moved (a refiner whose objective did not change is said so
in words instead of drawn as a flat line).
"""

from __future__ import annotations

import base64
import io
from contextlib import contextmanager
from typing import Any

import numpy as np

from handeye.calibration import constant_transform_estimates
from handeye.geometry.averaging import mean_transform
from handeye.geometry.se3 import invert
from handeye.report.names import plot_label
from handeye.report.suspects import residual_tests

__all__ = [
    "MOVED_REL",
    "convergence_figure",
    "convergence_runs",
    "fig_convergence",
    "fig_residuals",
    "fig_spread",
    "residuals_figure",
]

#: A refiner "moved" when its best objective changed by more than this fraction of its start:
#: a smaller change does not show at the 3 to 4 significant digits the report prints its
#: figures with, and its plot would be a flat line labelled with 9-digit ticks.
MOVED_REL = 1e-4

_OK, _BAD, _LIMIT = "tab:blue", "tab:red", "tab:red"


@contextmanager
def _plain_ticks():
    """Tick labels for every axis drawn inside without an offset (``1e-15+3.67e-3``); values
    below 1e-4 or from 1e5 on keep a power-of-ten multiplier."""
    import matplotlib

    with matplotlib.rc_context(
        {"axes.formatter.useoffset": False, "axes.formatter.limits": (-4, 5)}
    ):
        yield


def _figure(
    figsize: tuple[float, float],
    margins: tuple[float, float, float, float],
    space: tuple[float, float] = (0.2, 0.2),
):
    """A matplotlib Figure outside pyplot: drawing a report neither needs nor switches the
    caller's backend, and the figure is freed with its last reference (no pyplot registry).

    ``figsize`` (width, height) and ``margins`` (left, right, bottom, top) are in inches,
    ``space`` (wspace, hspace) in axes' widths and heights. Fixed margins, not a layout
    engine: constrained layout doubled each figure's drawing time, and the labels these
    figures hold are of known sizes.
    """
    from matplotlib.figure import Figure

    (w, h), (left, right, bottom, top) = figsize, margins
    fig = Figure(figsize=figsize)
    fig.subplots_adjust(
        left=left / w, right=1 - right / w, bottom=bottom / h, top=1 - top / h,
        wspace=space[0], hspace=space[1],
    )  # fmt: skip
    return fig


def _png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def fig_residuals(result) -> str:
    """:func:`residuals_figure` as base64 PNG."""
    return _png(residuals_figure(result))


def residuals_figure(result):
    """Per-view residuals the suspect tests judge, each with its limit (a matplotlib Figure).

    One panel per test of :func:`handeye.report.suspects.residual_tests`: bars per view (red:
    beyond the limit, i.e. named a suspect), the limit as a dashed line, or as a mark per view
    where each view has its own; the PnP fit's RMSE is marked on the reprojection panel for
    reference.
    """
    tests = residual_tests(result)
    names = [plot_label(v.name) for v in result.views]
    idx = np.arange(len(names))
    with _plain_ticks():
        # Room for the legends right of the panels and the view names under the last one
        # (fontsize 7: about 0.06 inch a character).
        below = 0.35 + 0.06 * max((len(n) for n in names), default=0)
        fig = _figure(
            (min(14.0, max(11.0, 0.25 * len(names) + 4)), 2.1 * len(tests) + 0.6 + below),
            (0.8, 2.4, below, 0.3),
            (0.2, 0.45),
        )
        axes = fig.subplots(len(tests), 1, sharex=True, squeeze=False)[:, 0]
        for ax, t in zip(axes, tests, strict=True):
            colours = [_BAD if b else _OK for b in t.beyond()]
            ax.bar(idx, t.values, 0.7, color=colours)
            if t.limits is not None and np.ptp(t.limits) <= 1e-9 * t.limits.max():
                ax.axhline(t.limits[0], color=_LIMIT, ls="--", lw=1, label=f"limit: {t.rule}")
            elif t.limits is not None:
                ax.plot(idx, t.limits, "_", color=_LIMIT, ms=12, mew=2, label="this view's limit")
            if t.key == "chain_rmse_px":
                pnp = [v.pnp_rmse_px for v in result.views]
                ax.plot(idx, pnp, "k_", ms=10, mew=2, label="PnP fit (reference)")
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
            ax.set_ylabel(f"[{t.unit}]")
            ax.set_title(t.what, fontsize=9, loc="left")
            ax.grid(axis="y", alpha=0.3)
        axes[-1].set_xticks(idx)
        axes[-1].set_xticklabels(names, rotation=90, fontsize=7, parse_math=False)
    return fig


def fig_spread(result) -> str:
    """Each view's estimate of the constant transform about their mean, translation in the
    mean's frame, millimetres (base64 PNG); the views named as suspects in red, labelled."""
    Yv = constant_transform_estimates(
        result.T_base_flange, result.T_cam_target, result.X, result.setup
    )
    t = 1e3 * (invert(mean_transform(Yv)) @ Yv)[:, :3, 3]
    bad = np.array([v.suspect is not None for v in result.views])
    names = [plot_label(v.name) for v in result.views]
    with _plain_ticks():
        fig = _figure((11, 3.8), (0.7, 0.2, 0.6, 0.2), (0.35, 0.2))
        for ax, (a, b) in zip(fig.subplots(1, 3), ((0, 1), (0, 2), (1, 2)), strict=True):
            ax.scatter(t[~bad, a], t[~bad, b], s=16, c=_OK)
            ax.scatter(t[bad, a], t[bad, b], s=22, c=_BAD)
            for k in np.flatnonzero(bad):
                ax.annotate(names[k], (t[k, a], t[k, b]), fontsize=7, color=_BAD, parse_math=False)
            ax.axhline(0, c="0.7", lw=0.8)
            ax.axvline(0, c="0.7", lw=0.8)
            ax.set_xlabel(f"{'xyz'[a]} [mm]")
            ax.set_ylabel(f"{'xyz'[b]} [mm]")
            ax.set_aspect("equal", adjustable="datalim")
        return _png(fig)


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


def fig_convergence(result) -> str | None:
    """:func:`convergence_figure` as base64 PNG, or None."""
    fig = convergence_figure(result)
    return None if fig is None else _png(fig)


def convergence_figure(result):
    """Best-so-far objective against evaluations of every refiner that moved (a matplotlib
    Figure), or None when none did."""
    runs, _ = convergence_runs(result)
    if not runs:
        return None
    with _plain_ticks():
        fig = _figure((3.8 * len(runs) + 0.6, 3.2), (0.8, 0.2, 0.6, 0.35), (0.5, 0.2))
        for ax, (n, info) in zip(fig.subplots(1, len(runs), squeeze=False)[0], runs, strict=True):
            h = np.asarray(info["history"], dtype=float)
            ax.step(h[:, 0], h[:, 1], where="post", marker=".")
            ax.set_xlabel("objective evaluations")
            ax.set_ylabel(info.get("objective", "objective"), fontsize=8)
            ax.set_title(n, fontsize=9)
            ax.grid(alpha=0.3)
    return fig
