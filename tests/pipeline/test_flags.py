"""Calibrated suspect flags: false-alarm and detection rates on simulated captures."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import handeye
from handeye.geometry.se3 import make_transform
from handeye.pipeline import ViewResidual, flag_inconsistent_views
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture


def _views(F, C):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", handeye.HandEyeWarning)
        r = handeye.calibrate(F, C, method="park")
    return [
        ViewResidual(f"v{i}", None, float(a), float(d))
        for i, (a, d) in enumerate(zip(r.rot_err_deg, r.trans_err_mm, strict=True))
    ]


def _rates(n: int, seeds: range) -> tuple[float, float]:
    """(false-alarm rate per view on clean captures, rate of flagging one view moved to a
    translation deviation 5 robust SD above the median)."""
    flagged = total = hits = 0
    for s in seeds:
        rng = np.random.default_rng(s)
        cap = simulate_capture(random_camera_poses(n, rng), rng, noise=NoiseModel())
        F, C = cap.T_base_flange, cap.T_cam_target
        views = _views(F, C)
        flagged += len(flag_inconsistent_views(views, with_px=False))
        total += n
        vals = np.array([v.spread_trans_mm for v in views])
        med = np.median(vals)
        target = med + 5.0 * 1.4826 * np.median(np.abs(vals - med))
        i = int(rng.integers(n))
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        mag, F2 = target, F.copy()
        for _ in range(5):
            F2[i] = make_transform(np.eye(3), 1e-3 * mag * u) @ F[i]
            mag *= target / _views(F2, C)[i].spread_trans_mm
        hits += f"v{i}" in flag_inconsistent_views(_views(F2, C), with_px=False)
    return flagged / total, hits / len(seeds)


def test_flag_rates_on_forty_view_captures():
    """40-view captures: at most 1 % of clean views flagged, a 5-sigma view flagged >= 90 %."""
    fa, det = _rates(40, range(20))
    assert fa <= 0.01, fa
    assert det >= 0.90, det


@pytest.mark.slow
def test_flag_rates_on_nineteen_view_captures():
    """19-view captures: the measured rates hold (false alarms <= 2 %, detection >= 70 %)."""
    fa, det = _rates(19, range(100, 130))
    assert fa <= 0.02, fa
    assert det >= 0.70, det
