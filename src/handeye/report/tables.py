"""The report's tables and statements of fact: methods, every view's residuals, views left out,
the intrinsics used, the run's notes. Views by their view name (:mod:`handeye.report.names`)."""

from __future__ import annotations

import html
import re
from typing import Any

import numpy as np

from handeye.report.names import skipped_views, view_anchor
from handeye.report.suspects import residual_tests

__all__ = [
    "DIST_NAMES",
    "distortion_text",
    "intrinsics_html",
    "methods_html",
    "notes_html",
    "per_view_html",
    "skipped_html",
]

#: OpenCV's distortion coefficients in order.
DIST_NAMES = ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6", "s1", "s2", "s3", "s4", "tx", "ty")


def _fmt(v: Any, nd: int = 3) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return "n/a" if not np.isfinite(v) else f"{v:.{nd}f}"
    return html.escape(str(v))


def methods_html(result) -> str:
    """Every method's closing spread and held-out errors; the chosen one highlighted."""
    esc = html.escape
    rows = []
    for n, m in result.methods.items():
        h = m.heldout
        cls = ' class="chosen"' if n == result.method else ""
        rows.append(
            f"<tr{cls}><td class=l>{esc(n)}</td><td>{_fmt(m.spread_mm, 2)}</td>"
            f"<td>{_fmt(m.spread_deg)}</td><td>{_fmt(m.heldout_px)}</td>"
            f"<td>{_fmt(h.trans_rms_mm if h else None, 2)}</td>"
            f"<td>{_fmt(h.rot_rms_deg if h else None)}</td></tr>"
        )
    y_name = esc(result.frames[1])
    k = max((m.heldout.k_folds or 0 for m in result.methods.values() if m.heldout), default=0)
    others = (
        "other views"
        if not k
        else f"views outside its block ({k}-fold on a set this large: view i in block i mod {k})"
    )
    return (
        "<table><tr><th class=l>method</th><th>spread mm</th><th>spread deg</th>"
        "<th>held-out px</th><th>held-out mm</th><th>held-out deg</th></tr>"
        + "".join(rows)
        + f"</table><p>Spread: RMS deviation of the per-view estimates of {y_name} about their "
        f"mean. Held-out: each view predicted from its robot pose by a calibration on the "
        f"{others} (pixels: reprojection RMSE of the board's points; mm / deg: predicted against "
        "measured board pose). n/a: not computed (no images, or --no-heldout).</p>"
    )


def per_view_html(result) -> str:
    """One row per kept view: its residuals, those beyond a suspect limit marked."""
    esc = html.escape
    beyond = {t.key: t.beyond() for t in residual_tests(result)}
    with_px = "chain_rmse_px" in beyond
    cols = [("spread_trans_mm", "deviation mm", 2), ("spread_rot_deg", "deviation deg", 3)]
    if with_px:
        cols = [("pnp_rmse_px", "PnP px", 2), ("chain_rmse_px", "chain px", 2)] + cols
    cols += [("heldout_px", "held-out px", 2)] if with_px else []
    cols += [("heldout_trans_mm", "held-out mm", 2), ("heldout_rot_deg", "held-out deg", 3)]
    head = "".join(f"<th>{h}</th>" for _, h, _ in cols)
    rows = []
    for k, v in enumerate(result.views):
        cells = "".join(
            f"<td{' class=bad' if key in beyond and beyond[key][k] else ''}>"
            f"{_fmt(getattr(v, key), nd)}</td>"
            for key, _, nd in cols
        )
        status = "disagrees" if v.suspect else "ok"
        name = f'<a href="#{view_anchor(v.name)}">{esc(v.name)}</a>'
        rows.append(f"<tr><td class=l>{name}</td>{cells}<td class=l>{status}</td></tr>")
    return (
        f"<table><tr><th class=l>view</th>{head}<th class=l>status</th></tr>"
        + "".join(rows)
        + "</table><p>PnP: the board pose fitted to this image alone; chain: the board's points "
        "predicted through the robot pose and the chosen calibration; deviation: this view's "
        "estimate of the constant transform against their mean. Marked: beyond the limit of "
        "the per-view residuals plot.</p>"
    )


def skipped_html(result) -> str:
    """The views left out and why."""
    esc = html.escape
    rows = "".join(
        f"<tr><td class=l>{esc(n)}</td><td class=l>{esc(r)}</td></tr>"
        for n, r in skipped_views(result)
    )
    if not rows:
        return "<p>None.</p>"
    return "<table><tr><th class=l>view</th><th class=l>reason</th></tr>" + rows + "</table>"


def distortion_text(dist) -> str:
    """``"k1 -0.1408, k2 0.2739, ..."``, or ``"zero"`` when every coefficient is 0."""
    d = np.asarray(dist, dtype=float).ravel()
    if not np.any(d):
        return "zero"
    return ", ".join(f"{n} {c:.4g}" for n, c in zip(DIST_NAMES, d, strict=False))


def intrinsics_html(result) -> str:
    """The intrinsics used and where they came from, the distortion stated as it was used."""
    intr = result.intrinsics
    if intr is None:
        return "<p>Pose-only data set: no images, no intrinsics.</p>"
    K, n = intr.K, len(result.views)
    cam = result.dataset.camera
    given = None if cam is None else distortion_text(cam["dist"])
    given_txt = "none given" if given == "zero" else given
    origin = {
        "given": f"given by the data set and used as they are (distortion {given_txt})",
        "refine": f"refined over the {n} kept views, starting from the data set's (distortion "
        f"{given_txt})",
        "estimate": f"estimated from the {n} kept views (the data set gives none)",
    }.get(intr.mode, html.escape(intr.mode))
    out = (
        f"<p>Intrinsics {origin}: fx {K[0, 0]:.2f}, fy {K[1, 1]:.2f}, cx {K[0, 2]:.2f}, "
        f"cy {K[1, 2]:.2f} px; distortion used: {distortion_text(intr.dist)}. PnP reprojection "
        f"RMSE {intr.rmse_px:.3f} px over the kept views.</p>"
    )
    if intr.choice:
        out += f"<p>How the camera model was chosen: {html.escape(intr.choice)}.</p>"
    if intr.changes:
        rows = "".join(
            f"<tr><td>{html.escape(name)}</td><td>{g:.6g}</td><td>{u:.6g}</td><td>{sd:.2g}</td>"
            f"<td>{(u - g) / sd if sd > 0 else float('nan'):+.1f}</td></tr>"
            for name, g, u, sd in intr.changes
        )
        out += (
            "<table><tr><th>parameter</th><th>given</th><th>used</th><th>sigma</th>"
            f"<th>change / sigma</th></tr>{rows}</table>"
        )
    return out


def _refined_from_zero(result) -> bool:
    """Whether the intrinsics were refined from a data set's all-zero distortion."""
    intr, cam = result.intrinsics, result.dataset.camera
    return (
        intr is not None and intr.mode == "refine" and cam is not None and not np.any(cam["dist"])
    )


def notes_html(result) -> str:
    """The data set reader's notes (what it skipped or assumed) and the run's own (soft
    warnings, what was not done), in two lists."""
    esc = html.escape
    reader = list(result.dataset.notes)
    as_noted = {f"data set: {n}" for n in reader}
    run = [n for n in result.notes if n not in as_noted]
    out = ""
    if reader:
        out += "<p>The data set's reader noted:</p><ul class=notes>"
        out += "".join(f"<li>{esc(n)}</li>" for n in reader) + "</ul>"
        if _refined_from_zero(result):
            out += (
                "<p>The data set gives no distortion (zeros): those were only the start, the "
                '<a href="#intrinsics">intrinsics</a> used were refined from them.</p>'
            )
    if run:
        out += "<p>The run noted:</p><ul class=notes>" + _note_items(run) + "</ul>"
    return f"<h2>Notes</h2>{out}" if out else ""


_NUMBER = re.compile(r"\d+(?:\.\d+)?(?:e[-+]?\d+)?x?")
#: The count :func:`handeye.pipeline.checks.warnings_as_notes` appends to a repeated warning.
_REPORTED = re.compile(r" \[reported \d+ times[^\]]*\]$")


def _note_items(notes: list[str]) -> str:
    """One list item per kind of note: notes that differ only in their numbers (one soft warning
    per method and held-out fold) shown once, the others folded under it with their count."""
    kinds: dict[str, list[str]] = {}
    for n in notes:
        kinds.setdefault(_NUMBER.sub("#", _REPORTED.sub("", n)), []).append(n)
    items = []
    for same in kinds.values():
        first, rest = html.escape(same[0]), same[1:]
        if rest:
            more = "".join(f"<li>{html.escape(n)}</li>" for n in rest)
            first += (
                f"<details><summary>{len(rest)} more like it, with other numbers</summary>"
                f"<ul>{more}</ul></details>"
            )
        items.append(f"<li>{first}</li>")
    return "".join(items)
