"""Corner detection on real images and at real scale: ours against OpenCV's detectors.

Used by ``benchmarks/bench_detection.py --real`` (the tables of docs/detection.md); run alone:

    .venv/bin/python benchmarks/detection_real.py [--set NAME=GLOB:COLSxROWS ...]
        [--render-views 12] [--slips]
    .venv/bin/python benchmarks/detection_real.py --time METHOD --set NAME=GLOB:COLSxROWS

Three measurements:

1. **Real images, no truth needed** (:func:`real_rows`): for each image set, every detector's
   corners on the views every detector found, then ``cv2.calibrateCamera`` (OpenCV's default
   five-coefficient model) on each detector's corners: its RMS, and the median over views of
   ``cv2.solvePnP``'s reprojection RMS with that detector's own intrinsics. A detector that
   localises corners better leaves less residual. Chessboard detectors: ``ours``
   (:func:`handeye.vision.detect`), ``SB`` (``findChessboardCornersSB`` with
   ``CALIB_CB_NORMALIZE_IMAGE``, ``CALIB_CB_EXHAUSTIVE`` added when that fails), ``SB+ACC`` (the
   same with ``CALIB_CB_ACCURACY``), ``classic`` (``findChessboardCorners`` + ``cornerSubPix``
   11 x 11, OpenCV's tutorial). The shared circle-grid and ChArUco sets compare ours with
   OpenCV's own detector (benchmarks/detection_shared.py).
2. **Slips on real images** (:func:`slip_rows`): SB's corners of every real chessboard image with
   one corner moved by one row or column (onto its neighbour inside the grid; outward, onto the
   next corner beyond, at the border), given to the per-corner check: how often the slipped
   corner is kept where it slipped (farther than a quarter square from the check's result on
   the unslipped corners: must be never), fitted back (within 0.5 px of that result), or
   dropped.
3. **Truth at real scale** (:func:`render_rows`): the independent ray-casting renderer
   (benchmarks/raycast.py) at 1920 x 1200, f = 1700 px, k1 = -0.12, an 11 x 8 board of 30 mm
   squares 0.45-0.75 m away (squares of 65-110 px), blur 0.8-1.8 px, 35% vignetting, a random
   illumination gradient across the board, read noise 2 grey levels and shot noise, JPEG at
   quality 90: per-corner error against the true projection, median and 99th percentile.
"""

from __future__ import annotations

import argparse
import glob
import platform
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from handeye.geometry.se3 import invert
from handeye.simulation.views import look_at
from handeye.vision import Chessboard, detect
from handeye.vision.chessboard import _check_corners

sys.path.insert(0, str(Path(__file__).resolve().parent))
import raycast  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

CHESS_METHODS = ("ours", "SB", "SB+ACC", "classic")
_SUBPIX = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.001)


def parse_set(text: str) -> tuple[str, list[str], Chessboard]:
    """``NAME=GLOB:COLSxROWS`` (inner corners, OpenCV's patternSize order) -> (name, files,
    board); the square size does not matter to the residuals (1 unit)."""
    name, rest = text.split("=", 1)
    pattern, size = rest.rsplit(":", 1)
    cols, rows = (int(v) for v in size.lower().split("x"))
    files = sorted(glob.glob(pattern))
    if not files:
        raise SystemExit(f"--set {name}: no file matches {pattern}")
    return name, files, Chessboard(rows, cols, 1.0)


def chessboard_corners(method: str, gray: np.ndarray, board: Chessboard):
    """(object points (M, 3), image points (M, 2)) of one detector, or None. OpenCV's corners are
    labelled in their own raw order (any labelling of the grid is a rigid motion of the board
    frame, which the residuals do not see)."""
    if method == "ours":
        d = detect(gray, board)
        return (d.object_points, d.uv) if d.success else None
    pattern = (board.cols, board.rows)
    objp = np.zeros((board.n_points, 3))
    objp[:, :2] = np.mgrid[0 : board.cols, 0 : board.rows].T.reshape(-1, 2)
    if method == "classic":
        flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
        ok, c = cv2.findChessboardCorners(gray, pattern, flags=flags)
        if not ok:
            return None
        c = cv2.cornerSubPix(gray, c, (5, 5), (-1, -1), _SUBPIX)
        return objp, c.reshape(-1, 2).astype(float)
    base = cv2.CALIB_CB_NORMALIZE_IMAGE | (cv2.CALIB_CB_ACCURACY if method == "SB+ACC" else 0)
    for flags in (base, base | cv2.CALIB_CB_EXHAUSTIVE):
        ok, c = cv2.findChessboardCornersSB(gray, pattern, flags=flags)
        if ok:
            return objp, c.reshape(-1, 2).astype(float)
    return None


def residuals(found: list, size: tuple[int, int]) -> tuple[float, float]:
    """(calibrateCamera RMS, median over views of the PnP RMS with those intrinsics), px."""
    obj = [np.asarray(o, np.float32) for o, _ in found]
    img = [np.asarray(u, np.float32) for _, u in found]
    rms, K, dist, _, _ = cv2.calibrateCamera(obj, img, size, None, None)
    pnp = []
    for o, u in zip(obj, img, strict=True):
        _, r, t = cv2.solvePnP(o, u, K, dist)
        pr = cv2.projectPoints(o, r, t, K, dist)[0].reshape(-1, 2)
        pnp.append(float(np.sqrt(np.mean(np.sum((pr - u) ** 2, axis=1)))))
    return float(rms), float(np.median(pnp))


def real_rows(name: str, files: list[str], board: Chessboard) -> list[str]:
    """Table rows of measurement 1 for one chessboard image set."""
    per: dict[str, list] = {m: [] for m in CHESS_METHODS}
    size = (0, 0)
    for f in files:
        gray = cv2.imread(f, cv2.IMREAD_GRAYSCALE)
        size = (gray.shape[1], gray.shape[0])
        got = {m: chessboard_corners(m, gray, board) for m in CHESS_METHODS}
        if all(g is not None for g in got.values()):
            for m, g in got.items():
                per[m].append(g)
    n = len(per["ours"])
    if n < 3:
        return [f"| {name} | {len(files)} | {n} (too few found by all) | | | | |"]
    res = {m: residuals(per[m], size) for m in CHESS_METHODS}
    ref = res["SB+ACC"]
    met = (
        "yes"
        if all(round(x, 4) <= round(y, 4) for x, y in zip(res["ours"], ref, strict=True))
        else "no"
    )
    cells = " | ".join(f"{res[m][0]:.4f} / {res[m][1]:.4f}" for m in CHESS_METHODS)
    return [f"| {name} | {size[0]}x{size[1]} | {n} of {len(files)} | {cells} | {met} |"]


def shared_rows() -> list[str]:
    """Measurement 1 on the shared image sets (circle grid, ChArUco): ours against OpenCV's own
    detector (benchmarks/detection_shared.py), rows of the real-image table (SB columns empty)."""
    from detection_shared import DATA, SETS, opencv_detect

    from handeye.io import load_dataset
    from handeye.pipeline.detection import target_from_dataset

    out = []
    for name in SETS:
        ds = load_dataset(DATA / name)
        target = target_from_dataset(ds.target)
        ours, theirs, size = [], [], (0, 0)
        for f in ds.image_paths:
            gray = cv2.imread(str(f), cv2.IMREAD_GRAYSCALE)
            size = (gray.shape[1], gray.shape[0])
            d, o = detect(gray, target), opencv_detect(gray, target)
            if d.success and o is not None and len(d.ids) >= 6:
                ours.append((d.object_points, d.uv))
                theirs.append(o)
        a, b = residuals(ours, size), residuals(theirs, size)
        met = "yes" if all(round(x, 4) <= round(y, 4) for x, y in zip(a, b, strict=True)) else "no"
        out.append(
            f"| {name} (shared; OpenCV's own detector in the SB+ACC column) | {size[0]}x{size[1]} "
            f"| {len(ours)} of {len(ds.image_paths)} | {a[0]:.4f} / {a[1]:.4f} | | "
            f"{b[0]:.4f} / {b[1]:.4f} | | {met} |"
        )
    return out


def slip_rows(name: str, files: list[str], board: Chessboard, seed: int = 0) -> list[str]:
    """Table row of measurement 2 for one image set: four slips per image."""
    rng = np.random.default_rng(seed)
    kept_wrong = fitted = dropped = total = 0
    rows, cols = board.rows, board.cols
    for f in files:
        gray = cv2.imread(f, cv2.IMREAD_GRAYSCALE)
        got = chessboard_corners("SB", gray, board)
        if got is None:
            continue
        grid = got[1].reshape(rows, cols, 2)
        ref = _check_corners(gray, grid, "sb").uv.reshape(rows, cols, 2)  # the unslipped result
        side = np.median(np.linalg.norm(np.diff(grid, axis=1), axis=-1))
        for r, c, dr, dc in _slip_cases(rng, rows, cols):
            step = grid[r, c] - grid[r - dr, c - dc]  # one grid step, outward from the grid
            slipped = grid.copy()
            slipped[r, c] = (
                grid[r, c] + step
                if _on_border(r, c, dr, dc, rows, cols)
                else (grid[r + dr, c + dc])
            )
            res = _check_corners(gray, slipped, "sb")
            k = r * cols + c
            total += 1
            off = np.linalg.norm(res.uv[k] - ref[r, c])
            if not res.valid[k]:
                dropped += 1
            elif off <= 0.5:
                fitted += 1
            elif off > 0.25 * side:
                kept_wrong += 1
    return [f"| {name} | {total} | {kept_wrong} | {fitted} | {dropped} |"]


def _on_border(r, c, dr, dc, rows, cols) -> bool:
    return not (0 <= r + dr < rows and 0 <= c + dc < cols)


def _slip_cases(rng, rows, cols):
    """Two slips inside the grid (onto a neighbour) and two at the border (outward)."""
    out = []
    for _ in range(2):
        r, c = int(rng.integers(1, rows - 1)), int(rng.integers(1, cols - 1))
        dr, dc = [(1, 0), (-1, 0), (0, 1), (0, -1)][int(rng.integers(4))]
        out.append((r, c, dr, dc))
    for _ in range(2):
        side = int(rng.integers(4))
        if side < 2:
            r, c = (0 if side == 0 else rows - 1), int(rng.integers(0, cols))
            out.append((r, c, -1 if side == 0 else 1, 0))
        else:
            r, c = int(rng.integers(0, rows)), (0 if side == 2 else cols - 1)
            out.append((r, c, 0, -1 if side == 2 else 1))
    return out


# --- measurement 3: truth at real scale -------------------------------------------------------

W, H = 1920, 1200
K_REAL = np.array([[1700.0, 0.0, 959.5], [0.0, 1700.0, 599.5], [0.0, 0.0, 1.0]])
DIST_REAL = np.array([-0.12, 0.08, 0.0, 0.0, 0.0])
BOARD_REAL = Chessboard(8, 11, 0.03)


def _real_pose(rng, camera, pattern) -> np.ndarray:
    s = BOARD_REAL.square_m
    centre = np.array([(BOARD_REAL.cols - 1) * s / 2, (BOARD_REAL.rows - 1) * s / 2, 0.0])
    while True:
        tilt, az = np.radians(rng.uniform(0, 45)), rng.uniform(0, 2 * np.pi)
        d = rng.uniform(0.45, 0.75)
        p = centre + d * np.array(
            [np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), -np.cos(tilt)]
        )
        a = rng.uniform(0, 2 * np.pi)
        aim = centre + np.r_[rng.normal(0, 0.03, 2), 0.0]
        T = invert(look_at(p, aim, np.array([np.cos(a), np.sin(a), 0.0])))
        uv = raycast.true_corners(T, camera, pattern)
        if np.all((uv > 80) & (uv < np.array([W, H]) - 80)):
            return T


def render_rows(n_views: int, seed: int) -> list[str]:
    """Table row of measurement 3: per-corner error of each detector against the truth."""
    rng = np.random.default_rng(seed)
    camera = raycast.Camera.make(K_REAL, DIST_REAL, (W, H))
    pattern = raycast.ChessboardPattern(BOARD_REAL.rows, BOARD_REAL.cols, BOARD_REAL.square_m)
    errs: dict[str, list[np.ndarray]] = {m: [] for m in CHESS_METHODS}
    found = dict.fromkeys(CHESS_METHODS, 0)
    for _ in range(n_views):
        T = _real_pose(rng, camera, pattern)
        img = raycast.render(
            T,
            camera,
            pattern,
            rng,
            blur_px=rng.uniform(0.8, 1.8),
            sensor=raycast.Sensor(vignetting=0.35, read_noise_dn=2.0),
            light_gradient=(rng.normal(0, 1.5), rng.normal(0, 1.5)),
        )
        img = cv2.imdecode(cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, 90])[1], 0)
        truth = raycast.true_corners(T, camera, pattern)
        for m in CHESS_METHODS:
            got = chessboard_corners(m, img, BOARD_REAL)
            if got is not None:
                found[m] += 1
                d = np.linalg.norm(got[1][:, None] - truth[None], axis=-1).min(axis=1)
                errs[m].append(d)
    cells = []
    for m in CHESS_METHODS:
        e = np.concatenate(errs[m]) if errs[m] else np.array([np.nan])
        cells.append(f"{np.median(e):.3f} / {np.percentile(e, 99):.3f} ({found[m]})")
    return [f"| {W}x{H}, {n_views} views | " + " | ".join(cells) + " |"]


def time_loop(method: str, files: list[str], board: Chessboard) -> None:
    """Decode and detect every file with one detector (for whole-process timing, A against B)."""
    for f in files:
        chessboard_corners(method, cv2.imread(f, cv2.IMREAD_GRAYSCALE), board)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", action="append", default=[], help="NAME=GLOB:COLSxROWS")
    ap.add_argument("--render-views", type=int, default=0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--slips", action="store_true")
    ap.add_argument("--time", choices=CHESS_METHODS + ("none",))
    ap.add_argument("--write", action="store_true", help="update docs/detection.md")
    ap.add_argument("--shared", action="store_true", help="also the shared image sets")
    ap.add_argument("--repeat", type=int, default=1, help="--time: passes over the images")
    args = ap.parse_args(argv)
    sets = [parse_set(s) for s in args.set]
    if args.time:
        t0 = time.process_time()
        for _, files, board in sets:
            for _ in range(args.repeat if args.time != "none" else 0):
                time_loop(args.time, files, board)
        print(f"{args.time}: {time.process_time() - t0:.3f} s CPU")
        return 0
    t0 = time.perf_counter()
    real, slips = [], []
    for name, files, board in sets:
        real += real_rows(name, files, board)
        slips += slip_rows(name, files, board) if args.slips else []
        print(real[-1], *slips[-1:], sep="\n", flush=True)
    if args.shared:
        real += shared_rows()
    rendered = render_rows(args.render_views, args.seed) if args.render_views else []
    block = _tables(real, slips, rendered)
    footer = (
        f"Generated by `benchmarks/bench_detection.py --real` ({time.strftime('%Y-%m-%d')}, "
        f"{platform.machine()} {platform.system()}, Python {platform.python_version()}, "
        f"OpenCV {cv2.__version__}, numpy {np.__version__}, "
        f"{time.perf_counter() - t0:.0f} s; sets: {', '.join(n for n, _, _ in sets)})."
    )
    print(block, footer, sep="\n\n")
    if args.write:
        page = ROOT / "docs" / "detection.md"
        text = page.read_text()
        start, end = "<!-- bench_detection_real:start -->", "<!-- bench_detection_real:end -->"
        a, b = text.index(start) + len(start), text.index(end)
        page.write_text(text[:a] + "\n" + block + "\n\n" + footer + "\n" + text[b:])
    return 0


def _tables(real: list[str], slips: list[str], rendered: list[str]) -> str:
    """The three markdown tables of the module docstring."""
    out = [
        "Real images: calibrateCamera RMS / median PnP RMS, px (lower is better).",
        "",
        "| set | image size | views (found by all) | ours | SB | SB+ACC | classic | ours <= "
        "SB+ACC on both |",
        "|---|---|---|---|---|---|---|---|",
        *real,
    ]
    if slips:
        out += [
            "",
            "Slips of one row or column injected into SB's corners of the same images (two "
            "inside the grid and two at its border per image):",
            "",
            "| set | slips | kept where it slipped | fitted back | dropped |",
            "|---|---|---|---|---|",
            *slips,
        ]
    if rendered:
        out += [
            "",
            "Truth at real scale (benchmarks/raycast.py, the module docstring's scene): corner "
            "error median / 99th percentile, px (views found):",
            "",
            "| renders | ours | SB | SB+ACC | classic |",
            "|---|---|---|---|---|",
            *rendered,
        ]
    return "\n".join(out)


if __name__ == "__main__":
    sys.exit(main())
