"""Camera viewpoints over a planar target.

The target frame has its origin at the board centre, z along the board normal towards the
camera side; a camera at ``T_target_cam`` looks along its own +z (OpenCV's optical axis).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.geometry.se3 import make_transform
from handeye.geometry.so3 import matrix_from_rotvec


def look_at(
    p_target_cam: ArrayLike, aim_target: ArrayLike = (0.0, 0.0, 0.0), up_hint=(0.0, 1.0, 0.0)
) -> NDArray[np.float64]:
    """Camera poses T_target_cam (..., 4, 4) at positions p (..., 3) with +z aimed at ``aim``.

    The camera's x axis is perpendicular to z and to ``up_hint`` (target frame); when z is
    parallel to the hint, the target's x axis is used instead. Metres.
    """
    p = np.asarray(p_target_cam, dtype=float)
    z = np.asarray(aim_target, dtype=float) - p
    z = z / np.linalg.norm(z, axis=-1, keepdims=True)
    up = np.broadcast_to(np.asarray(up_hint, dtype=float), z.shape)
    x = np.cross(up, z)
    bad = np.linalg.norm(x, axis=-1) < 1e-9
    x = np.where(bad[..., None], np.cross(np.array([1.0, 0.0, 0.0]), z), x)
    x = x / np.linalg.norm(x, axis=-1, keepdims=True)
    y = np.cross(z, x)
    return make_transform(np.stack([x, y, z], axis=-1), p)


def random_camera_poses(
    n: int,
    rng: np.random.Generator,
    distance_m: tuple[float, float] = (0.3, 0.5),
    max_tilt_deg: float = 35.0,
    max_roll_deg: float = 180.0,
    aim_jitter_m: float = 0.02,
) -> NDArray[np.float64]:
    """Random camera poses T_target_cam (n, 4, 4) from which the board centre is in view.

    Distribution: the viewing direction is uniform over the spherical cap of half-angle
    ``max_tilt_deg`` about the board normal (uniform in solid angle), the distance uniform in
    ``distance_m``, the aim point uniform in a square of half-width ``aim_jitter_m`` about the
    board centre, and the roll about the optical axis uniform in +-``max_roll_deg``.
    """
    cos_max = np.cos(np.radians(max_tilt_deg))
    cz = rng.uniform(cos_max, 1.0, n)
    phi = rng.uniform(0.0, 2 * np.pi, n)
    sz = np.sqrt(1.0 - cz**2)
    d = rng.uniform(*distance_m, n)
    direction = np.stack([sz * np.cos(phi), sz * np.sin(phi), cz], axis=1)
    aim = np.concatenate([rng.uniform(-aim_jitter_m, aim_jitter_m, (n, 2)), np.zeros((n, 1))], 1)
    T = look_at(aim + d[:, None] * direction, aim)
    roll = np.radians(rng.uniform(-max_roll_deg, max_roll_deg, n))
    Rz = matrix_from_rotvec(np.stack([np.zeros(n), np.zeros(n), roll], axis=1))
    T[:, :3, :3] = T[:, :3, :3] @ Rz
    return T
