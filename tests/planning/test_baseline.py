"""The random baseline (scheme one) and its pinhole visibility test."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from handeye.errors import HandEyeError
from handeye.geometry.se3 import invert
from handeye.planning import PinholeCamera, board_in_view, plan_star, random_baseline
from handeye.simulation import look_at


def test_projection_matches_opencv(rng):
    """PinholeCamera.project equals cv2.projectPoints without distortion."""
    cam = PinholeCamera(640, 480, 500.0, 520.0, 310.0, 250.0)
    p = rng.uniform([-0.2, -0.2, 0.3], [0.2, 0.2, 0.8], (30, 3))
    K = np.array([[500.0, 0, 310.0], [0, 520.0, 250.0], [0, 0, 1]])
    uv, _ = cv2.projectPoints(p, np.zeros(3), np.zeros(3), K, None)
    np.testing.assert_allclose(cam.project(p), uv[:, 0], atol=1e-9)


def test_board_in_view_cases():
    """Straight above: visible; too close: corners leave the image; behind: not visible."""
    T = look_at(np.array([[0, 0, 0.4], [0, 0, 0.05], [0.0, 0.0, -0.4]]))
    # The third camera sits below the board looking up at it: the board is in front of it
    # but we flip it to look away from the board to get a camera facing away.
    away = T[2].copy()
    away[:3, 2] *= -1
    away[:3, 1] *= -1
    T[2] = away
    np.testing.assert_array_equal(board_in_view(T), [True, False, False])


def test_star_plan_sees_the_board():
    """The paper's plan (|Pc| = 0.38 m, r = 0.06 m) sees a 0.2 x 0.15 m board in every view."""
    assert board_in_view(plan_star(19, 0.06, 0.38, 6)).all()


def test_random_baseline_is_seeded_visible_and_in_range():
    """Same seed, same poses; every pose sees the board; distances lie in the stated range."""
    a = random_baseline(19, np.random.default_rng(3), 0.38)
    b = random_baseline(19, np.random.default_rng(3), 0.38)
    np.testing.assert_array_equal(a, b)
    assert a.shape == (19, 4, 4) and board_in_view(a).all()
    # Distance to the aim point (on the board plane, within 2 cm of the centre).
    z = a[:, :3, 2]
    t = -a[:, 2, 3] / z[:, 2]  # ray parameter where the optical axis meets z = 0
    aim = a[:, :3, 3] + t[:, None] * z
    assert np.all(np.abs(aim[:, :2]) <= 0.02 + 1e-12)
    assert np.all((t >= 0.8 * 0.38 - 1e-12) & (t <= 1.2 * 0.38 + 1e-12))
    c = random_baseline(19, np.random.default_rng(4), 0.38)
    assert not np.allclose(a, c)


def test_random_baseline_tilt_limit():
    """Viewing directions stay within max_tilt_deg of the board normal."""
    T = random_baseline(50, np.random.default_rng(0), 0.5, max_tilt_deg=20.0)
    cam_dir = -T[:, :3, 2]  # from the aim point towards the camera
    tilt = np.degrees(np.arccos(np.clip(cam_dir[:, 2], -1, 1)))
    assert tilt.max() <= 20.0 + 1e-9
    # All cameras are in front of the board (positive z in the board frame).
    assert np.all(invert(T)[:, 2, 3] > 0)


def test_random_baseline_errors():
    """An impossible visibility request and bad parameters raise with their message."""
    with pytest.raises(HandEyeError, match=r"only 0 of 3 poses see the whole 2 x 2 m board"):
        random_baseline(3, np.random.default_rng(0), 0.38, board_size_m=(2.0, 2.0), max_draws=200)
    with pytest.raises(HandEyeError, match="n: expected a positive integer"):
        random_baseline(0, np.random.default_rng(0))
    with pytest.raises(HandEyeError, match=r"distance_spread: expected a value in \[0, 1\)"):
        random_baseline(3, np.random.default_rng(0), distance_spread=1.5)


@pytest.mark.parametrize("name", ["wide", "narrow", "narrow-roll"])
def test_named_baselines_keep_their_tilt_and_roll_limits(name):
    """Each named baseline's views stay within its tilt limit, and their roll (the camera x
    axis against look_at's, about the optical axis) within its roll limit; narrow has none."""
    from handeye.planning import RANDOM_BASELINES

    lim = RANDOM_BASELINES[name]
    T = random_baseline(60, np.random.default_rng(5), 0.38, **lim)
    z, x = T[:, :3, 2], T[:, :3, 0]
    tilt = np.degrees(np.arccos(np.clip(-z[:, 2], -1, 1)))
    x_ref = np.cross([0.0, 1.0, 0.0], z)
    x_ref /= np.linalg.norm(x_ref, axis=1, keepdims=True)
    roll = np.degrees(np.arctan2(np.einsum("ij,ij->i", np.cross(x_ref, x), z),
                                 np.einsum("ij,ij->i", x_ref, x)))  # fmt: skip
    assert tilt.max() <= lim["max_tilt_deg"] + 1e-9
    assert np.abs(roll).max() <= lim["max_roll_deg"] + 1e-9
    if name == "wide":
        assert np.abs(roll).max() > 90  # any roll: the limit is not met by accident
    else:
        assert tilt.max() > 10
