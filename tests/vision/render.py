"""Render planar calibration targets under a known pose and camera (test helper).

The pattern is drawn in a texture whose pixel (c, r) sits at target-frame point
``((c - margin_px) / px_per_m, (r - margin_px) / px_per_m, 0)``; the image is the texture warped by
the exact plane-to-image homography ``K [r1 r2 t] A``, so ground truth is exact up to sampling.
"""

from __future__ import annotations

import cv2
import numpy as np

from handeye.vision.targets import Chessboard, CircleGrid

PX_PER_M = 4000.0  # texture resolution: 0.25 mm per texture pixel


def pose(rx_deg: float, ry_deg: float, rz_deg: float, t) -> np.ndarray:
    """T_cam_target from XYZ Euler angles (degrees, applied about x, y, z) and t (metres)."""
    rx, ry, rz = np.radians([rx_deg, ry_deg, rz_deg])
    Rx = cv2.Rodrigues(np.array([rx, 0.0, 0.0]))[0]
    Ry = cv2.Rodrigues(np.array([0.0, ry, 0.0]))[0]
    Rz = cv2.Rodrigues(np.array([0.0, 0.0, rz]))[0]
    T = np.eye(4)
    T[:3, :3] = Rx @ Ry @ Rz
    T[:3, 3] = t
    return T


def centred_pose(target, rx_deg, ry_deg, rz_deg, distance) -> np.ndarray:
    """Pose that puts the target's centre on the optical axis at ``distance`` metres."""
    P = target.object_points()
    centre = 0.5 * (P.min(axis=0) + P.max(axis=0))
    T = pose(rx_deg, ry_deg, rz_deg, [0.0, 0.0, distance])
    T[:3, 3] -= T[:3, :3] @ centre
    return T


def texture(target) -> tuple[np.ndarray, float]:
    """Texture image (uint8) of the target and its margin in metres."""
    if isinstance(target, Chessboard):
        s = target.square_m
        margin = 2.0 * s
        w = (target.cols - 1) * s + 2 * margin
        h = (target.rows - 1) * s + 2 * margin
        W, H = int(round(w * PX_PER_M)), int(round(h * PX_PER_M))
        yy, xx = np.mgrid[0:H, 0:W]
        x = (xx + 0.5) / PX_PER_M - margin
        y = (yy + 0.5) / PX_PER_M - margin
        inside = (x > -s) & (x < target.cols * s) & (y > -s) & (y < target.rows * s)
        dark = (np.floor(x / s) + np.floor(y / s)) % 2 == 0
        img = np.full((H, W), 235, np.uint8)
        img[inside & dark] = 20
        return img, margin
    if isinstance(target, CircleGrid):
        p = target.pitch_m
        margin = 1.5 * p
        P = target.object_points()
        w = P[:, 0].max() + 2 * margin
        h = P[:, 1].max() + 2 * margin
        W, H = int(round(w * PX_PER_M)), int(round(h * PX_PER_M))
        img = np.full((H, W), 235, np.uint8)
        radius = 0.3 * p
        for i, (x, y, _) in enumerate(P):
            r = 0.42 * p if (target.origin_marker and i == 0) else radius
            centre = (
                int(round((x + margin) * PX_PER_M * 16)),
                int(round((y + margin) * PX_PER_M * 16)),
            )
            cv2.circle(img, centre, int(round(r * PX_PER_M * 16)), 20, -1, cv2.LINE_AA, shift=4)
        return img, margin
    raise TypeError(target)


def render(target, T_cam_target, K, size=(800, 600), blur=0.8) -> np.ndarray:
    """Grayscale image (H, W) uint8 of ``target`` at ``T_cam_target`` seen by camera K."""
    tex, margin = texture(target)
    # texture pixel centre (c, r) -> target (x, y): x = (c + 0.5) / PX_PER_M - margin
    A = np.array(
        [
            [1 / PX_PER_M, 0, 0.5 / PX_PER_M - margin],
            [0, 1 / PX_PER_M, 0.5 / PX_PER_M - margin],
            [0, 0, 1],
        ]
    )
    T = np.asarray(T_cam_target)
    H = K @ np.column_stack([T[:3, 0], T[:3, 1], T[:3, 3]]) @ A
    background = np.full((size[1], size[0]), 128, np.uint8)
    img = cv2.warpPerspective(
        tex, H, size, dst=background, flags=cv2.INTER_AREA, borderMode=cv2.BORDER_TRANSPARENT
    )
    if blur > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur)
    return img
