"""Robust thresholds and the flagging of views that disagree with the others."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import handeye
from handeye.errors import DatasetError
from handeye.geometry.se3 import exp_se3
from handeye.io import Dataset
from handeye.pipeline import ViewResidual, flag_inconsistent_views, run_pipeline
from handeye.setup import Setup
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture
from handeye.vision.robust import robust_threshold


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


def test_flags_only_the_view_beyond_its_own_limit():
    """A view is named when a deviation exceeds that view's own limit, with both numbers; views
    without limits (not judged) are never named."""
    rng = np.random.default_rng(0)
    mm = rng.uniform(0.5, 1.0, 12)
    lim = rng.uniform(2.0, 4.0, 12)
    mm[7] = lim[7] + 0.5
    views = [
        ViewResidual(f"{i}.png", f"{i}.png", 0.01, x, limit_rot_deg=0.1, limit_trans_mm=y)
        for i, (x, y) in enumerate(zip(mm, lim, strict=True))
    ]
    out = flag_inconsistent_views(views, with_px=True)
    assert list(out) == ["7.png"]
    assert out["7.png"].startswith(
        f"deviation of the constant transform {mm[7]:.3g} mm > {lim[7]:.3g} mm (this view's limit"
    )
    assert "kept: check this view's robot pose and image" in out["7.png"]
    unjudged = [ViewResidual(v.name, v.file, 0.01, v.spread_trans_mm) for v in views]
    assert flag_inconsistent_views(unjudged, with_px=True) == {}


@pytest.mark.slow  # a pipeline run end to end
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
    result = run_pipeline(ds, heldout=False, robust="none")
    assert [f for f, _ in result.suspects] == ["view05"]
    assert "deviation of the constant transform" in result.suspects[0][1]
    assert len(result.view_names) == 14 and result.skipped == []
    assert result.views[5].suspect and not result.views[4].suspect


@pytest.mark.slow  # a pipeline run end to end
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


def test_repeated_soft_warnings_become_one_note_with_their_count():
    """The quick loop's check of the notes (no pipeline run): soft warnings of one kind (the
    text before its parenthesis) become one note with their count, a single one stays as it is,
    the result checks' warnings are dropped, other warnings are raised again."""
    import warnings

    from handeye.errors import HandEyeWarning, ResultCheckWarning
    from handeye.pipeline.checks import warnings_as_notes

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for k in range(3):
            warnings.warn(f"andreff: the joint linear system (fold {k})", HandEyeWarning, 1)
        warnings.warn("only 4 views (at least 6 advised)", HandEyeWarning, 1)
        warnings.warn("suspect views (kept): view 3", ResultCheckWarning, 1)
        warnings.warn("not ours", UserWarning, 1)
    with pytest.warns(UserWarning, match="not ours"):
        notes = warnings_as_notes(caught)
    assert notes == [
        "andreff: the joint linear system (fold 0) [reported 3 times over the methods and "
        "held-out folds]",
        "only 4 views (at least 6 advised)",
    ]


def test_setup_check_names_the_other_setup_without_its_warnings():
    """The quick loop's check of the setup check (no pipeline run): eye-in-hand poses stated as
    eye-to-hand get the note, the right setup none, and neither call warns."""
    import warnings

    from handeye.calibration import calibrate
    from handeye.pipeline.checks import check_setup_fits
    from handeye.pipeline.records import MethodResult
    from handeye.setup import Setup

    rng = np.random.default_rng(0)
    cap = simulate_capture(random_camera_poses(12, rng), rng, "eye_in_hand", NoiseModel())
    F, C = cap.T_base_flange, cap.T_cam_target
    notes = {}
    for setup in ("eye_in_hand", "eye_to_hand"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", handeye.HandEyeWarning)
            r = calibrate(F, C, setup, "park")
        results = {"park": MethodResult("park", r.X, r.Y, r.spread_mm, r.spread_deg)}
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            notes[setup] = check_setup_fits(F, C, Setup(setup), results)
    assert notes["eye_in_hand"] is None
    assert notes["eye_to_hand"].startswith("setup check: these poses fit eye_in_hand far better")


def _mixed_up(tmp_path: Path, setup: str) -> Dataset:
    """Eye-in-hand poses (12 views, Gaussian pose noise) stated as ``setup``."""
    rng = np.random.default_rng(0)
    cap = simulate_capture(random_camera_poses(12, rng), rng, "eye_in_hand", NoiseModel())
    return Dataset(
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


@pytest.mark.slow  # a pipeline run end to end
def test_pipeline_notes_a_setup_mix_up(tmp_path: Path):
    """Eye-in-hand poses calibrated as eye-to-hand on all views: a note says the other setup fits
    far better; the right setup gets no such note."""
    for setup, expect in (("eye_in_hand", False), ("eye_to_hand", True)):
        result = run_pipeline(_mixed_up(tmp_path, setup), heldout=False, robust="none")
        fit = "setup check: these poses fit eye_in_hand"
        hits = [n for n in result.notes if n.startswith(fit)]
        assert bool(hits) is expect
        # The verdict says so too: not to use it, and to check the setup (not to add views).
        if expect:
            v = result.verdict
            assert v.level == "do not use" and v.reason.endswith(": check --setup")
            assert "these poses fit eye_in_hand far better than eye_to_hand" in v.reason


@pytest.mark.slow  # a pipeline run end to end
def test_pipeline_refuses_an_implausible_x_naming_the_setup(tmp_path: Path):
    """With the robust stage the wrong setup's X puts the board beyond a mount's reach:
    the refusal names both readings that fit: the other setup, and the camera table inverted
    (the same model with target and camera swapping roles)."""
    with pytest.raises(DatasetError) as info:
        run_pipeline(_mixed_up(tmp_path, "eye_to_hand"), heldout=False, robust="ransac")
    message = str(info.value)
    setup = message.index("the setup looks wrong: these poses fit eye_in_hand: as eye_in_hand")
    # Both readings fit as well (the same model): the setup, the commoner mix-up, comes first,
    # and the inversion's hint says what it means for files without pose tables.
    assert setup < message.index("the camera pose table looks inverted: inverted")
    assert "a capture tool's file or a bag: its transforms looked up the other way" in message
    assert "\n" not in message


def _pose_only(tmp_path: Path, F, C, name="robust"):
    return Dataset(
        name=name,
        setup="eye_in_hand",
        T_base_flange=F,
        T_cam_target=C,
        image_paths=None,
        view_names=[f"view{i:02d}" for i in range(len(F))],
        camera=None,
        target=None,
        source=tmp_path,
    )


@pytest.mark.slow  # a pipeline run end to end
def test_pipeline_robust_stage_leaves_out_a_bad_robot_pose(tmp_path: Path):
    """The robust stage (the default) leaves the corrupted view out, with its residual, and
    says so; with robust="none" the view is kept and named as a suspect."""
    rng = np.random.default_rng(3)
    cap = simulate_capture(random_camera_poses(14, rng), rng, "eye_in_hand", NoiseModel())
    F = cap.T_base_flange.copy()
    F[5] = F[5] @ exp_se3([0, 0, 0, 0.015, 0, 0])
    kept = run_pipeline(_pose_only(tmp_path, F, cap.T_cam_target), heldout=False, robust="none")
    assert kept.skipped == [] and "view05" in [f for f, _ in kept.suspects]
    result = run_pipeline(_pose_only(tmp_path, F, cap.T_cam_target), heldout=False)
    assert [f for f, _ in result.skipped] == ["view05"]
    assert "robust (ransac): left out" in result.skipped[0][1]
    assert len(result.view_names) == 13 and "view05" not in result.view_names
    assert any("kept 13 of 14 views" in n for n in result.notes)


@pytest.mark.slow  # a pipeline run end to end
def test_pipeline_robust_changes_nothing_on_clean_data(tmp_path: Path):
    """Without outliers the robust stage keeps every view and X is bitwise the non-robust X."""
    rng = np.random.default_rng(8)
    cap = simulate_capture(random_camera_poses(12, rng), rng, "eye_in_hand", NoiseModel())
    ds = _pose_only(tmp_path, cap.T_base_flange, cap.T_cam_target)
    a = run_pipeline(ds, heldout=False, refiners=())
    b = run_pipeline(ds, heldout=False, refiners=(), robust="none")
    assert a.skipped == [] and np.array_equal(a.X, b.X)


def test_pipeline_rejects_unknown_robust_mode(tmp_path: Path):
    """An unknown robust mode is a one-line InvalidArgumentError."""
    rng = np.random.default_rng(8)
    cap = simulate_capture(random_camera_poses(6, rng), rng, "eye_in_hand", NoiseModel())
    with pytest.raises(handeye.InvalidArgumentError, match="robust: expected one of"):
        run_pipeline(_pose_only(tmp_path, cap.T_base_flange, cap.T_cam_target), robust="yes")


@pytest.mark.slow  # a pipeline run end to end
def test_setup_check_keeps_the_other_setups_warnings_out_of_the_notes(tmp_path: Path):
    """The setup check calibrates the other setup only to compare spreads: its soft warnings
    (here the unknown-scale hint that eye-to-hand translations of eye-in-hand data raise) do
    not reach the notes of a clean eye-in-hand run."""
    notes = run_pipeline(_mixed_up(tmp_path, "eye_in_hand"), heldout=False).notes
    assert not [n for n in notes if "better after scaling" in n], notes


@pytest.mark.slow  # pipeline runs end to end
def test_robust_default_equals_none_when_nothing_is_left_out(tmp_path: Path):
    """A clean capture with the default refiners (ML included): the robust default leaves
    nothing out and its answer is bitwise that of robust="none" (it used to switch the
    refiners to a Cauchy loss, which moved X)."""
    rng = np.random.default_rng(8)
    cap = simulate_capture(random_camera_poses(12, rng), rng, "eye_in_hand", NoiseModel())
    ds = _pose_only(tmp_path, cap.T_base_flange, cap.T_cam_target)
    a = run_pipeline(ds, heldout=False)
    b = run_pipeline(ds, heldout=False, robust="none")
    assert a.skipped == [] and a.method == b.method and np.array_equal(a.X, b.X)
    assert all(np.array_equal(a.methods[k].X, b.methods[k].X) for k in a.methods)


def test_confirmation_keeps_a_tail_the_final_noise_explains_and_drops_a_gross_error(tmp_path):
    """The screening's proposal is judged against the ML fit's noise: the three views farthest
    off in a capture with a noisy robot (0.05 deg / 0.5 mm) are kept; a view 40 mm off is
    left out, with its score against that noise."""
    from handeye.pipeline.inputs import load_inputs
    from handeye.pipeline.robust_stage import _confirm

    rng = np.random.default_rng(4)
    noise = NoiseModel(0.02, 0.2, 0.05, 0.5)
    cap = simulate_capture(random_camera_poses(16, rng), rng, "eye_in_hand", noise)
    inputs = load_inputs(
        _pose_only(tmp_path, cap.T_base_flange, cap.T_cam_target), "auto", 0, None
    )
    r = handeye.calibrate(cap.T_base_flange, cap.T_cam_target, method="park")
    proposed = np.ones(16, dtype=bool)
    proposed[np.argsort(r.trans_err_mm)[-3:]] = False
    kept = _confirm(inputs, Setup.EYE_IN_HAND, proposed)
    assert kept is not None and kept.inliers.all()
    F = cap.T_base_flange.copy()
    F[9] = F[9] @ exp_se3([0, 0, 0, 0.04, 0, 0])
    bad = load_inputs(_pose_only(tmp_path, F, cap.T_cam_target), "auto", 0, None)
    proposed = np.ones(16, dtype=bool)
    proposed[[9, 3]] = False  # the gross error and a good view
    out = _confirm(bad, Setup.EYE_IN_HAND, proposed)
    assert out is not None and np.flatnonzero(~out.inliers).tolist() == [9]
    assert out.p_value[9] < 1e-6 and "robot rotation" in out.noise
