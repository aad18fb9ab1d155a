"""A symmetric board's orientation per view from the robot poses: the rotation-angle test, the
closed-form tie-break where the angles cannot decide, and the views nothing can decide."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from render import centred_pose, render

from handeye.geometry.se3 import invert
from handeye.io.dataset import Dataset
from handeye.pipeline.detection import detect
from handeye.simulation.measure import perturb_pose
from handeye.vision import Chessboard
from handeye.vision.orientation import closing_scores, orientations_from_robot

SYM = Chessboard(6, 8, 0.03)  # rows + cols even: 180-degree symmetric
S = SYM.symmetries()
X_TRUE = np.eye(4)  # T_flange_cam (eye-in-hand) or T_base_cam (eye-to-hand)
X_TRUE[:3, :3] = cv2.Rodrigues(np.array([0.2, -0.1, 0.3]))[0]
X_TRUE[:3, 3] = [0.03, -0.02, 0.05]
Y_TRUE = np.eye(4)  # T_base_target or T_flange_target
Y_TRUE[:3, 3] = [0.5, 0.1, 0.0]
#: Views 0, 1, 4 share one rotation (1 a half turn about the normal, 4 closer); 2 and 3 tilt
#: elsewhere; view 5 is a quarter turn from 0, 1 and 4, so its rotation angles to them are the
#: same under both flips and the median angle test cannot decide it.
QUARTER = [(10, 5, 0, 0.65), (10, 5, 180, 0.65), (-15, 20, 30, 0.6), (20, -10, -40, 0.7)]
QUARTER += [(10, 5, 0, 0.55), (10, 5, 90, 0.65)]
#: Every motion about the board's normal: nothing fixes X, so view 2 cannot be decided.
ONE_AXIS = [(10, 5, 0, 0.65), (10, 5, 180, 0.65), (10, 5, 90, 0.65)]


def _capture(views, setup, rng, flips, noise=(0.0, 0.0)):
    """(flipped T_cam_target, T_base_flange, true T_cam_target) of the views, with Gaussian
    noise (deg, mm per axis) on both poses."""
    truth = np.array([centred_pose(SYM, *v) for v in views])
    if setup == "eye_in_hand":
        F = Y_TRUE @ invert(truth) @ invert(X_TRUE)
    else:
        F = X_TRUE @ truth @ invert(Y_TRUE)
    C = np.array([t @ np.linalg.inv(S[f]) for t, f in zip(truth, flips, strict=True)])
    return perturb_pose(C, *noise, rng), perturb_pose(F, noise[0] / 5, noise[1] / 5, rng), truth


def _angle_deg(T_a, T_b):
    """Rotation angle between two poses, degrees."""
    R = T_a[:3, :3].T @ T_b[:3, :3]
    return np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)))


def _right(res, C, truth):
    """Views whose chosen pose equals the truth (to 1 deg) in the target frame view 0 fixes."""
    chosen = {j: C[j] @ np.linalg.inv(S[k]) for j, k in res.choice.items()}
    G = invert(truth[0]) @ chosen[0]  # the frame view 0 fixes, relative to the true one
    return [j for j, T in chosen.items() if _angle_deg(truth[j] @ G, T) < 1.0]


@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
@pytest.mark.parametrize("flips", [[0, 0, 0, 0, 0, 0], [1, 0, 1, 1, 0, 1], [0, 1, 0, 0, 1, 0]])
def test_quarter_turn_is_decided_by_the_closed_form(setup, flips, rng):
    """With noisy poses, the view the angle test cannot decide (a quarter turn) is decided by
    the closed-form consistency, in the true orientation, for either setup and any flips."""
    C, F, truth = _capture(QUARTER, setup, rng, flips, noise=(0.1, 0.5))
    angles_only = orientations_from_robot(C, S, F)
    assert sorted(angles_only.choice) == [0, 1, 2, 3, 4]
    assert "cannot tell" in angles_only.reasons[5] and "needs the setup" in angles_only.reasons[5]
    res = orientations_from_robot(C, S, F, setup)
    assert res.reasons == {} and res.how[5] == "closed form"
    assert _right(res, C, truth) == list(range(6))


def test_motions_about_one_axis_leave_the_view_out_with_the_remedy(rng):
    """Every motion about the board normal: both flips of the quarter-turn view fit some X, so
    it is left out, the reason saying so and naming the remedy."""
    C, F, truth = _capture(ONE_AXIS, "eye_in_hand", rng, [0, 1, 0], noise=(0.05, 0.2))
    res = orientations_from_robot(C, S, F, "eye_in_hand")
    assert sorted(res.choice) == [0, 1] and _right(res, C, truth) == [0, 1]
    reason = res.reasons[2]
    assert reason.startswith("ambiguous orientation: the robot poses cannot tell")
    assert "closed form (Shah) closes within" in reason
    assert "rotate the hand about other axes" in reason and "a ChArUco board" in reason


def test_closing_scores_are_zero_for_the_truth_and_large_for_the_flip(rng):
    """Exact data: the true pose of a new view closes the chain (score ~ 0 deg: below 1e-4 deg,
    Shah's eigen-solve leaves ~1e-6 deg of round-off with numpy 2.5), the flipped one misses by
    tens of degrees, for both setups."""
    for setup in ("eye_in_hand", "eye_to_hand"):
        _, F, truth = _capture(QUARTER, setup, rng, [0] * 6)
        cands = np.array([truth[5], truth[5] @ np.linalg.inv(S[1])])
        scores = closing_scores(truth[:5], F[:5], cands, F[5], setup)
        assert scores[0] < 1e-4 and scores[1] > 30.0


def test_a_robot_pose_that_fits_no_orientation_is_named(rng):
    """A view whose robot pose belongs elsewhere keeps the 'belong together' reason; the
    closed form is not asked to break a tie that is not there."""
    C, F, _ = _capture(QUARTER[:5], "eye_in_hand", rng, [0] * 5)
    F[4] = F[4] @ np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]], float)
    res = orientations_from_robot(C, S, F, "eye_in_hand")
    assert list(res.reasons) == [4] and "belong together" in res.reasons[4]


@pytest.mark.slow
def test_rendered_quarter_turn_kept_by_the_detection_stage(tmp_path, K_synth):
    """Rendered images of the quarter-turn capture through the pipeline's detection stage:
    every view kept (the setup reaches the closed-form test) in the true orientation."""
    files = []
    for k, v in enumerate(QUARTER):
        f = tmp_path / f"{k:02d}.png"
        cv2.imwrite(str(f), render(SYM, centred_pose(SYM, *v), K_synth))
        files.append(f)
    _, F, truth = _capture(QUARTER, "eye_in_hand", np.random.default_rng(0), [0] * 6)
    ds = Dataset(
        name="quarter",
        setup="eye_in_hand",
        T_base_flange=F,
        T_cam_target=None,
        image_paths=files,
        view_names=[f.stem for f in files],
        camera={"K": K_synth, "dist": np.zeros(5)},
        target={"type": "chessboard", "rows": 6, "cols": 8, "square_m": 0.03},
        source=tmp_path,
    )
    vs = detect(ds, "given", None)
    assert vs.skipped == [] and len(vs.kept) == 6
    G = invert(truth[0]) @ vs.T_cam_target[0]
    for T_est, T in zip(vs.T_cam_target, truth, strict=True):
        assert _angle_deg(T @ G, T_est) < 0.5
