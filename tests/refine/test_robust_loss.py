"""Robust losses of the least-squares refiners: constants, scale, and resistance to bad views."""

from __future__ import annotations

import numpy as np
import pytest

from handeye.calibration import calibrate
from handeye.errors import InvalidArgumentError
from handeye.geometry.se3 import make_transform, pose_distance
from handeye.geometry.so3 import matrix_from_rotvec
from handeye.refine import RefineContext, refine_ml, refine_xy, run_refiner
from handeye.refine.robust_loss import (
    GAUSSIAN_EFFICIENCY,
    TUNING,
    gaussian_efficiency,
    irls_weights,
    residual_scale,
)
from handeye.simulation import (
    FlangeNoise,
    NoiseModel,
    PnPNoise,
    SimBoard,
    corrupt_views,
    random_camera_poses,
    simulate_capture,
)
from handeye.simulation.points import simulate_point_capture


@pytest.mark.parametrize(("loss", "c"), [("huber", 1.345), ("cauchy", 2.3849)])
def test_efficiency_matches_the_classic_95_percent_constants(loss, c):
    """Huber's 1.345 and Cauchy's 2.3849 have the published 95 % Gaussian efficiency."""
    assert gaussian_efficiency(loss, c) == pytest.approx(0.95, abs=2e-4)


@pytest.mark.parametrize("loss", ["huber", "cauchy"])
def test_tuning_constants_give_the_stated_efficiency(loss):
    """The refiners' constants give the stated efficiency; weights are 1 near zero, < 1 far."""
    assert gaussian_efficiency(loss) == pytest.approx(GAUSSIAN_EFFICIENCY, abs=1e-6)
    w = irls_weights([0.0, 0.5 * TUNING[loss], 10.0 * TUNING[loss]], loss)
    assert w[0] == 1.0 and w[2] < 0.1 and np.all(np.diff(w) <= 0)


def test_residual_scale_of_gaussian_residuals_with_outliers():
    """Gaussian residuals (sigma 0.3): the scale is within 5 % of 0.3; with 10 % gross ones it
    is the MAD's known inflation, sigma * Phi^-1(0.5 + 0.25 / 0.9) / Phi^-1(0.75)."""
    from scipy.stats import norm

    rng = np.random.default_rng(3)
    r = rng.normal(0.0, 0.3, 4000)
    r[:400] = rng.normal(0.0, 30.0, 400)
    inflation = norm.ppf(0.5 + 0.25 / 0.9) / norm.ppf(0.75)
    assert residual_scale(r) == pytest.approx(0.3 * inflation, rel=0.05)
    assert residual_scale(r[400:]) == pytest.approx(0.3, rel=0.05)


def test_unknown_loss_is_refused():
    """A loss outside linear / huber / cauchy raises InvalidArgumentError naming it."""
    with pytest.raises(InvalidArgumentError, match="loss: expected one of"):
        refine_xy(
            np.tile(np.eye(4), (3, 1, 1)),
            np.tile(np.eye(4), (3, 1, 1)),
            np.eye(4),
            np.eye(4),
            "eye_in_hand",
            "pose",
            loss="soft_l1",
        )


def _gross_capture(rng, n=15, n_bad=3):
    cap = simulate_capture(random_camera_poses(n, rng), rng, "eye_in_hand", NoiseModel())
    bad = np.arange(n_bad, dtype=np.int64) * 4
    F, C, _ = corrupt_views(cap.T_base_flange, cap.T_cam_target, bad, "gross", rng)
    good = np.setdiff1d(np.arange(n), bad)
    return cap, F, C, good


@pytest.mark.parametrize("loss", ["huber", "cauchy"])
def test_pose_cost_resists_gross_views(loss):
    """3 of 15 board poses 5 deg / 50 mm off: least squares is pulled over 3x further than the
    robust pose cost; Cauchy (redescending) stays within 2x the error on the clean views."""
    rng = np.random.default_rng(8)
    cap, F, C, good = _gross_capture(rng)
    start = calibrate(F, C, "eye_in_hand", "park")
    clean = calibrate(F[good], C[good], "eye_in_hand", "park")
    ref = refine_xy(F[good], C[good], clean.X, clean.Y, "eye_in_hand", "pose")
    rob = refine_xy(F, C, start.X, start.Y, "eye_in_hand", "pose", loss=loss)
    lin = refine_xy(F, C, start.X, start.Y, "eye_in_hand", "pose")
    e_ref, e_rob, e_lin = (pose_distance(r.X, cap.X_true)[1] for r in (ref, rob, lin))
    assert e_lin > 3.0 * e_rob
    assert loss == "huber" or e_rob < 2.0 * e_ref + 2e-4
    assert rob.robust_scale.loss == loss and rob.robust_scale.downweighted >= 3


def test_ml_on_poses_resists_gross_views():
    """ML on measured poses (robot noise fixed, camera noise estimated), 2 of 9 board poses
    5 deg / 50 mm off: the Cauchy X error is under a third of least squares', and it
    downweights at least the bad views' rows."""
    rng = np.random.default_rng(8)
    cap, F, C, _ = _gross_capture(rng, n=9, n_bad=2)
    start = calibrate(F, C, "eye_in_hand", "park")
    robot = {"robot_rot": np.radians(0.01), "robot_trans": 1e-4}  # the simulated robot noise
    lin = refine_ml(F, C, start.X, start.Y, "eye_in_hand", fixed=robot)
    rob = refine_ml(F, C, start.X, start.Y, "eye_in_hand", fixed=robot, loss="cauchy")
    e_lin, e_rob = (pose_distance(r.X, cap.X_true)[1] for r in (lin, rob))
    assert e_rob < e_lin / 3.0 and rob.robust_scale.downweighted >= 2


def test_exact_data_stays_exact_with_a_robust_loss():
    """Exact poses: the Cauchy pose cost from a perturbed start returns the truth."""
    rng = np.random.default_rng(2)
    cap = simulate_capture(random_camera_poses(8, rng), rng, "eye_in_hand", NoiseModel(0, 0, 0, 0))
    dX = make_transform(matrix_from_rotvec([0.01, 0, -0.01]), [0.003, 0, 0.002])
    r = refine_xy(
        cap.T_base_flange,
        cap.T_cam_target,
        cap.X_true @ dX,
        cap.Y_true,
        "eye_in_hand",
        "pose",
        loss="cauchy",
    )
    ang, d = pose_distance(r.X, cap.X_true)
    assert ang < 1e-8 and d < 1e-8


def test_reprojection_cost_resists_a_slipped_robot_pose():
    """1 of 6 robot poses 0.7 deg / 7 mm off: the Cauchy reprojection refiner's X error is under
    half of least squares' on the same pixels and start."""
    rng = np.random.default_rng(4)
    noise = PnPNoise(0.2, board=SimBoard(4, 5), robot=FlangeNoise(0.01, 0.1))
    pc = simulate_point_capture(random_camera_poses(6, rng), rng, "eye_in_hand", noise)
    c = pc.capture
    F = c.T_base_flange.copy()
    F[2] = F[2] @ make_transform(matrix_from_rotvec([0.01, -0.008, 0.0]), [0.006, 0, -0.004])
    start = calibrate(F, c.T_cam_target, "eye_in_hand", "park")
    errs = {}
    for loss in ("linear", "cauchy"):
        ctx = RefineContext(pc.object_points, pc.uv, pc.K, pc.dist, loss=loss)
        r = run_refiner("lsq-reproj", F, c.T_cam_target, start.X, start.Y, "eye_in_hand", ctx)
        errs[loss] = pose_distance(r.X, c.X_true)[1]
    assert errs["cauchy"] < 0.5 * errs["linear"]
