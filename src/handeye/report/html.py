"""A calibration's report as one self-contained HTML file: figures as inline SVG, thumbnails as
embedded JPEG, the 3-D view's script and data inline, no external file and no network fetch.

The sections, in the order a user reads them: the verdict and X (:mod:`.headline`), the notes,
the views that disagree (:mod:`.suspects`) beside the per-view residuals with their limits
(:mod:`.plots`), the frames in 3-D (:mod:`.scene3d`), the spread, the methods, the refiners'
convergence, the intrinsics, the views left out (:mod:`.tables`) and every view's thumbnail
(:mod:`.thumbnails`). Every view is named by its view name throughout (:mod:`.names`).
"""

from __future__ import annotations

import html
from pathlib import Path

from handeye.report.headline import headline_html
from handeye.report.plots import (
    convergence_figure,
    convergence_runs,
    residuals_figure,
    spread_figure,
)
from handeye.report.scene3d import scene_html
from handeye.report.suspects import suspects_html
from handeye.report.tables import (
    intrinsics_html,
    methods_html,
    notes_html,
    per_view_html,
    skipped_html,
)

__all__ = ["figures", "headline_html", "render_html", "write_html"]

_CSS = """
body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:14px}
td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}
th{background:#f2f2f2} td.l,th.l{text-align:left} td.bad{background:#fde2d6;font-weight:bold}
tr.chosen{background:#e8f4e8;font-weight:bold}
img,svg.figure{max-width:100%;height:auto} code{background:#f4f4f4;padding:1px 4px}
.verdict{font-size:1.15em;padding:.6em 1em;border-left:8px solid #888;background:#f6f6f6}
.verdict .level{font-weight:bold;text-transform:uppercase;margin-right:.4em}
.verdict.good{border-color:#1a7f37}.verdict.good .level{color:#1a7f37}
.verdict.usable{border-color:#9a6700}.verdict.usable .level{color:#9a6700}
.verdict.bad{border-color:#cf222e}.verdict.bad .level{color:#cf222e}
table.x td{font-variant-numeric:tabular-nums;min-width:7em}
.scene{position:relative;border:1px solid #ccc}
.scene canvas{display:block;width:100%;height:560px;cursor:grab;touch-action:none}
.scene-controls{padding:4px 8px;font-size:13px;background:#f6f6f6;border-bottom:1px solid #ccc}
.scene-tip{display:none;position:absolute;background:#fff;border:1px solid #999;padding:3px 6px;
 font-size:12px;max-width:250px;pointer-events:none}
.legend,.small{font-size:13px;color:#444}
.thumbs{display:flex;flex-wrap:wrap;gap:8px} figure.thumb{margin:0;width:320px;font-size:12px}
"""


def figures(result) -> dict[str, str | None]:
    """All report figures as SVG text, by name (None: not drawn)."""
    return {
        "residuals": residuals_figure(result),
        "spread": spread_figure(result),
        "convergence": convergence_figure(result),
    }


def _convergence(result, svg: str | None) -> list[str]:
    """The convergence section: the refiners that moved drawn, the others said in words."""
    _, still = convergence_runs(result)
    if svg is None and not still:
        return []
    out = ["<h2>Refinement convergence</h2>"]
    if svg is not None:
        out.append(
            "<p>Each refiner's objective against its evaluations, on all views: the best so "
            "far for least squares and the searches; for ml, the whitened residual RMS after "
            "each re-estimate of the noise scales, which settles near 1 rather than falling."
            "</p>"
        )
        out.append(svg)
    out += [f"<p>{html.escape(s)}.</p>" for s in still]
    return out


def _written(written: list[tuple[str, str]] | None, published: str | None) -> list[str]:
    """The files written beside the report and how to load each, and the published link."""
    if not written:
        return []
    esc = html.escape
    rows = "".join(
        f"<tr><td class=l><code>{esc(name)}</code></td><td class=l>{esc(how)}</td></tr>"
        for name, how in written
    )
    link = f"<p>The ROS files publish <b>{esc(published)}</b>.</p>" if published else ""
    return [
        '<h2 id="files">Files written, and how to load them</h2>',
        link,
        f"<table><tr><th class=l>file</th><th class=l>how to load it</th></tr>{rows}</table>",
    ]


def _sections(
    result,
    figs: dict[str, str | None],
    views_html: str,
    written: list[tuple[str, str]] | None = None,
    published: str | None = None,
) -> list[str]:
    esc = html.escape
    ds, (_, y_name) = result.dataset, result.frames
    return [
        f"<h1>Hand-eye calibration: {esc(ds.name)}</h1>",
        f"<p class=small>Source <code>{esc(str(ds.source))}</code>; setup "
        f"<b>{esc(result.setup)}</b>; {len(result.view_names)} views used, "
        f"{len(result.skipped)} left out.</p>",
        headline_html(result),
        *_written(written, published),
        notes_html(result),
        '<h2 id="suspects">Views that disagree with the others</h2>',
        suspects_html(result),
        "<h2>Per-view residuals</h2>",
        figs["residuals"] or "",
        per_view_html(result),
        "<h2>Frames in 3-D (base frame)</h2>",
        scene_html(result),
        f"<h2>Spread of {esc(y_name)}</h2>",
        f"<p>Each view's estimate of {esc(y_name)} about their mean: translation in the mean's "
        "frame, millimetres; the views that disagree in red, by name.</p>",
        figs["spread"] or "",
        "<h2>Methods</h2>",
        methods_html(result),
        *_convergence(result, figs.get("convergence")),
        '<h2 id="intrinsics">Intrinsics</h2>',
        intrinsics_html(result),
        "<h2>Views left out</h2>",
        skipped_html(result),
        "<h2>Every view: detected and reprojected corners</h2>",
        views_html,
    ]


def render_html(
    result,
    figs: dict[str, str | None] | None = None,
    views_html: str | None = None,
    written: list[tuple[str, str]] | None = None,
    published: str | None = None,
) -> str:
    """The report as one HTML string (figures, script and data embedded); ``views_html`` is
    the per-view thumbnail section (default :func:`handeye.report.thumbnails.thumbnails_html`
    of the result's images); ``written`` the files written beside it as ``(name, how to load
    it)`` and ``published`` the link the ROS files publish (``"tool0 -> camera_link"``)."""
    from handeye.report.thumbnails import thumbnails_html, view_thumbnails

    figs = figs if figs is not None else figures(result)
    if views_html is None:
        views_html = thumbnails_html(view_thumbnails(result))
    body = "\n".join(s for s in _sections(result, figs, views_html, written, published) if s)
    name = html.escape(result.dataset.name)
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>handeye report: {name}</title><style>{_CSS}</style></head>"
        f"<body>\n{body}\n</body></html>\n"
    )


def write_html(
    result,
    path: str | Path,
    written: list[tuple[str, str]] | None = None,
    published: str | None = None,
) -> Path:
    """Write :func:`render_html` to ``path`` (``written``, ``published``: as there); returns
    the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(render_html(result, written=written, published=published), encoding="utf-8")
    return path
