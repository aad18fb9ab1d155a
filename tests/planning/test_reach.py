"""Reachability of star plans through the kinematics module, and adapting r / the centre."""

from __future__ import annotations

import numpy as np
import pytest

from handeye.errors import HandEyeError
from handeye.geometry.se3 import make_transform
from handeye.planning import (
    describe_unreachable,
    forward_kinematics,
    plan_star,
    reachable_star_plan,
    shift_plan,
)
from handeye.simulation import default_ground_truth

FK_TOL = 1e-9  # metres
X_EIH = default_ground_truth("eye_in_hand")[0]
BOARD_NEAR = make_transform(np.eye(3), [0.5, 0.0, 0.0])  # on the table, 0.5 m in front
BOARD_FAR = make_transform(np.eye(3), [0.68, 0.0, 0.0])  # near the edge of reach


def _fk_matches(robot, plan):
    ok = plan.report.reachable
    T = forward_kinematics(robot, plan.q[ok])
    assert np.abs(T[:, :3, 3] - plan.T_base_flange[ok, :3, 3]).max() < FK_TOL
    assert np.abs(T[:, :3, :3] - plan.T_base_flange[ok, :3, :3]).max() < FK_TOL


def test_paper_plan_is_reachable_by_the_ur5e():
    """The 19-view plan over a board 0.5 m in front of a UR5e is reachable as requested, and
    the joint angles reproduce the flange poses through FK."""
    plan = reachable_star_plan("ur5e", 19, 0.06, 0.38, X_EIH, BOARD_NEAR)
    assert plan.reachable and len(plan.attempts) == 1
    assert plan.radius == 0.06 and plan.step == 6
    np.testing.assert_array_equal(plan.T_target_cam, plan_star(19, 0.06, 0.38, 6))
    _fk_matches("ur5e", plan)
    assert describe_unreachable(plan.report) == []


def test_small_plan_is_reachable_by_the_panda():
    """A 5-view pentagram is reachable by the Panda (numerical IK) and FK reproduces it."""
    plan = reachable_star_plan("panda", 5, 0.06, 0.38, X_EIH, BOARD_NEAR, adapt=False)
    assert plan.reachable and plan.q.shape == (5, 7)
    _fk_matches("panda", plan)


def test_unreachable_views_are_reported_with_reasons():
    """Without adaptation, a too wide plan over a far board lists each unreachable view."""
    plan = reachable_star_plan("ur5e", 19, 0.15, 0.38, X_EIH, BOARD_FAR, adapt=False)
    assert not plan.reachable
    lines = describe_unreachable(plan.report)
    bad = plan.report.unreachable_indices
    assert len(lines) == bad.size > 0
    assert lines[0].startswith(f"view {bad[0]}: ")
    assert np.isnan(plan.q[bad]).all()
    assert "views reachable" in plan.describe()


def test_adaptation_shrinks_the_radius_until_reachable():
    """Shrinking r (centre fixed) finds a reachable plan; it is the first such radius."""
    plan = reachable_star_plan("ur5e", 19, 0.15, 0.38, X_EIH, BOARD_FAR, shrink=0.8)
    assert plan.reachable
    radii = [a[0] for a in plan.attempts]
    assert radii[0] == 0.15 and plan.radius == radii[-1] < 0.15
    assert all(a[2] > 0 for a in plan.attempts[:-1]) and plan.attempts[-1][2] == 0
    np.testing.assert_allclose(np.diff(radii) / np.array(radii[:-1]), -0.2, atol=1e-12)
    _fk_matches("ur5e", plan)


def test_adaptation_moves_the_centre_before_shrinking():
    """With a centre search, a shifted star at the full radius is tried first; its optical
    axes pass through the shifted centre."""
    plan = reachable_star_plan(
        "ur5e", 19, 0.15, 0.38, X_EIH, BOARD_FAR, centre_search_m=0.1, centre_steps=2
    )
    assert plan.reachable
    c = np.array([*plan.centre_m, 0.0])
    p, z = plan.T_target_cam[:, :3, 3], plan.T_target_cam[:, :3, 2]
    miss = np.linalg.norm(np.cross(z, c - p), axis=1)
    assert miss.max() < 1e-12
    # The first attempts all use the requested radius, nearest centres first.
    first = [a for a in plan.attempts if a[0] == 0.15]
    d = [np.hypot(*a[1]) for a in first]
    assert d == sorted(d) and d[0] == 0.0
    _fk_matches("ur5e", plan)


def test_shift_plan_and_parameter_errors():
    """shift_plan moves positions only; bad adaptation parameters raise."""
    T = plan_star(5, 0.06, 0.38, 2)
    S = shift_plan(T, (0.01, -0.02))
    np.testing.assert_allclose(S[:, :3, 3] - T[:, :3, 3], [[0.01, -0.02, 0.0]] * 5, atol=1e-15)
    np.testing.assert_array_equal(S[:, :3, :3], T[:, :3, :3])
    with pytest.raises(HandEyeError, match="centre_m: expected 2 finite numbers"):
        shift_plan(T, (0.0, 0.0, 0.0))
    with pytest.raises(HandEyeError, match=r"shrink: expected a factor in \(0, 1\)"):
        reachable_star_plan("ur5e", 5, 0.06, 0.38, X_EIH, BOARD_NEAR, shrink=1.0)
    with pytest.raises(HandEyeError, match="min_radius: expected 0 < min_radius <= radius"):
        reachable_star_plan("ur5e", 5, 0.06, 0.38, X_EIH, BOARD_NEAR, min_radius=0.1)
    with pytest.raises(HandEyeError, match="unknown robot 'kuka'"):
        reachable_star_plan("kuka", 5, 0.06, 0.38, X_EIH, BOARD_NEAR)
