"""Calibrated suspect flags: false-alarm and detection rates on simulated captures."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import handeye
from handeye.calibration.view_noise import flag_deviations
from handeye.geometry.se3 import make_transform
from handeye.setup import Setup
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture


def _flags(F, C):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", handeye.HandEyeWarning)
        r = handeye.calibrate(F, C, method="park")
    return flag_deviations(F, r.X, C, Setup.EYE_IN_HAND)


def _rates(n: int, seeds: range) -> tuple[float, float]:
    """(false-alarm rate per view on clean captures, rate of flagging one view moved to a
    translation deviation 5 robust SD (1.4826 MAD) above the median of the clean capture's)."""
    flagged = total = hits = 0
    for s in seeds:
        rng = np.random.default_rng(s)
        cap = simulate_capture(random_camera_poses(n, rng), rng, noise=NoiseModel())
        F, C = cap.T_base_flange, cap.T_cam_target
        clean = _flags(F, C)
        flagged += len(clean.reasons())
        total += n
        vals = clean.trans_dev_mm
        med = np.median(vals)
        target = med + 5.0 * 1.4826 * np.median(np.abs(vals - med))
        i = int(rng.integers(n))
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        mag, F2 = target, F.copy()
        for _ in range(5):
            F2[i] = make_transform(np.eye(3), 1e-3 * mag * u) @ F[i]
            mag *= target / _flags(F2, C).trans_dev_mm[i]
        hits += i in _flags(F2, C).reasons()
    return flagged / total, hits / len(seeds)


def test_flag_rates_on_nineteen_view_captures():
    """19-view captures: the measured rates hold on these 20 seeds (false alarms 1.05 %: <= 1.5 %;
    a view 5 robust SD out flagged in 55 %: >= 45 %; the benchmark's 40 seeds give 0.8 % and
    72.5 %)."""
    fa, det = _rates(19, range(20))
    assert fa <= 0.015, fa
    assert det >= 0.45, det


@pytest.mark.slow
def test_flag_rates_on_forty_view_captures():
    """40-view captures: the measured rates hold (false alarms 0.6 %: <= 1.2 % here; a 5-sigma
    view flagged 92.5 %: >= 85 % here)."""
    fa, det = _rates(40, range(100, 120))
    assert fa <= 0.012, fa
    assert det >= 0.85, det
