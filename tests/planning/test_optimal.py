"""Optimal capture design: the per-view information, the criteria, greedy + exchange, the route,
plan_optimal with its defaults, and next-best views."""

from __future__ import annotations

import numpy as np
import pytest

import handeye
from handeye.errors import HandEyeError, InvalidArgumentError
from handeye.geometry.se3 import invert
from handeye.kinematics import UR5E, forward_kinematics, within_joint_limits
from handeye.planning import (
    BoardModel,
    DesignNoise,
    criterion,
    greedy_exchange,
    next_best_views,
    plan_optimal,
    sees_board,
    short_route,
)
from handeye.planning.route import joint_travel
from handeye.refine import refine_ml, view_information
from handeye.simulation import default_ground_truth, random_camera_poses
from handeye.simulation.camera import CameraModel, SimBoard

EXACT = 1e-9


@pytest.fixture(scope="module")
def default_plan():
    """``handeye.plan_optimal(12)`` with every default, made once for this module."""
    return handeye.plan_optimal(12)


def test_plan_optimal_defaults_shapes(default_plan):
    """plan_optimal(12) with defaults gives 12 camera and flange poses, joints and sigmas."""
    p = default_plan
    assert p.T_board_cam.shape == (12, 4, 4) and p.T_board_cam is p.T_target_cam
    assert p.T_base_flange.shape == (12, 4, 4) and p.q.shape == (12, 6)
    assert p.sigma_rot_deg.shape == (3,) and p.sigma_trans_mm.shape == (3,)
    assert np.all(p.sigma_trans_mm > 0) and p.robot == "ur5e"
    assert np.allclose(np.sqrt(np.diag(p.cov_X))[3:] * 1e3, p.sigma_trans_mm)


def test_plan_optimal_poses_reachable_and_consistent(default_plan):
    """Every joint configuration is within the limits and its FK is the flange pose, which puts
    the camera at the planned pose (eye-in-hand: T_base_flange = Y T_target_cam inv(X))."""
    p = default_plan
    assert np.all(within_joint_limits(UR5E, p.q))
    assert np.allclose(forward_kinematics(UR5E, p.q), p.T_base_flange, atol=1e-6)
    assert np.allclose(p.Y @ p.T_target_cam @ invert(p.X), p.T_base_flange, atol=EXACT)


def test_plan_optimal_poses_visible_and_clear(default_plan):
    """The whole board is in view from every pose; camera and flange stay 5 cm above the table
    (the board's plane) and 15 cm from the base's axis."""
    p = default_plan
    assert np.all(sees_board(p.T_target_cam, CameraModel(), BoardModel.from_sim_board()))
    cam = (p.Y @ p.T_target_cam)[:, :3, 3]
    for pts in (cam, p.T_base_flange[:, :3, 3]):
        assert np.all(pts[:, 2] >= p.Y[2, 3] + 0.05)
        assert np.all(np.hypot(pts[:, 0], pts[:, 1]) >= 0.15)


def test_plan_optimal_route_is_not_longer_than_selection_order(default_plan):
    """The capture order's joint travel is as reported, no longer than the chosen order's."""
    p = default_plan
    assert p.travel_rad == pytest.approx(joint_travel(p.q))
    assert p.travel_rad <= p.unordered_travel_rad + 1e-12


def test_plan_optimal_eye_to_hand_and_bad_n():
    """Eye-to-hand plans put the board pose on the flange; n < 3 is refused with its name."""
    p = plan_optimal(4, setup="eye_to_hand", pool_size=20)
    assert np.allclose(p.X @ invert(p.T_target_cam) @ invert(p.Y), p.T_base_flange, atol=EXACT)
    with pytest.raises(InvalidArgumentError, match="n: expected at least 3 views"):
        plan_optimal(2)


def test_view_information_matches_ml_covariance():
    """The summed information's inverse equals refine_ml's covariance on exact observations
    with the same fixed noise scales (the same model, marginalised the other way)."""
    from handeye.geometry.projection import project_pinhole
    from handeye.geometry.se3 import transform_points

    rng = np.random.default_rng(3)
    X, Y = default_ground_truth("eye_in_hand")
    T = random_camera_poses(5, rng, (0.3, 0.5), 30.0)
    F = Y @ T @ invert(X)
    cam, board = CameraModel(), SimBoard()
    P = board.target_points()
    uv = [project_pinhole(transform_points(invert(Ti), P), cam.K, cam.dist_coeffs) for Ti in T]
    fixed = {"pixel": 0.2, "robot_rot": np.radians(0.01), "robot_trans": 1e-4}
    r = refine_ml(F, invert(T), X, Y, object_points=[P] * 5, uv=uv, K=cam.K, dist=cam.dist_coeffs,
                  fixed=fixed, max_vce=1)  # fmt: skip
    info = view_information(F, X, Y, P, cam.K, cam.dist_coeffs)
    cov = np.linalg.inv(info.sum(axis=0))
    assert np.allclose(cov, r.cov_xy, rtol=1e-4, atol=1e-14)


def test_criterion_invariant_to_view_order():
    """Permuting the views permutes their information and leaves every criterion unchanged."""
    rng = np.random.default_rng(4)
    X, Y = default_ground_truth("eye_in_hand")
    F = Y @ random_camera_poses(6, rng, (0.3, 0.5), 30.0) @ invert(X)
    cam, P = CameraModel(), SimBoard().target_points()
    perm = rng.permutation(6)
    a = view_information(F, X, Y, P, cam.K, cam.dist_coeffs)
    b = view_information(F[perm], X, Y, P, cam.K, cam.dist_coeffs)
    assert np.allclose(a[perm], b, rtol=1e-9, atol=0)
    for kind in "ADE":
        assert criterion(a.sum(0), kind) == pytest.approx(criterion(b.sum(0), kind), rel=1e-9)


def _random_info(rng, p):
    J = rng.normal(size=(p, 8, 12)) * np.geomspace(1, 1e3, 12)
    return np.einsum("pri,prj->pij", J, J)


@pytest.mark.parametrize("kind", ["A", "D", "E"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_exchange_never_worse_than_greedy(kind, seed):
    """The exchange passes end at or below the greedy criterion, and the reported value is the
    criterion of the chosen views' summed information."""
    info = _random_info(np.random.default_rng(seed), 40)
    s = greedy_exchange(info, 6, kind)
    g = greedy_exchange(info, 6, kind, max_passes=0)
    assert s.value <= s.greedy_value and g.value == s.greedy_value
    assert np.array_equal(g.indices, s.greedy_indices)
    assert len(set(s.indices.tolist())) == 6
    assert s.value == pytest.approx(criterion(info[s.indices].sum(0), kind), rel=1e-9)


def test_greedy_exchange_rejects_unknown_criterion():
    """An unknown criterion is refused with the allowed names."""
    with pytest.raises(InvalidArgumentError, match="criterion: expected one of A, D, E"):
        greedy_exchange(np.tile(np.eye(12), (3, 1, 1)), 2, "Z")


def test_short_route_sorts_points_on_a_line():
    """Shuffled configurations on a line are visited in sorted order (the shortest open path)."""
    rng = np.random.default_rng(5)
    t = rng.permutation(np.linspace(0.0, 3.0, 9))
    q = np.outer(t, np.ones(6))
    r = short_route(q)
    assert np.all(np.diff(t[r.order]) > 0) or np.all(np.diff(t[r.order]) < 0)
    assert r.travel_rad == pytest.approx(3.0 * np.sqrt(6)) and r.initial_travel_rad >= r.travel_rad


def test_design_noise_from_joint_noise_matches_finite_differences():
    """The flange noise of independent joint errors equals the sum over joints of the squared
    flange-frame twist of a small step of each joint (forward kinematics)."""
    from handeye.geometry.se3 import log_se3

    q = np.array([[0.1, -1.8, 1.7, -1.4, -1.6, 0.3]])
    d = DesignNoise.from_joint_noise("ur5e", q, joint_deg=0.02)
    h = np.radians(0.02)
    F0 = forward_kinematics("ur5e", q[0])
    tw = np.array(
        [log_se3(invert(F0) @ forward_kinematics("ur5e", q[0] + h * e)) for e in np.eye(6)]
    )
    var = (tw**2).sum(axis=0)
    assert np.radians(d.robot_rot_deg) == pytest.approx(np.sqrt(var[:3].mean()), rel=1e-3)
    assert 1e-3 * d.robot_trans_mm == pytest.approx(np.sqrt(var[3:].mean()), rel=1e-3)


def test_board_model_from_chessboard_points_matches_sim_board():
    """A chessboard's object points give the simulator board's points and frame."""
    b = SimBoard()
    m = BoardModel.from_object_points(b.chessboard().object_points())
    assert np.allclose(m.points, b.target_points(), atol=EXACT)
    assert np.allclose(m.T_target_board, b.T_target_board, atol=EXACT)


def test_next_best_views_reduce_predicted_criterion():
    """Each proposal lowers the predicted criterion; X, Y come back from Park on exact views."""
    plan = plan_optimal(6, pool_size=30, max_passes=0)
    C_board = invert(plan.T_target_cam) @ SimBoard().T_target_board
    nv = next_best_views(plan.T_base_flange, C_board, 3, pool_size=30, rng=1)
    assert nv.T_base_flange.shape == (3, 4, 4) and nv.sigma_trans_mm.shape == (4, 3)
    assert np.all(np.diff(nv.criterion_values) < 0)
    assert np.allclose(nv.X, plan.X, atol=1e-9) and np.allclose(nv.Y, plan.Y, atol=1e-9)


def test_candidate_pool_out_of_reach_names_the_checks():
    """A board far out of reach is a one-line error with the counts of each check."""
    from handeye.geometry.se3 import make_transform

    with pytest.raises(HandEyeError, match="unreachable.*move the board"):
        plan_optimal(3, Y_guess=make_transform(np.eye(3), [3.0, 0.0, 0.0]), pool_size=3)
