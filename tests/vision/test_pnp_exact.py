"""PnP on exact image points keeps every view: a solver's NaN pose is caught and another tried."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

import handeye.vision.pnp as pnp
from handeye.errors import DetectionError
from handeye.geometry.projection import project_pinhole
from handeye.geometry.se3 import invert, pose_distance, transform_points
from handeye.planning import plan_star
from handeye.simulation import PnPNoise, random_camera_poses
from handeye.vision.detect import Detection
from handeye.vision.pnp import estimate_pose

#: LM from an exact start stays within its own convergence tolerance of the truth.
EXACT_POSE_TOL = 1e-7


def _detection(P: np.ndarray, uv: np.ndarray) -> Detection:
    ids = np.arange(len(P))
    return Detection("view", True, ids=ids, uv=uv, object_points=P, image_size=(1280, 960))


def _exact_views(n: int, seed: int):
    """n random board poses in the simulator's camera, and its board's points (metres)."""
    m = PnPNoise(0.0)
    P = m.board.target_points()
    T_cam_target = invert(random_camera_poses(n, np.random.default_rng(seed)))
    return m.camera, P, T_cam_target


def _star_views() -> np.ndarray:
    """The board poses of star plans of 5 to 24 views (their symmetric, axis-aligned poses are
    where OpenCV 5.1's IPPE returns NaN on exact points)."""
    return np.concatenate([invert(plan_star(n, 0.06, 0.38)) for n in range(5, 25)])


@pytest.mark.parametrize("distortion", [True, False])
def test_exact_points_give_the_true_pose_for_every_view(distortion):
    """100 random poses and 290 star-plan poses, exact corners, with and without lens
    distortion: every view keeps a finite pose at the truth."""
    cam, P, Ts = _exact_views(100, 3)
    Ts = np.concatenate([Ts, _star_views()])
    dist = cam.dist_coeffs if distortion else np.zeros(5)
    for i, T in enumerate(Ts):
        uv = project_pinhole(transform_points(T, P), cam.K, dist)
        est = estimate_pose(_detection(P, uv), cam.K, dist)
        ang, d = pose_distance(est.T_cam_target, T)
        assert ang < EXACT_POSE_TOL and d < EXACT_POSE_TOL, f"view {i}: {ang:.2e} rad, {d:.2e} m"
        assert est.reproj_rmse_px < 1e-4


def test_nan_from_ippe_falls_back_to_another_solver(monkeypatch):
    """IPPE answering ok with NaN poses (as OpenCV 5.1 does on some exact points) does not
    lose the view: another solver's pose is used and refined to the truth."""
    cam, P, Ts = _exact_views(1, 4)
    uv = project_pinhole(transform_points(Ts[0], P), cam.K, cam.dist_coeffs)
    nan = np.full((3, 1), np.nan)
    real_single, real_generic = cv2.solvePnP, cv2.solvePnPGeneric

    def single(*a, flags=cv2.SOLVEPNP_ITERATIVE, **k):
        return (True, nan, nan) if flags == cv2.SOLVEPNP_IPPE else real_single(*a, flags=flags)

    def generic(*a, flags=cv2.SOLVEPNP_ITERATIVE, **k):
        if flags == cv2.SOLVEPNP_IPPE:
            return 2, (nan, nan), (nan, nan), None
        return real_generic(*a, flags=flags)

    monkeypatch.setattr(pnp.cv2, "solvePnP", single)
    monkeypatch.setattr(pnp.cv2, "solvePnPGeneric", generic)
    est = estimate_pose(_detection(P, uv), cam.K, cam.dist_coeffs)
    ang, d = pose_distance(est.T_cam_target, Ts[0])
    assert ang < EXACT_POSE_TOL and d < EXACT_POSE_TOL


def test_no_solver_finds_a_pose_in_front_names_each(monkeypatch):
    """When every solver fails, the one-line error says what each gave."""
    cam, P, Ts = _exact_views(1, 5)
    uv = project_pinhole(transform_points(Ts[0], P), cam.K, cam.dist_coeffs)
    nan = np.full((3, 1), np.nan)
    monkeypatch.setattr(pnp.cv2, "solvePnPGeneric", lambda *a, **k: (0, (), (), None))
    monkeypatch.setattr(pnp.cv2, "solvePnP", lambda *a, **k: (True, nan, nan))
    with pytest.raises(DetectionError, match=r"view: PnP found no pose.*IPPE no solution.*SQPNP"):
        estimate_pose(_detection(P, uv), cam.K, cam.dist_coeffs)
    assert cv2.SOLVEPNP_SQPNP in dict(pnp._PNP_FALLBACKS).values()
