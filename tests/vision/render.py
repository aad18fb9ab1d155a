"""Render planar calibration targets under a known pose and camera (test helper).

The renderer is the library's, :mod:`handeye.simulation.render` (texture warped by the exact
plane-to-image homography ``K [r1 r2 t] A``, so ground truth is exact up to sampling); this
module keeps the tests' short names and adds pose helpers.
"""

from __future__ import annotations

import cv2
import numpy as np

from handeye.simulation.render import PX_PER_M, render_target, target_texture

__all__ = ["PX_PER_M", "centred_pose", "pose", "render", "texture"]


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
    return target_texture(target, PX_PER_M)


def render(target, T_cam_target, K, size=(800, 600), blur=0.8) -> np.ndarray:
    """Grayscale image (H, W) uint8 of ``target`` at ``T_cam_target`` seen by camera K."""
    return render_target(target, T_cam_target, K, size, blur, px_per_m=PX_PER_M)
