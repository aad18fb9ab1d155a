"""Per-corner accuracy of the chessboard detector against OpenCV's, on rendered images.

Writes the tables of docs/detection.md (printed; ``--write`` replaces the generated block of the
page). Run from the repository root:

    .venv/bin/python benchmarks/bench_detection.py [--views 40] [--seed 0] [--renderers sim,ss]
        [--write]
    .venv/bin/python benchmarks/bench_detection.py --real --set NAME=GLOB:COLSxROWS [...]
        [--slips] [--render-views 10] [--write]

``--real`` runs benchmarks/detection_real.py: real image sets (no truth needed: the camera
model's residuals), slips of one row or column on them, and the truth at real scale.

Images are rendered with known corners by two independent renderers:

- ``sim``: the simulator's (:func:`handeye.simulation.render.render_target`: a texture warped by
  the exact plane homography with ``INTER_AREA``, lens distortion by a remap);
- ``ss``: a supersampled analytic drawing (``raycast.render_ss`` in benchmarks/raycast.py:
  every pixel the mean of 4 x 4 stratified jittered samples, each sample undistorted by
  ``cv2.undistortPoints``, taken back to the board plane by the inverse homography and coloured
  by the chessboard's own rule), so that no detector is tuned to one renderer's sampling. The
  jitter (fixed, seeded) keeps an edge that runs along the pixel rows from being drawn at a
  quantised position: a regular grid of n x n samples (and a texture point-sampled by a warp,
  as ``sim`` does) puts such an edge up to 1 / (2 n) px off, the same way along the whole edge.

Regimes (each a set of seeded views of a 7 x 10 inner-corner board, 25 mm squares, 800 x 600
camera, f = 800 px): ``clean`` (blur 0.6 px, noise 1 grey level), ``blur`` (2.0 px, 2),
``noise`` (0.8 px, 8), ``distortion`` (k1 = -0.35, k2 = 0.15), ``tilt`` (board 55-70 deg from
the optical axis), ``occlusion`` (a grey patch of one square over a random inner corner).

Detectors: ``ours`` (:func:`handeye.vision.detect`), ``SB`` (``findChessboardCornersSB`` with
``CALIB_CB_NORMALIZE_IMAGE | CALIB_CB_ACCURACY``, then ``CALIB_CB_EXHAUSTIVE`` added when that
fails), ``classic`` (``findChessboardCorners`` with adaptive threshold and normalisation, then
``cornerSubPix`` with OpenCV's tutorial window 11 x 11). Error of a corner: distance from the
true (distorted) projection, pixels; OpenCV's corners are matched to the nearest true corner
(their order is the detector's). A view counts as detected when the detector returns a board;
an occluded corner ours dropped is not counted in its errors, and the fraction of corners kept is
reported.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from handeye.geometry.se3 import invert
from handeye.simulation.render import render_target
from handeye.simulation.views import look_at
from handeye.vision import Chessboard, detect, project_points

sys.path.insert(0, str(Path(__file__).resolve().parent))
import raycast  # noqa: E402  (benchmarks/raycast.py, the renderer ``ss``)

ROOT = Path(__file__).resolve().parents[1]
BOARD = Chessboard(7, 10, 0.025)
SIZE = (800, 600)
K = np.array([[800.0, 0.0, 399.5], [0.0, 800.0, 299.5], [0.0, 0.0, 1.0]])
MILD = np.array([-0.08, 0.03, 0.0, 0.0, 0.0])
STRONG = np.array([-0.35, 0.15, 0.0, 0.0, 0.0])
#: name -> (blur px, noise grey levels, distortion, tilt range deg, occluded)
REGIMES = {
    "clean": (0.6, 1.0, MILD, (0, 40), False),
    "blur": (2.0, 2.0, MILD, (0, 40), False),
    "noise": (0.8, 8.0, MILD, (0, 40), False),
    "distortion": (0.8, 2.0, STRONG, (0, 40), False),
    "tilt": (0.8, 2.0, MILD, (55, 70), False),
    "occlusion": (0.8, 2.0, MILD, (0, 40), True),
}
DETECTORS = ("ours", "SB", "classic")
#: Samples per pixel of the ``ss`` renderer along x and y.
SS_SAMPLES = 4


def sample_pose(rng: np.random.Generator, tilt_deg: tuple[float, float]) -> np.ndarray:
    """T_cam_target of a board seen whole: centre near the image centre, tilted as asked."""
    centre = 0.5 * np.array([(BOARD.cols - 1) * BOARD.square_m, (BOARD.rows - 1) * BOARD.square_m])
    for _ in range(200):
        tilt = np.radians(rng.uniform(*tilt_deg))
        az = rng.uniform(0, 2 * np.pi)
        dist = rng.uniform(0.33, 0.5)
        aim = np.array([centre[0], centre[1], 0.0]) + np.r_[rng.normal(0, 0.01, 2), 0.0]
        p = aim + dist * np.array(
            [np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), -np.cos(tilt)]
        )
        up = np.array([np.cos(rng.uniform(0, 2 * np.pi)), np.sin(rng.uniform(0, 2 * np.pi)), 0.0])
        T_cam_target = invert(look_at(p, aim, up))
        uv = project_points(T_cam_target, outline(), K, None)
        if np.all((uv > 15) & (uv < np.array(SIZE) - 15)):
            return T_cam_target
    raise RuntimeError("no pose found with the board inside the image")


def outline() -> np.ndarray:
    """The board's outer corners (one square beyond the inner corners), target frame, metres."""
    s = BOARD.square_m
    x1, y1 = BOARD.cols * s, BOARD.rows * s
    return np.array([[-s, -s, 0], [x1, -s, 0], [x1, y1, 0], [-s, y1, 0]], dtype=float)


def render_ss(T_cam_target: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """Supersampled analytic rendering (the module docstring's ``ss``), float grey levels."""
    return raycast.render_ss(
        T_cam_target, K, SIZE, dist, BOARD.rows, BOARD.cols, BOARD.square_m, SS_SAMPLES
    )


def make_image(
    renderer: str, T: np.ndarray, regime: str, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """(image uint8, true corners (N, 2) px) of one view."""
    blur, noise, dist, _, occluded = REGIMES[regime]
    if renderer == "sim":
        img = render_target(BOARD, T, K, SIZE, 0.0, dist=dist).astype(np.float64)
    else:
        img = render_ss(T, dist)
    truth = project_points(T, BOARD.object_points(), K, dist)
    if occluded:
        k = rng.integers(0, len(truth))
        half = 0.5 * np.median(
            np.linalg.norm(np.diff(truth.reshape(BOARD.rows, BOARD.cols, 2), axis=1), axis=-1)
        )
        c = truth[k] + rng.uniform(-0.3, 0.3, 2) * half
        x0, y0 = np.floor(c - half).astype(int)
        x1, y1 = np.ceil(c + half).astype(int)
        img[max(y0, 0) : y1, max(x0, 0) : x1] = 128.0
    if blur > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur)
    img = img + rng.normal(0.0, noise, img.shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8), truth


def run_ours(img: np.ndarray, truth: np.ndarray) -> tuple[np.ndarray | None, int]:
    d = detect(img, BOARD)
    if not d.success:
        return None, 0
    return np.linalg.norm(d.uv - truth[d.ids], axis=1), len(d.ids)


def run_sb(img: np.ndarray, truth: np.ndarray) -> tuple[np.ndarray | None, int]:
    pattern = (BOARD.cols, BOARD.rows)
    base = cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_ACCURACY
    for flags in (base, base | cv2.CALIB_CB_EXHAUSTIVE):
        ok, c = cv2.findChessboardCornersSB(img, pattern, flags=flags)
        if ok:
            return nearest_error(c.reshape(-1, 2), truth), len(truth)
    return None, 0


def run_classic(img: np.ndarray, truth: np.ndarray) -> tuple[np.ndarray | None, int]:
    pattern = (BOARD.cols, BOARD.rows)
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    ok, c = cv2.findChessboardCorners(img, pattern, flags=flags)
    if not ok:
        return None, 0
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.001)
    c = cv2.cornerSubPix(img, c, (11, 11), (-1, -1), crit)
    return nearest_error(c.reshape(-1, 2), truth), len(truth)


def nearest_error(uv: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Distance of each corner to its nearest true corner, pixels."""
    return np.min(np.linalg.norm(uv[:, None] - truth[None], axis=-1), axis=1)


RUN = {"ours": run_ours, "SB": run_sb, "classic": run_classic}


def study(renderer: str, n_views: int, seed: int) -> dict[str, dict[str, dict[str, float]]]:
    """Per regime and detector: median and 99th percentile error, views detected, corners kept."""
    out: dict[str, dict[str, dict[str, float]]] = {}
    for r_i, regime in enumerate(REGIMES):
        rng = np.random.default_rng([seed, r_i])
        errs: dict[str, list[np.ndarray]] = {d: [] for d in DETECTORS}
        views = dict.fromkeys(DETECTORS, 0)
        corners = dict.fromkeys(DETECTORS, 0)
        for _ in range(n_views):
            T = sample_pose(rng, REGIMES[regime][3])
            img, truth = make_image(renderer, T, regime, rng)
            for d in DETECTORS:
                e, n = RUN[d](img, truth)
                if e is not None:
                    errs[d].append(e)
                    views[d] += 1
                    corners[d] += n
        out[regime] = {}
        for d in DETECTORS:
            allerr = np.concatenate(errs[d]) if errs[d] else np.array([np.nan])
            out[regime][d] = {
                "median": float(np.median(allerr)),
                "p99": float(np.percentile(allerr, 99)),
                "views": views[d],
                "kept": corners[d] / max(1, views[d] * BOARD.n_points),
            }
    return out


def verdict(r: dict) -> str:
    """Whether ours is at least as accurate as the better OpenCV detector at the median and the
    99th percentile (at the printed precision), and finds no fewer views; by how much not."""

    def one(key: str) -> str:
        best = float(np.nanmin([r["SB"][key], r["classic"][key]]))
        gap = round(r["ours"][key], 3) - round(best, 3)
        return "yes" if gap <= 0 else f"no (+{gap:.3f})"

    views = r["ours"]["views"] >= max(r["SB"]["views"], r["classic"]["views"])
    return f"{one('median')} / {one('p99')} / {'yes' if views else 'no'}"


def table(renderer: str, res: dict, n_views: int) -> str:
    lines = [
        f"Renderer `{renderer}`, {n_views} views per regime. Corner error in pixels "
        "(median / 99th percentile); views detected; for ours, the fraction of corners kept.",
        "",
        "| regime | ours median | SB median | classic median | ours p99 | SB p99 | classic p99 "
        "| views ours / SB / classic | ours corners kept | target met: median / p99 / views |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for regime, r in res.items():
        lines.append(
            f"| {regime} | {r['ours']['median']:.3f} | {r['SB']['median']:.3f} | "
            f"{r['classic']['median']:.3f} | {r['ours']['p99']:.3f} | {r['SB']['p99']:.3f} | "
            f"{r['classic']['p99']:.3f} | {r['ours']['views']} / {r['SB']['views']} / "
            f"{r['classic']['views']} | {100 * r['ours']['kept']:.1f}% | {verdict(r)} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if "--real" in argv:  # real image sets, slips, truth at real scale: detection_real.py
        import detection_real

        return detection_real.main([a for a in argv if a != "--real"])
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--views", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--renderers", default="sim,ss")
    ap.add_argument("--write", action="store_true", help="update docs/detection.md")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    blocks = []
    for renderer in args.renderers.split(","):
        res = study(renderer, args.views, args.seed)
        blocks.append(table(renderer, res, args.views))
        print(blocks[-1], "\n", flush=True)
    footer = (
        f"Generated by `benchmarks/bench_detection.py --views {args.views} --seed {args.seed} "
        f"--renderers {args.renderers}` ({time.strftime('%Y-%m-%d')}, {platform.machine()} "
        f"{platform.system()}, {os.cpu_count()} shared cores, Python "
        f"{platform.python_version()}, OpenCV {cv2.__version__}, numpy {np.__version__}, "
        f"{time.perf_counter() - t0:.0f} s)."
    )
    print(footer)
    if args.write:
        page = ROOT / "docs" / "detection.md"
        text = page.read_text()
        start, end = "<!-- bench_detection:start -->", "<!-- bench_detection:end -->"
        a, b = text.index(start) + len(start), text.index(end)
        page.write_text(text[:a] + "\n" + "\n\n".join(blocks) + "\n\n" + footer + "\n" + text[b:])
    return 0


if __name__ == "__main__":
    sys.exit(main())
