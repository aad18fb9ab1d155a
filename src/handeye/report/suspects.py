"""The views that disagree with the others: the section that names them and the limits the
residual plots draw, both from :func:`handeye.pipeline.checks.suspect_tests`, so that the views
named are exactly those plotted beyond a limit."""

from __future__ import annotations

import html

from handeye.pipeline.checks import SUSPECT_MIN_VIEWS, SuspectTest, suspect_tests
from handeye.report.names import view_anchor

__all__ = ["residual_tests", "suspect_names", "suspects_html"]


def residual_tests(result) -> list[SuspectTest]:
    """The suspect tests on the run's kept views, each with its limit (None: nothing flagged)."""
    with_px = bool(result.views) and result.views[0].chain_rmse_px is not None
    return suspect_tests(result.views, with_px)


def suspect_names(result) -> list[str]:
    """Names of the kept views the run flagged, in view order."""
    return [v.name for v in result.views if v.suspect]


def _limit_text(t: SuspectTest) -> str:
    """A test's limit in words: one value, or the range of the per-view limits."""
    assert t.limits is not None
    lo, hi = float(t.limits.min()), float(t.limits.max())
    if hi <= lo * (1 + 1e-9):
        return f"{lo:.3g} {t.unit}"
    return f"a per-view limit of {lo:.3g}-{hi:.3g} {t.unit}"


def suspects_html(result) -> str:
    """The section's body: a table of the flagged views and why, or why there are none."""
    esc = html.escape
    tests = residual_tests(result)
    limits = "; ".join(
        f"{esc(t.what)} above {_limit_text(t)} ({esc(t.rule)})"
        for t in tests
        if t.limits is not None
    )
    if len(result.views) < SUSPECT_MIN_VIEWS:
        return (
            f"<p>Not judged: {len(result.views)} kept views, fewer than the "
            f"{SUSPECT_MIN_VIEWS} the robust limits need.</p>"
        )
    if not limits:
        return "<p>Not judged: the views' residuals have no spread (exact data).</p>"
    head = (
        f"<p>A view is named when a residual is beyond its limit (the limit marks of the "
        f"per-view residuals): {limits}. Named views are kept in the calibration: check their "
        "robot pose and image, and remove them from the data set if they are bad.</p>"
    )
    flagged = [v for v in result.views if v.suspect]
    if not flagged:
        return head + "<p><b>None</b>: every view is within every limit.</p>"
    rows = "".join(
        f'<tr><td class=l><a href="#{view_anchor(v.name)}">{esc(v.name)}</a></td>'
        f"<td class=l>{esc(v.suspect or '')}</td></tr>"
        for v in flagged
    )
    return (
        head + f"<p><b>{len(flagged)} of {len(result.views)} views</b> disagree:</p>"
        "<table><tr><th class=l>view</th><th class=l>why</th></tr>" + rows + "</table>"
    )
