"""All-pairs moments accumulated chunk by chunk: the same calibration in bounded memory."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import handeye.calibration.moments as moments_module
import handeye.solvers.streamed as streamed_module
from handeye.calibration import calibrate
from handeye.setup import Setup
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture
from handeye.solvers.motions import motions_from_poses
from handeye.solvers.registry import CLOSED_FORMS, MOMENT_FORMS
from handeye.solvers.streamed import _row_blocks, all_pair_moments

EXACT = 1e-9


def test_row_blocks_cover_every_pair_once():
    """The row blocks hold every pair i < j of n views exactly once, in triu order."""
    i, j = np.concatenate([np.stack(b, 1) for b in _row_blocks(9, 7)]).T
    ti, tj = np.triu_indices(9, k=1)
    assert np.array_equal(i, ti) and np.array_equal(j, tj)


def test_chunked_moments_equal_the_materialised_ones(rng, monkeypatch):
    """Moments summed over chunks of 10 motions equal those of all motions at once (1e-9)."""
    monkeypatch.setattr(streamed_module, "CHUNK_MOTIONS", 10)
    cap = simulate_capture(random_camera_poses(12, rng), rng, "eye_to_hand", NoiseModel())
    F, C = cap.T_base_flange, cap.T_cam_target
    funcs = {k: v for f in MOMENT_FORMS.values() for k, v in f.moments.items()}
    mo, (lo, hi) = all_pair_moments(F, C, Setup("eye_to_hand"), funcs)
    m = motions_from_poses(F, C, "eye_to_hand")
    for k, f in funcs.items():
        full = f(m.stacked)
        assert np.abs(mo[k] - full).max() < EXACT * max(1.0, np.abs(full).max()), k
    ang = 2 * np.arctan2(np.linalg.norm(m.qa[:, 1:], axis=1), m.qa[:, 0])
    assert np.isclose(lo, ang.min(), rtol=0, atol=1e-12)
    assert np.isclose(hi, ang.max(), rtol=0, atol=1e-12)


@pytest.mark.parametrize("method", CLOSED_FORMS)
def test_streamed_calibrate_equals_the_materialised_one(rng, monkeypatch, method):
    """Every closed form above the streaming size: X, Y, per-view residuals and warnings as
    with every motion formed (1e-9); the per-motion fields are empty."""
    cap = simulate_capture(random_camera_poses(10, rng), rng, "eye_in_hand", NoiseModel())
    F, C = cap.T_base_flange, cap.T_cam_target
    with warnings.catch_warnings(record=True) as w_full:
        warnings.simplefilter("always")
        full = calibrate(F, C, "eye_in_hand", method)
    monkeypatch.setattr(moments_module, "STREAM_MOTIONS", 20)
    monkeypatch.setattr(streamed_module, "CHUNK_MOTIONS", 8)
    with warnings.catch_warnings(record=True) as w_str:
        warnings.simplefilter("always")
        res = calibrate(F, C, "eye_in_hand", method)
    assert np.abs(res.X - full.X).max() < EXACT and np.abs(res.Y - full.Y).max() < EXACT
    assert np.allclose(res.trans_err_mm, full.trans_err_mm, rtol=0, atol=1e-9)
    assert abs(res.spread_mm - full.spread_mm) < 1e-9
    assert [str(w.message) for w in w_str] == [str(w.message) for w in w_full]
    assert res.warnings == full.warnings
    assert len(res.motions) == 0 and res.motion_rot_err_deg.size == 0
    assert res.diagnostics.n_motions == 45


def test_spread_pairs_are_n_log_n_distinct_pairs_touching_every_view():
    """spread_pairs(n): distinct pairs i < j, at most n ceil(log2 n) of them, each view in at
    least 2 log2(n) - 1 pairs, partners at every power-of-two distance."""
    from handeye.solvers.motions import spread_pairs

    for n in (5, 64, 1000):
        p = spread_pairs(n)
        L = int(np.ceil(np.log2(n)))
        assert (p[:, 0] < p[:, 1]).all() and len(np.unique(p, axis=0)) == len(p)
        assert len(p) <= n * L
        deg = np.bincount(p.ravel(), minlength=n)
        assert deg.min() >= min(n - 1, 2 * np.log2(n) - 1)


def test_spread_calibration_is_independent_of_view_order(rng):
    """pairs='spread' depends on the set of views only (the pairs follow the canonical order),
    and recovers X exactly on noise-free data."""
    cap = simulate_capture(
        random_camera_poses(40, rng), rng, "eye_in_hand", NoiseModel(0, 0, 0, 0)
    )
    F, C = cap.T_base_flange, cap.T_cam_target
    a = calibrate(F, C, "eye_in_hand", "park", "spread")
    perm = rng.permutation(40)
    b = calibrate(F[perm], C[perm], "eye_in_hand", "park", "spread")
    assert np.abs(a.X - b.X).max() < EXACT and np.abs(a.X - cap.X_true).max() < 1e-9
    noisy = simulate_capture(random_camera_poses(40, rng), rng, "eye_in_hand", NoiseModel())
    a = calibrate(noisy.T_base_flange, noisy.T_cam_target, "eye_in_hand", "park", "spread")
    b = calibrate(
        noisy.T_base_flange[perm], noisy.T_cam_target[perm], "eye_in_hand", "park", "spread"
    )
    assert np.abs(a.X - b.X).max() < 1e-12


def test_pipeline_pairing_switches_to_spread_with_a_note():
    """Below SPREAD_PAIRS_VIEWS the pipeline pairs all views silently; from it on, 'spread'
    with a note that gives both pair counts."""
    from handeye.pipeline.closed_forms import SPREAD_PAIRS_VIEWS, pairing

    assert pairing(SPREAD_PAIRS_VIEWS - 1) == ("all", None)
    pairs, note = pairing(SPREAD_PAIRS_VIEWS)
    n = SPREAD_PAIRS_VIEWS
    assert pairs == "spread"
    assert f"instead of all {n * (n - 1) // 2:,}" in note and "spread pairs" in note
