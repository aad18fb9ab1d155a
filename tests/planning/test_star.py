"""The star-polygon scheme: exact geometry of NOTES.md section 3, default step, errors."""

from __future__ import annotations

from math import gcd

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import handeye
from handeye.errors import HandEyeError
from handeye.planning import (
    default_step,
    plan_star,
    star_rotation_angle,
    tsai_bound,
    valid_steps,
)

GEOM_TOL = 1e-12
CASES = [(5, 2), (5, 1), (7, 3), (10, 3), (19, 6), (19, 9), (19, 1), (4, 1), (3, 1)]


@pytest.mark.parametrize(("n", "s"), CASES)
@pytest.mark.parametrize(("r", "d"), [(0.06, 0.38), (0.2, 0.25)])
def test_positions_on_star_vertices_in_visiting_order(n, s, r, d):
    """View k sits on vertex k*s mod n of the circle of radius r in the plane z = |Pc|."""
    T = plan_star(n, r, d, s)
    assert T.shape == (n, 4, 4)
    p = T[:, :3, 3]
    np.testing.assert_allclose(p[:, 2], d, atol=GEOM_TOL, rtol=0)
    np.testing.assert_allclose(np.hypot(p[:, 0], p[:, 1]), r, atol=GEOM_TOL, rtol=0)
    vertex = np.round(np.arctan2(p[:, 1], p[:, 0]) / (2 * np.pi / n)).astype(int) % n
    np.testing.assert_array_equal(vertex, (s * np.arange(n)) % n)
    assert len(set(vertex.tolist())) == n  # every vertex once
    # Consecutive views are joined by star edges of length 2 r sin(pi s / n).
    chord = np.linalg.norm(np.diff(p, axis=0), axis=1)
    np.testing.assert_allclose(chord, 2 * r * np.sin(np.pi * s / n), atol=GEOM_TOL, rtol=0)


@pytest.mark.parametrize(("n", "s"), CASES)
def test_poses_are_rigid_and_optical_axes_pass_through_the_centre(n, s):
    """Each rotation is orthonormal with det 1, and its z axis points exactly at the origin."""
    T = plan_star(n, 0.06, 0.38, s)
    R = T[:, :3, :3]
    np.testing.assert_allclose(
        np.swapaxes(R, 1, 2) @ R, np.broadcast_to(np.eye(3), R.shape), atol=GEOM_TOL
    )
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=GEOM_TOL)
    np.testing.assert_array_equal(T[:, 3], np.broadcast_to([0, 0, 0, 1.0], (n, 4)))
    p = T[:, :3, 3]
    z = R[:, :, 2]
    # The centre lies on the optical axis: p + t z = 0 for t = |p|, i.e. z = -p / |p|.
    np.testing.assert_allclose(z, -p / np.linalg.norm(p, axis=1, keepdims=True), atol=GEOM_TOL)
    # Distance from the board centre to the line {p + t z}.
    miss = np.linalg.norm(np.cross(z, -p), axis=1)
    assert miss.max() < GEOM_TOL


@pytest.mark.parametrize(("n", "s"), CASES)
def test_first_x_axis_tangent_to_the_circle(n, s):
    """View 0's x axis is the circle's tangent at its position (horizontal, perpendicular to
    the radius)."""
    T = plan_star(n, 0.06, 0.38, s)
    x0, p0 = T[0, :3, 0], T[0, :3, 3]
    radial = np.array([p0[0], p0[1], 0.0]) / np.hypot(p0[0], p0[1])
    tangent = np.cross([0.0, 0.0, 1.0], radial)
    np.testing.assert_allclose(x0, tangent, atol=GEOM_TOL)


@pytest.mark.parametrize(("n", "s"), CASES)
@pytest.mark.parametrize(("r", "d"), [(0.06, 0.38), (0.15, 0.3)])
def test_consecutive_views_rotate_about_the_edge_plane_normal(n, s, r, d):
    """T_{k+1} = Rot(axis) T_k with the axis through the board centre, perpendicular to the
    vertical plane of the edge, and angle 2 atan((c/2)/|Pc|)."""
    T = plan_star(n, r, d, s)
    c = 2 * r * np.sin(np.pi * s / n)
    expected = 2 * np.arctan((c / 2) / d)
    assert star_rotation_angle(n, r, d, s) == pytest.approx(expected, abs=1e-15)
    for k in range(n - 1):
        # The motion in the board frame: M = T_{k+1} inv(T_k).
        M = T[k + 1] @ np.linalg.inv(T[k])
        rv = Rotation.from_matrix(M[:3, :3]).as_rotvec()
        angle = np.linalg.norm(rv)
        axis = rv / angle
        assert angle == pytest.approx(expected, abs=GEOM_TOL)
        # A pure rotation about an axis through the origin: no translation part.
        np.testing.assert_allclose(M[:3, 3], 0.0, atol=GEOM_TOL)
        edge = T[k + 1, :3, 3] - T[k, :3, 3]
        # Perpendicular to the vertical plane of the edge: orthogonal to the edge and vertical.
        assert abs(axis @ edge) < GEOM_TOL
        assert abs(axis[2]) < GEOM_TOL


def test_rotation_axes_of_successive_motions_are_2pi_s_over_n_apart():
    """The camera-frame axes of successive motions are 2 pi s / n apart (NOTES.md: 113.7 deg
    for {19/6}, 170.5 deg for {19/9})."""
    for s, deg in ((6, 113.7), (9, 170.5)):
        T = plan_star(19, 0.06, 0.38, s)
        B = [np.linalg.inv(T[k]) @ T[k + 1] for k in range(18)]  # camera motions
        ax = [Rotation.from_matrix(b[:3, :3]).as_rotvec() for b in B]
        ax = [a / np.linalg.norm(a) for a in ax]
        ang = np.degrees([np.arccos(np.clip(ax[k] @ ax[k + 1], -1, 1)) for k in range(17)])
        np.testing.assert_allclose(ang, 360 * s / 19, atol=1e-9)
        assert ang[0] == pytest.approx(deg, abs=0.05)


def test_paper_rotation_angles_for_19_views():
    """NOTES.md: at |Pc| = 0.38 m, r = 0.06 m, s = 9 rotates 17.9 deg and s = 6 15.1 deg."""
    assert np.degrees(star_rotation_angle(19, 0.06, 0.38, 9)) == pytest.approx(17.9, abs=0.05)
    assert np.degrees(star_rotation_angle(19, 0.06, 0.38, 6)) == pytest.approx(15.1, abs=0.05)


def test_public_api_and_default_step_minimises_the_bound():
    """handeye.plan_star(n, r, d) uses the step with the smallest Tsai translation bound."""
    for n in (5, 10, 19):
        s = default_step(n, 0.06, 0.38)
        bounds = {k: tsai_bound(plan_star(n, 0.06, 0.38, k)).trans_sigma_m for k in valid_steps(n)}
        assert bounds[s] == min(bounds.values())
        np.testing.assert_array_equal(
            handeye.plan_star(n, 0.06, 0.38), plan_star(n, 0.06, 0.38, s)
        )
    assert default_step(5, 0.06, 0.38) == 2  # the pentagram of figure 2
    assert default_step(19, 0.06, 0.38) == 6


def test_valid_steps():
    """Steps are the integers coprime with n; distinct ones stop at n / 2."""
    assert valid_steps(19) == tuple(range(1, 10))
    assert valid_steps(10) == (1, 3)
    assert valid_steps(10, distinct=False) == (1, 3, 7, 9)
    assert valid_steps(12) == (1, 5)
    for n in range(3, 30):
        assert all(gcd(s, n) == 1 for s in valid_steps(n))


def test_mirrored_step_gives_the_mirror_star():
    """{n/(n-s)} visits the same vertices as {n/s} in the opposite direction."""
    a = plan_star(7, 0.05, 0.3, 2)
    b = plan_star(7, 0.05, 0.3, 5)
    flip = np.diag([1.0, -1.0, 1.0])
    np.testing.assert_allclose(b[:, :3, 3], a[:, :3, 3] @ flip, atol=GEOM_TOL)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((2, 0.06, 0.38), r"n: expected an integer number of views >= 3, got 2"),
        ((5.0, 0.06, 0.38), r"n: expected an integer"),
        ((5, 0.0, 0.38), r"radius: expected a positive finite number in metres, got 0.0"),
        ((5, 0.06, -1.0), r"distance: expected a positive finite number in metres"),
        ((5, "a", 0.38), r"radius: expected a positive number in metres"),
        (
            (10, 0.06, 0.38, 2),
            r"step: expected 1 <= s < 10 with gcd\(s, 10\) = 1 .* got 2 "
            r"\(valid: \[1, 3, 7, 9\]\)",
        ),
        ((5, 0.06, 0.38, 5), r"step: expected 1 <= s < 5"),
        ((5, 0.06, 0.38, 1.5), r"step: expected an integer star step, got 1.5"),
    ],
)
def test_invalid_parameters_raise_with_their_message(args, match):
    """Bad n, radius, distance or step raise HandEyeError naming the argument."""
    with pytest.raises(HandEyeError, match=match):
        plan_star(*args)
