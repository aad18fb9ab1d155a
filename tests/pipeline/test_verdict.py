"""The verdict: levels from the 95 % bounds against the tolerances, suspects, unknown."""

import numpy as np

from handeye.calibration.uncertainty import Uncertainty
from handeye.pipeline.verdict import TOLERANCES, judge


def _u(mm: float, deg: float) -> Uncertainty:
    """An isotropic uncertainty whose 95 % bounds are about mm and deg."""
    k = 2.7955  # sqrt(chi2_3(0.95))
    s_r, s_t = np.radians(deg / k), mm / k / 1e3
    return Uncertainty(np.diag([s_r**2] * 3 + [s_t**2] * 3), "ml")


def test_levels_follow_the_tolerances():
    """Within good: good; within usable: usable; beyond: do not use, naming the worse part."""
    g_mm, g_deg = TOLERANCES["good"]
    assert judge(_u(0.5 * g_mm, 0.5 * g_deg)).level == "good"
    v = judge(_u(3 * g_mm, 0.5 * g_deg))
    assert v.level == "usable" and "add views" in v.reason
    v = judge(_u(100.0, 0.1))
    assert v.level == "do not use" and "translation is beyond" in v.reason
    assert "known to +-100." in v.reason or "known to +-99." in v.reason


def test_suspects_cap_at_usable_and_unknown_is_do_not_use():
    """Suspect views make a good result usable; no uncertainty means do not use."""
    g_mm, g_deg = TOLERANCES["good"]
    v = judge(_u(0.5 * g_mm, 0.5 * g_deg), n_suspects=2)
    assert v.level == "usable" and "2 view(s) disagree" in v.reason
    assert judge(None).level == "do not use" and not judge(None).good


def test_a_tiny_bound_never_prints_as_zero():
    """An exact-robot capture's bounds of a few micrometres print with two significant digits,
    not as +-0.00 mm."""
    v = judge(_u(0.004, 0.0003))
    assert "+-0.004 mm" in v.reason and "+-0.0003 deg" in v.reason
    assert "+-0.00 mm" not in v.reason and "+-0.000 deg" not in v.reason


def test_a_scale_error_the_data_show_is_do_not_use_with_its_advice():
    """Camera translations 14 % short of the robot's (a board printed larger than stated):
    the check on the chosen X names the factor and the target size that would fit, the
    verdict is "do not use" whatever the bounds, and correct translations pass."""
    from handeye.pipeline.checks import scale_error
    from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture

    rng = np.random.default_rng(11)
    cap = simulate_capture(random_camera_poses(12, rng), rng, "eye_in_hand", NoiseModel())
    target = {"type": "chessboard", "rows": 6, "cols": 9, "square_m": 0.0236}
    F, X = cap.T_base_flange, cap.X_true
    assert scale_error(F, cap.T_cam_target, "eye_in_hand", X, target) is None
    C = cap.T_cam_target.copy()
    C[:, :3, 3] /= 1.144
    msg = scale_error(F, C, "eye_in_hand", X, target)
    assert msg is not None and "scaling them by 1.14" in msg
    assert "square size looks 1.14x the given 23.6 mm: the robot's motion says 27.0 +- " in msg
    assert "square_m: 0.027 would fit the robot" in msg
    pose_only = scale_error(F, C, "eye_in_hand", X, None)
    assert pose_only is not None and "length units" in pose_only
    g_mm, g_deg = TOLERANCES["good"]
    v = judge(_u(0.5 * g_mm, 0.5 * g_deg), model_error=msg)
    assert v.level == "do not use" and v.reason.endswith(msg)
    assert "only if the data hold no scale error" in v.reason


def test_too_few_views_names_why_the_others_were_left_out():
    """The refusal of a set with 2 usable views says what happened to the rest: the two
    commonest reasons, each with a file, bounded in length."""
    import pytest

    from handeye.errors import HandEyeError
    from handeye.pipeline.checks import check_poses

    F = np.tile(np.eye(4), (2, 1, 1))
    found = "detection failed: only {} ChArUco corners found"
    skipped = [(f"img_{i:03d}.png", found.format(i % 2)) for i in range(27)]
    skipped.append(("img_030.png", "pose not determined: " + "x" * 300))
    with pytest.raises(HandEyeError) as e:
        check_poses(F, F, "doosan", skipped)
    msg = str(e.value)
    assert msg.startswith("doosan: 2 usable views, need at least 3; 28 left out (27 like ")
    assert "img_030.png: pose not determined" in msg and len(msg) < 400 and "\n" not in msg


def test_a_setup_mix_up_is_not_to_be_used_and_says_why():
    """The setup check's note makes the verdict "do not use" however small the bounds, and the
    advice is to check the setup, not to add views."""
    note = (
        "setup check: these poses fit eye_to_hand far better than eye_in_hand (Park's closing "
        "spread 0.1 mm / 0.01 deg against the best 20 mm / 2 deg here); is the setup right?"
    )
    g_mm, g_deg = TOLERANCES["good"]
    v = judge(_u(0.5 * g_mm, 0.5 * g_deg), wrong_setup=note)
    assert v.level == "do not use" and "add views" not in v.reason
    assert v.reason.endswith(
        "but these poses fit eye_to_hand far better than eye_in_hand (Park's closing spread 0.1 "
        "mm / 0.01 deg against the best 20 mm / 2 deg here): check --setup"
    )
