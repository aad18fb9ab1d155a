"""Both planar PnP solutions: the true pose first, its planar mirror second."""

from __future__ import annotations

import numpy as np
import pytest

from handeye.errors import DetectionError
from handeye.geometry.se3 import make_transform, pose_distance
from handeye.geometry.so3 import matrix_from_rotvec
from handeye.simulation import planar_flip
from handeye.vision.pnp import planar_pose_pair, project_points

K = np.array([[800.0, 0, 320], [0, 800.0, 240], [0, 0, 1]])


def _board() -> np.ndarray:
    g = np.stack(np.meshgrid(np.arange(6), np.arange(5)), -1).reshape(-1, 2) * 0.02
    return np.concatenate([g - g.mean(axis=0), np.zeros((len(g), 1))], axis=1)


def test_pose_pair_first_is_truth_second_is_mirror():
    """Exact projections: the first IPPE pose is the truth, the second near its planar flip."""
    P = _board()
    T = make_transform(matrix_from_rotvec([0.5, -0.3, 0.1]), [0.02, -0.01, 1.5])
    uv = project_points(T, P, K)
    T1, T2 = planar_pose_pair(P, uv, K)
    ang, d = pose_distance(T1, T)
    assert ang < 1e-8 and d < 1e-8
    assert T2 is not None
    ang2, _ = pose_distance(T2, planar_flip(T[None])[0])
    assert np.degrees(ang2) < 2.0  # the far-field mirror, up to perspective
    assert np.degrees(pose_distance(T2, T)[0]) > 10.0


def test_pose_pair_needs_four_points():
    """Three points are refused with a DetectionError."""
    P = _board()[:3]
    with pytest.raises(DetectionError, match="at least 4 points"):
        planar_pose_pair(P, np.zeros((3, 2)), K)
