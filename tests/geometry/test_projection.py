"""geometry.projection.project_pinhole: OpenCV's projection in numpy, shared by three callers."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from handeye.errors import InvalidArgumentError
from handeye.geometry.projection import project_pinhole, project_pinhole_jacobian
from handeye.planning.baseline import PinholeCamera
from handeye.simulation.camera import CameraModel

K = np.array([[900.0, 0.0, 320.0], [0.0, 880.0, 240.0], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize(
    "dist",
    [
        None,
        [-0.1, 0.05, 1e-3, -2e-3],
        [-0.1, 0.05, 1e-3, -2e-3, 0.01],
        [-0.1, 0.05, 1e-3, -2e-3, 0.01, 0.002, -0.001, 0.003],
    ],
)
def test_matches_cv2_project_points(rng, dist):
    """Radial (rational) and tangential terms give cv2.projectPoints' pixels."""
    p = rng.normal(0.0, 0.2, (50, 3)) + [0.0, 0.0, 0.8]
    d = np.zeros(5) if dist is None else np.asarray(dist, dtype=float)
    ref, _ = cv2.projectPoints(p, np.zeros(3), np.zeros(3), K, d)
    np.testing.assert_allclose(project_pinhole(p, K, dist), ref.reshape(-1, 2), atol=1e-8)


def test_skew_shifts_u_by_s_times_yd(rng):
    """The skew K[0, 1] adds s * y_distorted to u (cv2.projectPoints ignores it)."""
    p = rng.normal(0.0, 0.2, (20, 3)) + [0.0, 0.0, 0.8]
    d = [-0.1, 0.05, 1e-3, -2e-3, 0.01]
    Ks = K.copy()
    Ks[0, 1] = 0.7
    uv, uvs = project_pinhole(p, K, d), project_pinhole(p, Ks, d)
    yd = (uv[:, 1] - K[1, 2]) / K[1, 1]
    np.testing.assert_allclose(uvs[:, 0] - uv[:, 0], 0.7 * yd, atol=1e-9)
    np.testing.assert_array_equal(uvs[:, 1], uv[:, 1])


def test_callers_use_it(rng):
    """CameraModel.project and PinholeCamera.project agree with it."""
    p = rng.normal(0.0, 0.2, (2, 7, 3)) + [0.0, 0.0, 0.8]
    cam = CameraModel()
    np.testing.assert_array_equal(cam.project(p), project_pinhole(p, cam.K, cam.dist_coeffs))
    pin = PinholeCamera(cx_px=600.0)
    np.testing.assert_array_equal(pin.project(p), project_pinhole(p, pin.K))
    assert pin.K[0, 2] == 600.0 and PinholeCamera().K[1, 2] == 512.0


def test_behind_camera_is_nan_for_the_simulated_camera():
    """CameraModel keeps its contract: a point at or behind the camera projects to NaN."""
    uv = CameraModel().project(np.array([[0.1, 0.0, -1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]))
    assert np.isnan(uv[:2]).all() and np.isfinite(uv[2]).all()


def test_thin_prism_terms_are_refused():
    """Non-zero thin-prism coefficients raise InvalidArgumentError naming dist."""
    with pytest.raises(InvalidArgumentError, match="dist: thin-prism/tilt coefficients"):
        project_pinhole(np.array([0.0, 0.0, 1.0]), K, np.r_[np.zeros(8), 1e-3, 0, 0, 0])


@pytest.mark.parametrize(
    "dist",
    [None, [-0.1, 0.05, 1e-3, -2e-3, 0.01], [-0.1, 0.05, 1e-3, -2e-3, 0.01, 0.002, -0.001, 0.003]],
    ids=["none", "radial-tangential", "rational"],
)
@pytest.mark.parametrize("skew", [0.0, 0.7])
def test_jacobian_is_the_derivative_of_the_projection(rng, dist, skew):
    """project_pinhole_jacobian's uv are project_pinhole's, bit for bit, and its d uv / d p_cam
    equals central differences (relative 1e-7 of the largest entry; a wrong sign or a missing
    distortion term is of order 1e-2 or more)."""
    p = rng.normal(0.0, 0.3, (40, 3)) + [0.0, 0.0, 0.8]
    Ks = K.copy()
    Ks[0, 1] = skew
    uv, J = project_pinhole_jacobian(p, Ks, dist)
    np.testing.assert_array_equal(uv, project_pinhole(p, Ks, dist))
    h = 1e-7
    numeric = np.stack(
        [(project_pinhole(p + h * e, Ks, dist) - project_pinhole(p - h * e, Ks, dist)) / (2 * h)
         for e in np.eye(3)],
        axis=-1,
    )  # fmt: skip
    np.testing.assert_allclose(J, numeric, rtol=0, atol=1e-7 * np.abs(numeric).max())
