"""Pictures of each calibration target with its frame, behind docs/formats.md's target section.

For each target type a small board is drawn as it is printed (the library's own textures,
:func:`handeye.simulation.render.target_texture`, and OpenCV's ``CharucoBoard.generateImage``),
seen from the front, and marked with what a description names: the origin, the x axis (red,
along a row: ``cols`` / ``squares_x``) and the y axis (green, down the rows: ``rows`` /
``squares_y``), point 0 and point 1 of ``target.object_points()``. The axes are drawn from the
target's own model points, so a picture that disagreed with the code would show it.

- docs/figures/target_chessboard.png
- docs/figures/target_charuco.png
- docs/figures/target_circle_grid.png (symmetric, with the larger origin dot)
- docs/figures/target_circle_grid_asymmetric.png
- docs/figures/target_aruco.png (OpenCV's GridBoard)
- docs/figures/target_aprilgrid.png (Kalibr's AprilGrid)

Run from the repository root:  .venv/bin/python benchmarks/target_figures.py
Each PNG is reduced to a 64-colour palette to stay small (< 60 kB).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from handeye.simulation.render import target_texture
from handeye.vision.targets import ArucoGrid, Charuco, Chessboard, CircleGrid, target_from_dict

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures"
#: Texture pixels per metre of the pictures (20 mm squares: 50 px).
PX_PER_M = 2500.0
#: Extra white space around the board for the labels, pixels.
PAD = 70
RED, GREEN, BLUE, BLACK = (40, 40, 220), (40, 160, 40), (200, 90, 30), (0, 0, 0)


def board_image(target) -> tuple[np.ndarray, float]:
    """The printed board (grey, uint8) and the target origin's texture position's offset:
    target point (x, y) metres is at pixel ``((x + margin) * PX_PER_M - 0.5, ...)``."""
    if isinstance(target, Charuco):
        margin = 0.5 * target.square_m
        M = round(margin * PX_PER_M)
        w = round(target.squares_x * target.square_m * PX_PER_M) + 2 * M
        h = round(target.squares_y * target.square_m * PX_PER_M) + 2 * M
        return target.cv_board().generateImage((w, h), marginSize=M), M / PX_PER_M
    img, margin = target_texture(target, PX_PER_M)
    return img, margin


def _px(xy, margin: float) -> tuple[int, int]:
    """Integer pixel (with 4 bits of subpixel shift) of target point xy, metres."""
    u, v = ((np.asarray(xy[:2]) + margin) * PX_PER_M - 0.5 + PAD) * 16
    return int(round(u)), int(round(v))


def _label(img, text: str, at: tuple[float, float], colour, scale: float = 0.55) -> None:
    """``text`` with its baseline's left end at ``at`` (pixels), on a white box."""
    (w, h), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    x, y = int(at[0]), int(at[1])
    cv2.rectangle(img, (x - 2, y - h - 3), (x + w + 2, y + base), (255, 255, 255), -1)
    cv2.putText(img, text, (x, y), cv2.FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv2.LINE_AA)


def draw(target, title: str, x_name: str, y_name: str, out: Path) -> Path:
    """One annotated picture of ``target`` at ``out`` (see the module docstring)."""
    grey, margin = board_image(target)
    img = cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)
    h, w = img.shape[:2]
    cv2.rectangle(img, (0, 0), (w - 1, h - 1), (180, 180, 180), 1)  # the sheet's edge
    img = cv2.copyMakeBorder(img, PAD, PAD, PAD, PAD, cv2.BORDER_CONSTANT, value=(255, 255, 255))
    P = target.object_points()
    o = np.zeros(2)
    arrow = 0.4 * min(w, h) / PX_PER_M
    for k in (0, 1):
        u, v = np.array(_px(P[k], margin)) / 16
        cv2.circle(img, _px(P[k], margin), 4 * 16, BLUE, -1, cv2.LINE_AA, 4)
        _label(img, f"point {k}", (u + 6, v + 20), BLUE, 0.45)
    for axis, colour, name in ((0, RED, x_name), (1, GREEN, y_name)):
        tip = o.copy()
        tip[axis] = arrow
        cv2.arrowedLine(img, _px(o, margin), _px(tip, margin), colour, 3, cv2.LINE_AA, 4, 0.1)
        u, v = np.array(_px(tip, margin)) / 16
        _label(img, name, (u - 40, v - 12) if axis == 0 else (u + 10, v), colour)
    cv2.circle(img, _px(o, margin), 8 * 16, BLUE, 2, cv2.LINE_AA, 4)
    u, v = np.array(_px(o, margin)) / 16
    _label(img, "origin", (u - 62, v - 10), BLUE, 0.5)
    _label(img, title, (10, 24), BLACK, 0.6)
    _label(img, "seen from the printed side; z points into the board", (10, img.shape[0] - 14),
           BLACK, 0.5)  # fmt: skip
    return _save(img, out)


def _save(img: np.ndarray, out: Path) -> Path:
    """Write ``img`` (BGR) as a 64-colour palette PNG."""
    from PIL import Image

    out.parent.mkdir(parents=True, exist_ok=True)
    rgb = Image.fromarray(cv2.cvtColor(img, cv2.COLOR_BGR2RGB))
    rgb.quantize(64, method=Image.Quantize.MEDIANCUT).save(out, optimize=True)
    return out


FIGURES_SPEC = (
    (
        Chessboard(rows=4, cols=6, square_m=0.02),
        "chessboard rows: 4, cols: 6 (inner corners)",
        "x: cols",
        "y: rows",
        "target_chessboard.png",
    ),
    (
        Charuco(squares_x=5, squares_y=4, square_m=0.02, marker_m=0.014, dictionary="DICT_4X4_50"),
        "charuco squares_x: 5, squares_y: 4 (legacy: false)",
        "x: squares_x",
        "y: squares_y",
        "target_charuco.png",
    ),
    (
        CircleGrid(rows=4, cols=5, pitch_m=0.02, origin_marker=True),
        "circle_grid rows: 4, cols: 5, origin_marker: true",
        "x: cols",
        "y: rows",
        "target_circle_grid.png",
    ),
    (
        CircleGrid(rows=5, cols=3, pitch_m=0.015, asymmetric=True),
        "circle_grid rows: 5, cols: 3, asymmetric: true",
        "x: cols",
        "y: rows",
        "target_circle_grid_asymmetric.png",
    ),
    (
        ArucoGrid(rows=3, cols=4, marker_m=0.032, gap_m=0.0064, dictionary="DICT_4X4_50"),
        "aruco rows: 3, cols: 4 (markers)",
        "x: cols",
        "y: rows",
        "target_aruco.png",
    ),
    (
        target_from_dict(
            {"type": "aprilgrid", "rows": 3, "cols": 4, "tag_m": 0.032, "spacing": 0.2}
        ),
        "aprilgrid rows: 3, cols: 4 (Kalibr's tagRows, tagCols)",
        "x: cols",
        "y: rows",
        "target_aprilgrid.png",
    ),
)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=FIGURES, help="folder of the PNGs")
    args = parser.parse_args(argv)
    for target, title, x_name, y_name, name in FIGURES_SPEC:
        path = draw(target, title, x_name, y_name, args.out / name)
        print(f"{path} ({path.stat().st_size // 1024} kB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
