"""Hand-eye calibration of an ``industrial_calibration`` data set with plain OpenCV.

What a user writes without handeye, the baseline of ``benchmarks/bench_pipeline.py``: read
``cal_data.yaml`` and the poses, detect the target (symmetric ``findCirclesGrid`` or
``cv2.aruco.CharucoDetector``), ``solvePnP`` with the intrinsics in the file (no distortion),
``cv2.calibrateHandEye`` (Park; eye-to-hand with the inverted flange poses, as OpenCV
documents), print X (T_flange_cam eye-in-hand, T_base_cam eye-to-hand). Run:

    .venv/bin/python benchmarks/opencv_script.py DATASET_DIR
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import cv2
import numpy as np
import yaml


def pose(path: Path) -> np.ndarray:
    """T_base_flange from x, y, z, qx, qy, qz, qw."""
    p = yaml.safe_load(path.read_text())
    x, y, z, w = (p[k] for k in ("qx", "qy", "qz", "qw"))
    T = np.eye(4)
    T[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    T[:3, 3] = p["x"], p["y"], p["z"]
    return T


def detector(finder: dict):
    """A function gray image -> (object points, image points) or None."""
    if finder["type"] == "CharucoGridTargetFinder":
        board = cv2.aruco.CharucoBoard(
            (finder["cols"], finder["rows"]),
            finder["chessboard_dim"],
            finder["aruco_marker_dim"],
            cv2.aruco.getPredefinedDictionary(finder["dictionary"]),
        )
        charuco = cv2.aruco.CharucoDetector(board)

        def detect(gray):
            corners, ids, _, _ = charuco.detectBoard(gray)
            if ids is None or len(ids) < 4:
                return None
            return board.matchImagePoints(corners, ids)

        return detect
    rows, cols, pitch = finder["rows"], finder["cols"], finder["spacing"]
    grid = np.zeros((rows * cols, 3), np.float32)
    grid[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * pitch

    def detect(gray):
        ok, centres = cv2.findCirclesGrid(gray, (cols, rows), flags=cv2.CALIB_CB_SYMMETRIC_GRID)
        return (grid, centres) if ok else None

    return detect


def main(root: Path) -> None:
    cal = yaml.safe_load((root / "cal_data.yaml").read_text())
    i = cal["intrinsics"]
    K = np.array([[i["fx"], 0, i["cx"]], [0, i["fy"], i["cy"]], [0, 0, 1]], float)
    detect = detector(cal["target_finder"])
    R_g, t_g, R_t, t_t = [], [], [], []
    for item in cal["data"]:
        found = detect(cv2.imread(str(root / item["image"]), cv2.IMREAD_GRAYSCALE))
        if found is None:
            print(f"{item['image']}: target not found, skipped")
            continue
        ok, rvec, tvec = cv2.solvePnP(found[0], found[1], K, np.zeros(5))
        T = pose(root / item["pose"])
        if cal.get("static_camera", False):  # eye-to-hand: pass base -> flange
            T = np.linalg.inv(T)
        R_g.append(T[:3, :3])
        t_g.append(T[:3, 3])
        R_t.append(cv2.Rodrigues(rvec)[0])
        t_t.append(tvec)
    R, t = cv2.calibrateHandEye(R_g, t_g, R_t, t_t, method=cv2.CALIB_HAND_EYE_PARK)
    X = np.eye(4)
    X[:3, :3], X[:3, 3] = R, t.ravel()
    name = "T_base_cam" if cal.get("static_camera", False) else "T_flange_cam"
    print(f"{len(R_g)} views; {name} (Park):")
    print(np.array2string(X, precision=6, suppress_small=True))
    print("X =", json.dumps(X.tolist()))


if __name__ == "__main__":
    main(Path(sys.argv[1]))
