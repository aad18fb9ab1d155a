"""A self-contained HTML report of a calibration: figures as embedded PNG, no external files.

Figures (matplotlib, imported inside the functions that draw): per-view residual bars, the camera
and board frames in 3-D, the spread of the constant transform's per-view estimates, and the
refinement's convergence. Tables: every method's spread and held-out error, views left out and
why, the intrinsics used.
"""

from __future__ import annotations

import base64
import html
import io
from pathlib import Path
from typing import Any

import numpy as np

from handeye.calibration import constant_transform_estimates
from handeye.geometry.averaging import mean_transform
from handeye.geometry.se3 import invert
from handeye.geometry.so3 import rotvec_from_matrix

__all__ = ["figures", "render_html", "write_html"]


def _png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _figure(figsize: tuple[float, float]):
    """A matplotlib Figure outside pyplot: drawing a report neither needs nor switches the
    caller's backend, and the figure is freed with its last reference (no pyplot registry)."""
    from matplotlib.figure import Figure

    return Figure(figsize=figsize)


def fig_residuals(result) -> str:
    """Per-view residual bars of the chosen method (base64 PNG)."""
    v = result.views
    names = [x.name for x in v]
    idx = np.arange(len(v))
    has_px = v[0].pnp_rmse_px is not None
    rows = 2
    fig = _figure((9, 5.5))
    axes = fig.subplots(rows, 1, sharex=True)
    if has_px:
        series = [("PnP fit", "pnp_rmse_px"), ("through robot chain", "chain_rmse_px")]
        if v[0].heldout_px is not None:
            series.append(("held out", "heldout_px"))
        w = 0.8 / len(series)
        for k, (label, key) in enumerate(series):
            axes[0].bar(
                idx + (k - (len(series) - 1) / 2) * w, [getattr(x, key) for x in v], w, label=label
            )
        axes[0].set_ylabel("reprojection RMSE [px]")
        axes[0].legend(fontsize=8)
    else:
        axes[0].bar(idx, [x.spread_trans_mm for x in v], color="tab:blue")
        axes[0].set_ylabel("Y deviation [mm]")
    if has_px:
        axes[1].bar(idx - 0.2, [x.spread_trans_mm for x in v], 0.4, label="translation [mm]")
        ax2 = axes[1].twinx()
        ax2.bar(idx + 0.2, [x.spread_rot_deg for x in v], 0.4, color="tab:orange")
        ax2.set_ylabel("rotation [deg]", color="tab:orange")
        axes[1].set_ylabel("Y deviation [mm]")
    else:
        axes[1].bar(idx, [x.spread_rot_deg for x in v], color="tab:orange")
        axes[1].set_ylabel("Y deviation [deg]")
    axes[1].set_xticks(idx)
    axes[1].set_xticklabels(names, rotation=90, fontsize=7)
    axes[0].set_title(f"per-view residuals, {result.method}")
    return _png(fig)


def _frame(ax, T, scale, label=None, alpha=1.0):
    o = T[:3, 3]
    for k, c in enumerate(("r", "g", "b")):
        e = o + scale * T[:3, k]
        ax.plot([o[0], e[0]], [o[1], e[1]], [o[2], e[2]], c, alpha=alpha, lw=1.5)
    if label:
        ax.text(*o, label, fontsize=7)


def fig_frames_3d(result) -> str:
    """Robot base, camera and board frames in the base frame (base64 PNG)."""
    F, X, Y = result.T_base_flange, result.X, result.Y
    fig = _figure((7, 6))
    ax = fig.add_subplot(projection="3d")
    if result.setup == "eye_in_hand":
        cams = F @ X
        boards = np.array([Y])
    else:
        cams = np.array([X])
        boards = F @ Y
    pts = np.concatenate([cams[:, :3, 3], boards[:, :3, 3], np.zeros((1, 3))])
    scale = 0.08 * max(float(np.ptp(pts, axis=0).max()), 0.1)
    _frame(ax, np.eye(4), 2 * scale, "base")
    for i, T in enumerate(cams):
        _frame(ax, T, scale, "cam" if i == 0 else None, 0.8)
    for i, T in enumerate(boards):
        _frame(ax, T, scale, "board" if i == 0 else None, 0.8)
    ax.scatter(*F[:, :3, 3].T, s=6, c="k", label="flange")
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    c, r = (lo + hi) / 2, max(float((hi - lo).max()) / 2, 0.05)
    ax.set(xlim=(c[0] - r, c[0] + r), ylim=(c[1] - r, c[1] + r), zlim=(c[2] - r, c[2] + r))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(fontsize=8)
    ax.set_title("camera and board frames in the base (x red, y green, z blue)")
    return _png(fig)


def fig_spread(result) -> str:
    """Per-view estimates of the constant transform about their mean (base64 PNG)."""
    Yv = constant_transform_estimates(
        result.T_base_flange, result.T_cam_target, result.X, result.setup
    )
    M = mean_transform(Yv)
    D = invert(M) @ Yv  # deviations in the mean's frame
    t = 1e3 * D[:, :3, 3]
    r = np.degrees(rotvec_from_matrix(D[:, :3, :3]))
    fig = _figure((11, 3.6))
    axes = fig.subplots(1, 3)
    for ax, (a, b) in zip(axes[:2], ((0, 1), (0, 2)), strict=True):
        ax.scatter(t[:, a], t[:, b], s=14)
        ax.axhline(0, c="0.7", lw=0.8)
        ax.axvline(0, c="0.7", lw=0.8)
        ax.set_xlabel(f"{'xyz'[a]} [mm]")
        ax.set_ylabel(f"{'xyz'[b]} [mm]")
        ax.set_aspect("equal", adjustable="datalim")
    axes[2].bar(np.arange(len(r)), np.linalg.norm(r, axis=1))
    axes[2].set_xlabel("view")
    axes[2].set_ylabel("rotation deviation [deg]")
    y_name = result.frames[1]
    fig.suptitle(f"spread of {y_name} per view about its mean ({result.method})")
    return _png(fig)


def fig_convergence(result) -> str | None:
    """Best-so-far objective of every refiner against evaluations (base64 PNG), or None."""
    runs = [(n, m.info) for n, m in result.methods.items() if m.info.get("history") is not None]
    runs = [(n, i) for n, i in runs if len(i["history"])]
    if not runs:
        return None
    fig = _figure((5 * len(runs), 3.4))
    axes = fig.subplots(1, len(runs), squeeze=False)
    for ax, (n, info) in zip(axes[0], runs, strict=True):
        h = np.asarray(info["history"])
        ax.step(h[:, 0], h[:, 1], where="post")
        ax.set_xlabel("objective evaluations")
        ax.set_ylabel(info.get("objective", "objective"), fontsize=8)
        ax.set_title(n, fontsize=9)
        ax.grid(alpha=0.3)
    fig.suptitle("refinement convergence (all views)")
    return _png(fig)


def figures(result) -> dict[str, str | None]:
    """All report figures as base64 PNG strings, by name."""
    return {
        "residuals": fig_residuals(result),
        "frames": fig_frames_3d(result),
        "spread": fig_spread(result),
        "convergence": fig_convergence(result),
    }


def _fmt(v: Any, nd: int = 3) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return "n/a" if not np.isfinite(v) else f"{v:.{nd}f}"
    return html.escape(str(v))


_CSS = """
body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:14px}
td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}
th{background:#f2f2f2} td.l,th.l{text-align:left}
tr.chosen{background:#e8f4e8;font-weight:bold}
img{max-width:100%} code{background:#f4f4f4;padding:1px 4px}
.thumbs{display:flex;flex-wrap:wrap;gap:8px} figure.thumb{margin:0;width:320px;font-size:12px}
"""


_LEVEL_COLOUR = {"good": "#1a7f37", "usable": "#9a6700", "do not use": "#cf222e"}


def headline_html(result) -> str:
    """The report's headline: X as xyz (mm), roll-pitch-yaw (deg) and quaternion (w, x, y, z),
    each translation axis and rotation with its standard deviation and 95 % bound, and the
    verdict with its reason."""
    from handeye.geometry.so3 import quat_wxyz_from_matrix
    from handeye.io.ros import rpy_from_transform

    esc = html.escape
    X = result.X
    xyz = 1e3 * X[:3, 3]
    rpy = np.degrees(rpy_from_transform(X))
    q = quat_wxyz_from_matrix(X[:3, :3])
    u = result.uncertainty
    if u is not None:
        s_t, s_r = u.sigma_trans_mm, u.sigma_rot_deg
        xyz_txt = ", ".join(f"{v:.2f} &plusmn; {s:.2f}" for v, s in zip(xyz, s_t, strict=True))
        unc = (
            f"<p>1-sigma per axis: translation {xyz_txt} mm; rotation about the camera's x, y, "
            f"z &plusmn; {', '.join(f'{s:.3f}' for s in s_r)} deg. 95 % bounds: translation "
            f"within {u.trans_mm_95:.2f} mm, rotation within {u.rot_deg_95:.3f} deg "
            f"({esc(u.source)}{f', {u.n_samples} resamples' if u.n_samples else ''}).</p>"
        )
    else:
        unc = "<p>Uncertainty: not known (fewer than 4 views).</p>"
    v = result.verdict
    verdict = (
        ""
        if v is None
        else f'<p style="font-size:1.2em">Verdict: <b style="color:'
        f'{_LEVEL_COLOUR.get(v.level, "#222")}">{esc(v.level)}</b>: {esc(v.reason)}.</p>'
    )
    return (
        f"<p>xyz {', '.join(f'{c:.2f}' for c in xyz)} mm; rpy (fixed axes x, y, z) "
        f"{', '.join(f'{c:.3f}' for c in rpy)} deg; quaternion (w, x, y, z) "
        f"{', '.join(f'{c:.6f}' for c in q)}</p>" + unc + verdict
    )


def render_html(
    result, figs: dict[str, str | None] | None = None, views_html: str | None = None
) -> str:
    """The report as one HTML string (figures embedded); ``views_html`` is the per-view
    thumbnail section (default :func:`handeye.report.thumbnails.thumbnails_html` of the
    result's images)."""
    from handeye.report.thumbnails import thumbnails_html, view_thumbnails

    figs = figs if figs is not None else figures(result)
    if views_html is None:
        views_html = thumbnails_html(view_thumbnails(result))
    esc = html.escape
    x_name, y_name = result.frames
    ds = result.dataset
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
    skipped = "".join(
        f"<tr><td class=l>{esc(f)}</td><td class=l>{esc(r)}</td></tr>" for f, r in result.skipped
    )
    intr = result.intrinsics
    if intr is not None:
        K = intr.K
        intr_html = (
            f"<p>mode <b>{esc(intr.mode)}</b>: fx {K[0, 0]:.2f}, fy {K[1, 1]:.2f}, "
            f"cx {K[0, 2]:.2f}, cy {K[1, 2]:.2f} px; distortion "
            f"{esc(np.array2string(np.asarray(intr.dist), precision=4))}; reprojection RMSE "
            f"{intr.rmse_px:.3f} px over the kept views.</p>"
        )
    else:
        intr_html = "<p>Pose-only data set: no images, no intrinsics.</p>"
    X = result.X
    sections = [
        f"<h1>Hand-eye calibration: {esc(ds.name)}</h1>",
        f"<p>Source <code>{esc(str(ds.source))}</code>; setup <b>{esc(result.setup)}</b>; "
        f"{len(result.view_names)} views used, {len(result.skipped)} left out.</p>",
        f"<h2>Result: {esc(x_name)} ({esc(result.method)})</h2>",
        headline_html(result),
        f"<p>Why this method: {esc(result.reason)}.</p>",
        "<pre>" + esc(np.array2string(X, precision=6, suppress_small=True)) + "</pre>",
        "<h2>Methods</h2>",
        "<table><tr><th class=l>method</th><th>spread mm</th><th>spread deg</th>"
        "<th>held-out px</th><th>held-out mm</th><th>held-out deg</th></tr>"
        + "".join(rows)
        + "</table>",
        *(f"<p class=note>Note: {esc(n)}.</p>" for n in result.notes),
        f"<p>spread: RMS deviation of the per-view estimates of {esc(y_name)} about their mean. "
        "Held-out: each view predicted from its robot pose by a calibration on the other views "
        "(pixels: reprojection RMSE of the board's points; mm/deg: predicted against measured "
        "board pose).</p>",
        "<h2>Per-view residuals</h2>",
        f'<img alt="per-view residuals" src="data:image/png;base64,{figs["residuals"]}">',
        "<h2>Frames in 3-D</h2>",
        f'<img alt="frames" src="data:image/png;base64,{figs["frames"]}">',
        f"<h2>Spread of {esc(y_name)}</h2>",
        f'<img alt="spread" src="data:image/png;base64,{figs["spread"]}">',
    ]
    if figs.get("convergence"):
        sections += [
            "<h2>Optimiser convergence</h2>",
            f'<img alt="convergence" src="data:image/png;base64,{figs["convergence"]}">',
        ]
    sections.append("<h2>Views that disagree with the others</h2>")
    sections.append(
        "<p>Kept in the calibration; check their robot pose and image, and remove them from the "
        "data set if they are bad.</p><table><tr><th class=l>file</th><th class=l>why</th></tr>"
        + "".join(
            f"<tr><td class=l>{esc(f)}</td><td class=l>{esc(r)}</td></tr>"
            for f, r in result.suspects
        )
        + "</table>"
        if result.suspects
        else "<p>None: every view's residual is within the robust range of the others.</p>"
    )
    sections += ["<h2>Intrinsics</h2>", intr_html, "<h2>Views left out</h2>"]
    sections.append(
        "<table><tr><th class=l>file</th><th class=l>reason</th></tr>" + skipped + "</table>"
        if result.skipped
        else "<p>None.</p>"
    )
    sections += ["<h2>Every view: detected and reprojected corners</h2>", views_html]
    body = "\n".join(sections)
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>handeye report: {esc(ds.name)}</title><style>{_CSS}</style></head>"
        f"<body>\n{body}\n</body></html>\n"
    )


def write_html(result, path: str | Path) -> Path:
    """Write :func:`render_html` to ``path``; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(render_html(result), encoding="utf-8")
    return path
