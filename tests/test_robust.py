"""Robust thresholds and the flagging of views that disagree with the others."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from handeye.geometry.se3 import exp_se3
from handeye.io import Dataset
from handeye.pipeline import ViewResidual, flag_inconsistent_views, run_pipeline
from handeye.robust import robust_threshold
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture


def test_robust_threshold_rule():
    """threshold = max(floor, ratio * median, median + k * 1.4826 * MAD), computed by hand."""
    v = np.array([1.0, 1.1, 0.9, 1.0, 1.2, 5.0])
    med = np.median(v)
    mad = np.median(np.abs(v - med))
    r = robust_threshold(v, k=3.0)
    assert r.median == pytest.approx(med) and r.mad == pytest.approx(mad)
    assert r.threshold == pytest.approx(med + 3.0 * 1.4826 * mad)
    assert robust_threshold(v, k=3.0, ratio=2.0).threshold == pytest.approx(2.0 * med)
    assert robust_threshold(v, k=3.0, floor=10.0).threshold == 10.0


def test_flags_only_the_view_that_stands_out():
    """With images the chain reprojection RMSE decides; one view far above the rest is named."""
    rng = np.random.default_rng(0)
    px = rng.uniform(0.8, 1.2, 12)
    px[7] = 4.0
    views = [
        ViewResidual(f"{i}.png", f"{i}.png", 0.0, 0.0, chain_rmse_px=x) for i, x in enumerate(px)
    ]
    out = flag_inconsistent_views(views, with_px=True)
    assert list(out) == ["7.png"]
    assert out["7.png"].startswith("reprojection RMSE through the robot chain 4 px > limit")
    assert "kept: check this view's robot pose and image" in out["7.png"]
    assert flag_inconsistent_views(views[:4], with_px=True) == {}  # too few views to judge


def test_pipeline_names_a_corrupted_robot_pose(tmp_path: Path):
    """A pose-only capture with one robot pose off by 15 mm: that view, and only it, is suspect,
    and it stays in the calibration."""
    rng = np.random.default_rng(3)
    cap = simulate_capture(random_camera_poses(14, rng), rng, "eye_in_hand", NoiseModel())
    F = cap.T_base_flange.copy()
    F[5] = F[5] @ exp_se3([0, 0, 0, 0.015, 0, 0])
    names = [f"view{i:02d}" for i in range(14)]
    ds = Dataset(
        name="corrupt",
        setup="eye_in_hand",
        T_base_flange=F,
        T_cam_target=cap.T_cam_target,
        image_paths=None,
        view_names=names,
        camera=None,
        target=None,
        source=tmp_path,
    )
    result = run_pipeline(ds, heldout=False)
    assert [f for f, _ in result.suspects] == ["view05"]
    assert "deviation of the constant transform" in result.suspects[0][1]
    assert len(result.view_names) == 14 and result.skipped == []
    assert result.views[5].suspect and not result.views[4].suspect


def test_pipeline_gathers_solver_warnings_into_notes(tmp_path: Path, recwarn):
    """Soft solver warnings (Andreff's repair on a star plan) become one note each, with how
    often they arose over methods and folds, instead of a warning per call."""
    from handeye.planning import plan_star

    rng = np.random.default_rng(1)
    cap = simulate_capture(plan_star(10, 0.06, 0.38), rng, "eye_in_hand", NoiseModel())
    ds = Dataset(
        name="star",
        setup="eye_in_hand",
        T_base_flange=cap.T_base_flange,
        T_cam_target=cap.T_cam_target,
        image_paths=None,
        view_names=[f"v{i}" for i in range(10)],
        camera=None,
        target=None,
        source=tmp_path,
    )
    result = run_pipeline(ds)
    andreff = [n for n in result.notes if n.startswith("andreff: the joint linear system")]
    assert len(andreff) == 1 and "reported" in andreff[0]
    assert not [w for w in recwarn if "joint linear system" in str(w.message)]


def test_pipeline_notes_a_setup_mix_up(tmp_path: Path):
    """Eye-in-hand poses calibrated as eye-to-hand: a note says the other setup fits far better;
    the right setup gets no such note."""
    rng = np.random.default_rng(0)
    cap = simulate_capture(random_camera_poses(12, rng), rng, "eye_in_hand", NoiseModel())
    for setup, expect in (("eye_in_hand", False), ("eye_to_hand", True)):
        ds = Dataset(
            name="x",
            setup=setup,
            T_base_flange=cap.T_base_flange,
            T_cam_target=cap.T_cam_target,
            image_paths=None,
            view_names=[f"v{i}" for i in range(12)],
            camera=None,
            target=None,
            source=tmp_path,
        )
        notes = run_pipeline(ds, heldout=False).notes
        hits = [n for n in notes if n.startswith("setup check: these poses fit eye_in_hand")]
        assert bool(hits) is expect
