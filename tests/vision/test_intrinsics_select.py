"""The camera model the views support: the held-out test of a given camera, the model choice."""

from __future__ import annotations

import numpy as np
import pytest
from render import centred_pose

from handeye.geometry.se3 import invert, make_transform
from handeye.geometry.so3 import matrix_from_rotvec
from handeye.vision import Chessboard, Detection, calibrate_intrinsics, project_points
from handeye.vision.intrinsics_select import (
    INTRINSICS_ALPHA,
    one_se_choice,
    pose_sensitivity,
    sign_flip_p,
)

K_TRUE = np.array([[820.0, 0.0, 395.0], [0.0, 815.0, 310.0], [0.0, 0.0, 1.0]])
DIST_TRUE = np.array([-0.12, 0.09, 0.0, 0.0, 0.0])
SIZE = (800, 600)
BOARD = Chessboard(7, 10, 0.025)
#: The camera on the flange and the board in the base (eye-in-hand), metres.
X_TRUE = make_transform(matrix_from_rotvec([0.05, -0.1, 1.5]), [0.04, -0.02, 0.09])
Y_TRUE = make_transform(matrix_from_rotvec([3.1, 0.0, 0.2]), [0.6, 0.05, 0.01])


def _views(n: int, seed: int, noise_px: float, K=K_TRUE, dist=DIST_TRUE):
    """n detections of the board through the true camera with Gaussian corner noise, and the
    hand poses that see them (an exact robot): ``T_base_flange = Y inv(C) inv(X)``."""
    rng = np.random.default_rng(seed)
    dets, H = [], []
    for k in range(n):
        T = centred_pose(
            BOARD, *rng.uniform(-35, 35, 2), rng.uniform(0, 360), rng.uniform(0.45, 0.8)
        )
        uv = project_points(T, BOARD.object_points(), K, dist)
        uv = uv + rng.normal(0.0, noise_px, uv.shape)
        ids = np.arange(BOARD.n_points)
        dets.append(Detection(f"v{k}.png", True, "", ids, uv, BOARD.object_points(), SIZE))
        H.append(Y_TRUE @ invert(T) @ invert(X_TRUE))
    return dets, np.array(H)


def test_a_right_camera_is_kept_as_given():
    """The true camera with 0.1 px corner noise and an exact robot: 'auto' keeps it, saying
    why (the chain test's p-value is above the level)."""
    dets, H = _views(12, 1, 0.1)
    r = calibrate_intrinsics(dets, SIZE, mode="auto", K=K_TRUE, dist=DIST_TRUE, hand_poses=H)
    assert r.mode == "given" and r.free == () and r.cov is None
    np.testing.assert_array_equal(r.K, K_TRUE)
    assert r.test is not None and r.test.p_value >= INTRINSICS_ALPHA
    assert r.test.tested == "through the robot chain"
    assert r.test.describe().startswith("given camera kept")


def test_a_wrong_camera_is_replaced_by_the_parameters_the_views_determine():
    """A given camera 2 % off in focal length and 15 px off in cx: 'auto' replaces it, frees
    only the parameters the views determine (not k3: the true camera has none), recovers the
    truth within 3 sigma, and lists every change with its sigma."""
    dets, H = _views(12, 2, 0.1)
    K0 = K_TRUE.copy()
    K0[0, 0] *= 1.02
    K0[1, 1] *= 1.02
    K0[0, 2] += 15.0
    r = calibrate_intrinsics(dets, SIZE, mode="auto", K=K0, dist=DIST_TRUE, hand_poses=H)
    assert r.mode == "refine" and r.test is not None and r.test.p_value < INTRINSICS_ALPHA
    assert "k3" not in r.free and {"fx", "fy", "cx", "cy"} <= set(r.free)
    changes = {name: (given, used, sigma) for name, given, used, sigma in r.changes()}
    assert changes["cx"][0] == pytest.approx(410.0)
    for name, true in (("fx", 820.0), ("fy", 815.0), ("cx", 395.0), ("cy", 310.0)):
        assert abs(changes[name][1] - true) < 3 * changes[name][2] + 0.05, name


def test_without_robot_poses_the_test_uses_the_views_own_poses():
    """Without hand poses the given camera is tested by the views' own PnP errors."""
    dets, _ = _views(10, 3, 0.1)
    r = calibrate_intrinsics(dets, SIZE, mode="auto", K=K_TRUE, dist=DIST_TRUE)
    assert r.test is not None and r.test.tested == "by their own PnP poses"


def test_estimate_chooses_the_simplest_model_within_one_standard_error():
    """Estimating from views of a camera with radial distortion only: the model frees k1 but
    not the tangential terms or k3, whose held-out error is no lower beyond its own noise
    (these centred views barely see k2 either); the freed parameters carry a covariance."""
    dets, _ = _views(12, 4, 0.1)
    r = calibrate_intrinsics(dets, SIZE, mode="estimate")
    assert "k1" in r.free and not {"p1", "p2", "k3"} & set(r.free)
    assert r.cov is not None and r.cov.shape == (len(r.free), len(r.free))
    assert abs(r.dist[0] - DIST_TRUE[0]) < 0.02


def test_sign_flip_p_is_exact_for_few_values():
    """Eight positive values: the one-sided p is 1 / 2^8; symmetric values give p near 1/2."""
    assert sign_flip_p(np.ones(8)) == pytest.approx(1 / 256)
    p = sign_flip_p(np.array([1.0, -1.0, 2.0, -2.0]))
    assert 0.4 < p < 0.8


def test_sign_flip_p_enumerates_every_sign_pattern(rng):
    """Up to EXACT_FLIPS values the p-value is the share of all 2^n sign patterns whose sum
    reaches the observed one, as a loop over itertools.product counts it."""
    from itertools import product

    r = rng.normal(0.3, 1.0, 11)
    patterns = np.array(list(product((1.0, -1.0), repeat=len(r))))
    assert sign_flip_p(r) == float(np.mean(patterns @ r >= r.sum() - 1e-12))


def test_one_se_choice_prefers_the_simpler_model_within_its_noise():
    """Candidate 1 is lowest but within one standard error of candidate 0: 0 is chosen; a
    clear improvement is taken."""
    rng = np.random.default_rng(0)
    base = rng.uniform(1.0, 2.0, 10)
    close = np.array([base + rng.normal(0, 0.2, 10), base])
    assert one_se_choice(close) == 0
    clear = np.array([base + 1.0, base])
    assert one_se_choice(clear) == 1


def test_pose_sensitivity_matches_re_solving_pnp():
    """A view's pose moves with cx as the linearised sensitivity says (re-solved PnP after a
    1 px change of cx, exact points)."""
    from handeye.vision.pnp import estimate_pose

    dets, _ = _views(1, 5, 0.0)
    T0 = estimate_pose(dets[0], K_TRUE, DIST_TRUE).T_cam_target
    dC = pose_sensitivity([dets[0].object_points], T0[None], K_TRUE, DIST_TRUE, ("cx",))[0, :, 0]
    K1 = K_TRUE.copy()
    K1[0, 2] += 1.0
    T1 = estimate_pose(dets[0], K1, DIST_TRUE).T_cam_target
    from handeye.geometry.se3 import log_se3

    moved = log_se3(invert(T0) @ T1)
    np.testing.assert_allclose(moved, dC, rtol=0.02, atol=1e-7)


def test_the_model_choice_fits_each_camera_once_and_threads_change_no_bit(monkeypatch):
    """A replaced camera's choice: no camera fit is made twice (the chain test's folds and the
    final camera reuse the choice's fits), and its fits over two threads give the result of
    one thread, bit for bit."""
    import handeye.vision.intrinsics_select as select

    dets, H = _views(12, 2, 0.1)
    K0 = K_TRUE.copy()
    K0[0, 0] *= 1.02
    calls: list[tuple] = []
    fit = select.fit_camera

    def counted(views, size, flags, K=None, dist=None):
        calls.append((tuple(d.name for d in views), flags, K.tobytes(), dist.tobytes()))
        return fit(views, size, flags, K, dist)

    monkeypatch.setattr(select, "fit_camera", counted)
    one = calibrate_intrinsics(dets, SIZE, mode="auto", K=K0, dist=DIST_TRUE, hand_poses=H, jobs=1)
    assert one.mode == "refine" and len(calls) == len(set(calls))
    two = calibrate_intrinsics(dets, SIZE, mode="auto", K=K0, dist=DIST_TRUE, hand_poses=H, jobs=2)
    for a, b in ((one.K, two.K), (one.dist, two.dist), (one.cov, two.cov)):
        assert a.tobytes() == b.tobytes()
    assert one.T_cam_target.tobytes() == two.T_cam_target.tobytes() and one.test == two.test
