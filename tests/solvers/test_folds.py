"""Leave-one-view-out folds from the all-pairs moments: equal to solving each fold alone."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from handeye.calibration import calibrate, calibrate_leave_one_out
from handeye.calibration.evaluation import closed_form_fit, heldout_errors
from handeye.errors import DegenerateMotionError, HandEyeError, HandEyeWarning
from handeye.geometry.se3 import invert, make_transform
from handeye.geometry.so3 import matrix_from_rotvec
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture
from handeye.solvers.folds import leave_one_out, view_pairs
from handeye.solvers.motions import motions_from_poses, pair_indices
from handeye.solvers.registry import CLOSED_FORMS, MOMENT_FORMS

EXACT = 1e-9


def _alone(F, C, setup, method, i):
    """calibrate on every view but i: (X, Y), the error, and the warnings' messages."""
    keep = np.arange(len(F)) != i
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            r = calibrate(F[keep], C[keep], setup, method, "all")
            out = (r.X, r.Y)
        except HandEyeError as exc:
            out = exc
    return out, [str(w.message) for w in caught]


@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
@pytest.mark.parametrize("method", CLOSED_FORMS)
def test_fast_folds_equal_each_fold_solved_alone(rng, setup, method):
    """Every closed form: each fold's X and Y equal calibrating that fold alone (1e-9), with the
    same warnings in the same order."""
    cap = simulate_capture(random_camera_poses(8, rng), rng, setup, NoiseModel())
    F, C = cap.T_base_flange, cap.T_cam_target
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fast = calibrate_leave_one_out(F, C, setup, method)
    expected = []
    for i in range(len(F)):
        (X, Y), msgs = _alone(F, C, setup, method, i)
        expected += msgs
        assert np.abs(fast[i][0] - X).max() < EXACT and np.abs(fast[i][1] - Y).max() < EXACT
    assert [str(w.message) for w in caught] == expected


@pytest.mark.parametrize("chunk", [None, 5])
def test_fold_moments_equal_the_folds_own_moments(rng, monkeypatch, chunk):
    """The all-pairs moments minus a view's pairs are the moments of the fold's motions (1e-9
    relative), and the fold's rotation extremes are its own; also when the sums are taken over
    chunks of a few motions (as at large N, where the motions' terms are never formed at once)."""
    import handeye.solvers.folds as folds_module

    if chunk is not None:
        monkeypatch.setattr(folds_module, "CHUNK_MOTIONS", chunk)
    cap = simulate_capture(random_camera_poses(9, rng), rng, "eye_in_hand", NoiseModel())
    F, C = cap.T_base_flange, cap.T_cam_target
    funcs = {k: v for f in MOMENT_FORMS.values() for k, v in f.moments.items()}
    folds = leave_one_out(motions_from_poses(F, C).stacked, 9, funcs, signs=True)
    for i in (0, 4, 8):
        keep = np.arange(9) != i
        m = motions_from_poses(F[keep], C[keep])
        for k, f in funcs.items():
            own = f(m.stacked)[0]
            assert np.abs(folds.moments[k][i] - own).max() < EXACT * max(1.0, np.abs(own).max())
        ang = 2 * np.arctan2(np.linalg.norm(m.qa[:, 1:], axis=1), m.qa[:, 0])
        assert np.allclose(folds.extremes[i], [ang.min(), ang.max()], rtol=0, atol=1e-12)


def test_view_pairs_index_each_views_pairs():
    """view_pairs(n)[v] lists exactly the all-pairs motions that pair view v."""
    p = pair_indices(6, "all")
    K = view_pairs(6)
    for v in range(6):
        assert sorted(K[v]) == sorted(np.flatnonzero((p == v).any(axis=1)))


@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
def test_exact_flag_is_whether_the_fold_keeps_every_near_pi_sign(rng, setup):
    """A fold is marked exact if and only if solving it alone gives each of its near-pi motions
    the quaternion sign it has in the full set (checked on every fold)."""
    n = 25
    cap = simulate_capture(random_camera_poses(n, rng), rng, setup, NoiseModel())
    F, C = cap.T_base_flange, cap.T_cam_target
    m = motions_from_poses(F, C, setup)
    near = (np.abs(m.qa[:, 0]) < 0.1) | (np.abs(m.qb[:, 0]) < 0.1)
    assert near.any()  # the sign check has motions to judge
    folds = leave_one_out(m.stacked, n, MOMENT_FORMS["tsai"].moments, signs=True)
    p = pair_indices(n, "all")
    qb_full = m.quats[1]
    for i in range(n):
        keep = np.arange(n) != i
        own = motions_from_poses(F[keep], C[keep], setup).quats[1]
        same = np.sum(own * qb_full[~(p == i).any(axis=1)], axis=1) > 0
        assert folds.exact[i] == same.all()


def test_degenerate_fold_gives_calibrates_error():
    """A fold that loses the only second rotation axis fails with calibrate's own message."""
    rot = [[0, 0, 0], [0.5, 0, 0], [1.0, 0, 0], [1.5, 0, 0], [0.2, 0.6, 0]]
    t = [[0.5, 0.1, 0.4], [0.4, 0.2, 0.5], [0.6, -0.1, 0.4], [0.4, 0, 0.6], [0.5, 0.2, 0.3]]
    F = make_transform(matrix_from_rotvec(rot), t)
    X = make_transform(matrix_from_rotvec([0.1, -0.2, 0.3]), [0.05, -0.02, 0.1])
    Y = make_transform(matrix_from_rotvec([0, 0.2, 1.0]), [0.8, 0.1, -0.05])
    C = invert(X) @ invert(F) @ Y
    with pytest.warns(HandEyeWarning, match="only 4 views"):
        fast = calibrate_leave_one_out(F, C, "eye_in_hand", "park")
    assert isinstance(fast[4], DegenerateMotionError)
    alone, _ = _alone(F, C, "eye_in_hand", "park", 4)
    assert str(fast[4]) == str(alone)
    assert all(not isinstance(f, HandEyeError) for f in fast[:4])


def test_heldout_uses_the_exact_path_for_other_pairings(rng):
    """pairs='consecutive' folds are re-solved (their pairs are no subset of all pairs), and
    the fast 'all' folds give the held-out figures of re-solving every fold."""
    cap = simulate_capture(random_camera_poses(7, rng), rng, "eye_in_hand", NoiseModel())
    F, C = cap.T_base_flange, cap.T_cam_target
    assert closed_form_fit("park", "eye_in_hand", "consecutive").all_folds(F, C) is None
    fast = heldout_errors(F, C, "eye_in_hand", closed_form_fit("park", "eye_in_hand"))

    def refit(Ft, Ct, train):
        r = calibrate(Ft, Ct, "eye_in_hand", "park", "all")
        return r.X, r.Y

    slow = heldout_errors(F, C, "eye_in_hand", refit)
    assert np.allclose(fast.trans_err_mm, slow.trans_err_mm, rtol=0, atol=1e-9)
    assert np.allclose(fast.rot_err_deg, slow.rot_err_deg, rtol=0, atol=1e-9)


def test_folds_not_exact_are_solved_alone(rng, monkeypatch):
    """Folds marked not exact take calibrate's own path and still equal each fold alone."""
    import handeye.calibration.leave_one_out as calibration_module
    from handeye.solvers.folds import Folds

    cap = simulate_capture(random_camera_poses(6, rng), rng, "eye_in_hand", NoiseModel())
    F, C = cap.T_base_flange, cap.T_cam_target
    real = calibration_module.leave_one_out

    def half_exact(*args, **kwargs):
        f = real(*args, **kwargs)
        return Folds(f.moments, f.extremes, np.arange(6) % 2 == 0)

    monkeypatch.setattr(calibration_module, "leave_one_out", half_exact)
    fast = calibrate_leave_one_out(F, C, "eye_in_hand", "horaud")
    for i in range(6):
        (X, Y), _ = _alone(F, C, "eye_in_hand", "horaud", i)
        assert np.abs(fast[i][0] - X).max() < EXACT and np.abs(fast[i][1] - Y).max() < EXACT
