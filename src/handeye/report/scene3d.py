"""The report's interactive 3-D view: the robot base, the flange at every view, the camera and
the target, in the base frame, drawn in the browser by a small canvas viewer of our own
(``scene3d.js``, inlined: the report stays one file that works offline).

Why our own viewer: the libraries that draw a rotatable 3-D scene in a browser are either large
(three.js about 0.6 MB minified, plotly.js 4.6 MB: inlined into every report, more than the rest
of it) or draw no text without a plugin (Zdog), and the scene is a few hundred line segments: an
orthographic projection, depth-sorted, with drag to turn, wheel to zoom, and a view highlighted
on hover fit in about 220 lines of plain JavaScript with no third-party licence to carry.
"""

from __future__ import annotations

import html
from importlib.resources import files

import numpy as np

from handeye.report.names import script_json
from handeye.setup import Setup

__all__ = ["grid_step", "scene_data", "scene_html"]

#: Image-plane corners at depth 1 of a camera without known intrinsics (a 4:3 pyramid).
_DEFAULT_FRUSTUM = np.array(
    [[-0.4, -0.3, 1.0], [0.4, -0.3, 1.0], [0.4, 0.3, 1.0], [-0.4, 0.3, 1.0]]
)


def grid_step(extent_m: float) -> float:
    """The smallest round spacing (1, 2 or 5 times a power of ten, metres) that gives at most 10
    squares across ``extent_m`` (so 4 to 10 of them)."""
    raw = max(extent_m, 1e-3) / 10.0
    p = 10.0 ** np.floor(np.log10(raw))
    return float(min(m * p for m in (1.0, 2.0, 5.0, 10.0) if m * p >= raw))


def _flat(T) -> list[float]:
    """A pose (4, 4) as 12 numbers (the top three rows, row-major), rounded to 0.01 mm."""
    return [round(float(v), 5) for v in np.asarray(T)[:3].ravel()]


def _frustum(result, depth: float) -> list[list[float]]:
    """The image's corners on a plane ``depth`` metres in front of the camera."""
    intr = result.intrinsics
    if intr is None:
        c = _DEFAULT_FRUSTUM
    else:
        w, h = intr.image_size
        uv = np.array([[0, 0], [w, 0], [w, h], [0, h]], dtype=float)
        K = intr.K
        c = np.column_stack([(uv[:, 0] - K[0, 2]) / K[0, 0], (uv[:, 1] - K[1, 2]) / K[1, 1]])
        c = np.column_stack([c, np.ones(4)])
    return (depth * c).round(5).tolist()


def _board(result) -> list[list[float]] | None:
    """The board's outline (its points' bounding box) in the target frame, metres."""
    from handeye.pipeline.detection import target_from_dataset

    if result.dataset.target is None:
        return None
    P = target_from_dataset(result.dataset.target).object_points()
    lo, hi = P[:, :2].min(axis=0), P[:, :2].max(axis=0)
    return [[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]]


def _view_info(v) -> str:
    """A view's residuals in one line, for the viewer's tooltip."""
    px = "" if v.chain_rmse_px is None else f"chain {v.chain_rmse_px:.2f} px, "
    text = f"{px}deviation {v.spread_trans_mm:.2f} mm / {v.spread_rot_deg:.3f} deg"
    return text + ("; disagrees with the others" if v.suspect else "")


def scene_data(result) -> dict:
    """The scene as the viewer reads it: poses (top three rows, row-major, metres, in the
    base frame), the axis length, the camera pyramid, the board outline and the grid."""
    F, X, Y = result.T_base_flange, result.X, result.Y
    in_hand = Setup.parse(result.setup) is Setup.EYE_IN_HAND
    cams = F @ X if in_hand else np.repeat(X[None], len(F), axis=0)
    targets = np.repeat(Y[None], len(F), axis=0) if in_hand else F @ Y
    pts = np.concatenate([F[:, :3, 3], cams[:, :3, 3], targets[:, :3, 3], np.zeros((1, 3))])
    extent = float(np.ptp(pts, axis=0).max())
    axis = 0.06 * max(extent, 0.05)
    fixed_name, fixed_T = ("target", Y) if in_hand else ("camera", X)
    views = [
        {
            "name": v.name,
            "suspect": v.suspect is not None,
            "info": _view_info(v),
            "flange": _flat(F[k]),
            "cam": _flat(cams[k]) if in_hand else None,
            "target": None if in_hand else _flat(targets[k]),
        }
        for k, v in enumerate(result.views)
    ]
    lo, hi = pts[:, :2].min(axis=0), pts[:, :2].max(axis=0)
    step = grid_step(float((hi - lo).max()))
    return {
        "axis": round(axis, 5),
        "fixed": [
            {"name": "base", "T": _flat(np.eye(4))},
            {"name": fixed_name, "T": _flat(fixed_T), "cam": not in_hand},
        ],
        "views": views,
        "frustum": _frustum(result, 1.5 * axis),
        "board": _board(result),
        "grid": {
            "step": step,
            "lo": (np.floor(lo / step) * step).round(5).tolist(),
            "hi": (np.ceil(hi / step) * step).round(5).tolist(),
        },
    }


def _legend(data: dict, in_hand: bool) -> str:
    moving = (
        "camera at each view (a pyramid along its optical axis z)"
        if in_hand
        else ("board at each view (its outline)")
    )
    fixed = "the target (fixed)" if in_hand else "the camera (fixed; pyramid along its z)"
    return (
        "<p class=legend>Drag to turn, wheel to zoom, shift-drag to pan, double-click to reset; "
        "hover over a view (or pick it) to highlight it and read its residuals. Axes: "
        '<b style="color:#d62728">x</b> red, <b style="color:#2ca02c">y</b> green, '
        '<b style="color:#1f77b4">z</b> blue. Large axes: the robot base and ' + fixed + "; "
        f"small axes: the flange at each view; grey: the {moving}; dotted lines: the camera's "
        'line of sight to the board; <b style="color:#e8590c">orange</b>: views that disagree '
        f"with the others. Grid: {1e3 * data['grid']['step']:g} mm squares in the base's x-y "
        "plane (z = 0).</p>"
    )


def scene_html(result) -> str:
    """The section's HTML: the canvas, its controls and legend, the scene data and the viewer
    script, all inline."""
    data = scene_data(result)
    in_hand = Setup.parse(result.setup) is Setup.EYE_IN_HAND
    blob = script_json(data)
    script = files("handeye.report").joinpath("scene3d.js").read_text(encoding="utf-8")
    options = "".join(
        f'<option value="{k}">{html.escape(v["name"])}</option>'
        for k, v in enumerate(data["views"])
    )
    return (
        '<div id="scene3d" class="scene">'
        '<div class="scene-controls"><label>view <select name="view">'
        f'<option value="-1">none</option>{options}</select></label> '
        '<label><input type="checkbox" name="frames" checked> flange at each view</label> '
        '<label><input type="checkbox" name="rays" checked> lines of sight</label> '
        '<button type="button" name="reset">reset view</button></div>'
        '<canvas width="1000" height="560"></canvas><div class="scene-tip"></div>'
        "<noscript><p>The 3-D view needs JavaScript.</p></noscript></div>"
        + _legend(data, in_hand)
        + f'<script type="application/json" id="scene3d-data">{blob}</script>'
        + f"<script>\n{script}\n</script>"
    )
