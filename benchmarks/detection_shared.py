"""Views kept and held-out pixel error on the shared image sets: ``handeye calibrate`` against a
plain OpenCV pipeline. Used by benchmarks/results_shared.py (its "Detection" section); run alone
to print the rows:

    .venv/bin/python benchmarks/detection_shared.py

The plain pipeline, as a user without this package would write it: OpenCV's detector on every
image (``cv2.findCirclesGrid`` with ``CALIB_CB_SYMMETRIC_GRID`` for the circle grid, then with
``CALIB_CB_CLUSTERING``; ``cv2.aruco.CharucoDetector`` for ChArUco, a view counted when it has at
least 4 corners, PnP's minimum), ``cv2.solvePnP`` with the data set's given intrinsics,
``cv2.calibrateHandEye`` (Park) on all views it found, and the same leave-one-view-out pixel error
as ours (each view's board points predicted through the robot chain by a calibration on the
other views, Y the mean of their estimates; RMSE pooled over all points). Ours: the pipeline's
default method and held-out px, and its kept views. A view OpenCV's detector handles but ours
leaves out is listed.
"""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np

from handeye.calibration import constant_transform_estimates
from handeye.calibration.evaluation import heldout_errors
from handeye.geometry.averaging import mean_transform
from handeye.geometry.se3 import invert
from handeye.io import load_dataset
from handeye.pipeline import run_pipeline
from handeye.pipeline.detection import target_from_dataset
from handeye.vision import Charuco, CircleGrid, read_image

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / ".." / "shared" / "datasets"
SETS = ("ric_10x10", "ric_charuco")


def opencv_detect(gray: np.ndarray, target) -> tuple[np.ndarray, np.ndarray] | None:
    """(object points (M, 3), image points (M, 2)) by OpenCV's own detector, or None."""
    if isinstance(target, CircleGrid):
        pattern = (target.cols, target.rows)
        for flags in (
            cv2.CALIB_CB_SYMMETRIC_GRID,
            cv2.CALIB_CB_SYMMETRIC_GRID | cv2.CALIB_CB_CLUSTERING,
        ):
            ok, c = cv2.findCirclesGrid(gray, pattern, flags=flags)
            if ok:
                return target.object_points(), c.reshape(-1, 2).astype(float)
        return None
    if isinstance(target, Charuco):
        det = cv2.aruco.CharucoDetector(target.cv_board())
        corners, ids, _, _ = det.detectBoard(gray)
        if ids is None or len(ids) < 4:
            return None
        return target.object_points()[ids.ravel()], corners.reshape(-1, 2).astype(float)
    raise TypeError(f"no plain OpenCV detector for {target!r}")


def plain_pipeline(ds) -> dict:
    """Views found, and the held-out px of PnP + calibrateHandEye (Park) on them."""
    target = target_from_dataset(ds.target)
    K, dist = np.asarray(ds.camera["K"], float), np.asarray(ds.camera["dist"], float)
    kept, P_views, uv_views, C = [], [], [], []
    for i, path in enumerate(ds.image_paths):
        found = opencv_detect(read_image(path), target)
        if found is None:
            continue
        P, uv = found
        ok, rvec, tvec = cv2.solvePnP(P, uv, K, dist)
        if not ok:
            continue
        T = np.eye(4)
        T[:3, :3] = cv2.Rodrigues(rvec)[0]
        T[:3, 3] = tvec.ravel()
        kept.append(i)
        P_views.append(P)
        uv_views.append(uv)
        C.append(T)
    F = ds.T_base_flange[kept]
    C = np.array(C)
    setup = ds.setup

    def fit(Ft, Ct, train=None):
        H = Ft if str(setup) == "eye_in_hand" else invert(Ft)
        R, t = cv2.calibrateHandEye(
            H[:, :3, :3], H[:, :3, 3], Ct[:, :3, :3], Ct[:, :3, 3], method=cv2.CALIB_HAND_EYE_PARK
        )
        X = np.eye(4)
        X[:3, :3], X[:3, 3] = R, t.ravel()
        return X, mean_transform(constant_transform_estimates(Ft, Ct, X, setup))

    h = heldout_errors(F, C, setup, fit, object_points=P_views, uv=uv_views, K=K, dist=dist)
    return {"views": kept, "heldout_px": h.pooled_rmse_px}


def rows() -> list[str]:
    """The markdown rows of the comparison, one per shared image set."""
    out = [
        "| data set | views | ours kept | plain OpenCV found | found by OpenCV, left out by ours "
        "| ours held-out px | plain OpenCV held-out px |",
        "|---|---|---|---|---|---|---|",
    ]
    for name in SETS:
        ds = load_dataset(DATA / name)
        r = run_pipeline(ds)
        ours = {Path(f).name for f in r.viewset.kept_files}
        plain = plain_pipeline(ds)
        found = {ds.image_paths[i].name for i in plain["views"]}
        lost = sorted(found - ours)
        h = r.methods[r.method].heldout_px
        out.append(
            f"| {name} | {len(ds.image_paths)} | {len(ours)} | {len(found)} | "
            f"{', '.join(lost) if lost else 'none'} | {h:.3f} ({r.method}) | "
            f"{plain['heldout_px']:.3f} (cv2 Park) |"
        )
    return out


if __name__ == "__main__":
    print("\n".join(rows()))
    sys.exit(0)
