"""Properties of SE(3) transforms and dual quaternions."""

from __future__ import annotations

import numpy as np
import pytest
from geometry_samples import REGIMES, SHAPES, sample_rotvec
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from handeye.geometry import (
    compose,
    dualquat_conjugate,
    dualquat_from_transform,
    dualquat_multiply,
    exp_se3,
    interpolate,
    invert,
    log_se3,
    make_transform,
    mean_transform,
    pose_distance,
    pose_spread,
    transform_from_dualquat,
    transform_points,
)
from handeye.geometry.se3 import adjoint, right_jacobian_se3, right_jacobian_se3_inv
from helpers import examples


def sample_transforms(rng, shape, regime="uniform"):
    R = Rotation.from_rotvec(sample_rotvec(rng, shape, regime).reshape(-1, 3)).as_matrix()
    t = rng.normal(scale=0.5, size=(R.shape[0], 3))
    return make_transform(R, t).reshape(shape + (4, 4))


@pytest.mark.parametrize("shape", SHAPES)
def test_invert_is_group_inverse(rng, shape):
    """T @ inv(T) == I and inv(inv(T)) == T, batch equals loop."""
    T = sample_transforms(rng, shape)
    eye = np.broadcast_to(np.eye(4), T.shape)
    np.testing.assert_allclose(T @ invert(T), eye, atol=1e-14)
    np.testing.assert_allclose(invert(invert(T)), T, atol=1e-14)
    flat = T.reshape(-1, 4, 4)
    loop = np.stack([np.linalg.inv(x) for x in flat]).reshape(T.shape)
    np.testing.assert_allclose(invert(T), loop, atol=1e-12)


def test_compose_associative_and_points(rng):
    """compose is the matrix product and maps points frame by frame."""
    A, B, C = sample_transforms(rng, (3,))
    np.testing.assert_allclose(compose(A, B, C), A @ B @ C)
    p = rng.normal(size=(6, 3))
    np.testing.assert_allclose(
        transform_points(compose(A, B), p), transform_points(A, transform_points(B, p)), atol=1e-14
    )
    with pytest.raises(ValueError, match="at least one"):
        compose()


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("regime", REGIMES)
def test_exp_log_round_trip(rng, shape, regime):
    """exp(log(T)) == T in every regime (Taylor branches near zero, the pi end)."""
    T = sample_transforms(rng, shape, regime)
    np.testing.assert_allclose(exp_se3(log_se3(T)), T, atol=1e-12)


def test_exp_of_pure_translation_and_small_twist(rng):
    """A twist with omega = 0 is a pure translation; small twists match the first order."""
    v = rng.normal(size=3)
    np.testing.assert_allclose(exp_se3(np.r_[0, 0, 0, v]), make_transform(np.eye(3), v))
    xi = 1e-9 * rng.normal(size=6)
    T = exp_se3(xi)
    np.testing.assert_allclose(T[:3, 3], xi[3:], atol=1e-17)


def test_exp_matches_matrix_exponential(rng):
    """exp_se3 equals scipy's matrix exponential of the 4x4 twist matrix."""
    from scipy.linalg import expm

    from handeye.geometry import hat

    for xi in rng.normal(size=(5, 6)):
        M = np.zeros((4, 4))
        M[:3, :3] = hat(xi[:3])
        M[:3, 3] = xi[3:]
        np.testing.assert_allclose(exp_se3(xi), expm(M), atol=1e-12)


def test_interpolate_endpoints_and_midpoint(rng):
    """interpolate returns T0 at 0, T1 at 1 and halves angle and distance at 1/2."""
    T0, T1 = sample_transforms(rng, (2,), "moderate")
    np.testing.assert_allclose(interpolate(T0, T1, 0.0), T0, atol=1e-14)
    np.testing.assert_allclose(interpolate(T0, T1, 1.0), T1, atol=1e-13)
    a, d = pose_distance(T0, T1)
    a2, d2 = pose_distance(T0, interpolate(T0, T1, 0.5))
    np.testing.assert_allclose([a2, d2], [a / 2, d / 2], atol=1e-12)
    many = interpolate(T0, T1, np.linspace(0, 1, 4))
    assert many.shape == (4, 4, 4)


@given(st.integers(0, 2**32 - 1))
@settings(max_examples=examples(40), deadline=None)
def test_dual_quaternion_round_trip_and_product(seed):
    """Dual quaternions round-trip and their product is the transform product."""
    rng = np.random.default_rng(seed)
    A, B = sample_transforms(rng, (2,))
    da, db = dualquat_from_transform(A), dualquat_from_transform(B)
    assert da[0] >= 0
    np.testing.assert_allclose(transform_from_dualquat(da), A, atol=1e-13)
    np.testing.assert_allclose(
        transform_from_dualquat(dualquat_multiply(da, db)), A @ B, atol=1e-13
    )
    np.testing.assert_allclose(
        transform_from_dualquat(dualquat_conjugate(da)), invert(A), atol=1e-13
    )
    np.testing.assert_allclose(transform_from_dualquat(-da), A, atol=1e-13)


def test_mean_and_spread(rng):
    """The mean of identical poses is that pose with zero spread; known offsets are measured."""
    T = sample_transforms(rng, ())
    s = pose_spread(np.stack([T] * 4))
    np.testing.assert_allclose(s.mean, T, atol=1e-14)
    assert s.trans_rms_mm < 1e-9 and s.rot_rms_deg < 1e-6
    shifts = np.array([[1e-3, 0, 0], [-1e-3, 0, 0]])
    Ts = np.stack([T @ make_transform(np.eye(3), d) for d in shifts])
    np.testing.assert_allclose(mean_transform(Ts), T, atol=1e-15)
    np.testing.assert_allclose(pose_spread(Ts).trans_rms_mm, 1.0, atol=1e-9)


def _expm_twist(xi):
    """The reference exponential: scipy's expm of the 4 x 4 twist matrix."""
    from scipy.linalg import expm

    from handeye.geometry import hat

    M = np.zeros((4, 4))
    M[:3, :3] = hat(xi[:3])
    M[:3, 3] = xi[3:]
    return expm(M)


@pytest.mark.parametrize("shape", SHAPES)
def test_adjoint_moves_a_twist_through_a_transform(rng, shape):
    """T exp(xi) inv(T) == exp(adjoint(T) xi), batch equals loop."""
    T = sample_transforms(rng, shape)
    xi = rng.normal(size=shape + (6,))
    Ad = adjoint(T)
    lhs = T @ exp_se3(xi) @ invert(T)
    np.testing.assert_allclose(lhs, exp_se3((Ad @ xi[..., None])[..., 0]), atol=1e-12)
    loop = np.stack([adjoint(x) for x in T.reshape(-1, 4, 4)]).reshape(shape + (6, 6))
    np.testing.assert_array_equal(Ad, loop)


@pytest.mark.parametrize(
    "angle", [0.0, 1e-7, 1e-4, 0.99e-2, 1.01e-2, 0.3, 2.0, 3.0], ids=lambda a: f"{a:g}"
)
def test_right_jacobian_se3_is_the_derivative_of_exp(rng, angle):
    """exp(xi + d) == exp(xi) exp(J_r(xi) d) to first order: central differences of scipy's
    expm, at angles from zero through the series switch (1e-2) to near pi; its inverse is
    the matrix inverse."""
    axis = rng.normal(size=3)
    xi = np.r_[angle * axis / np.linalg.norm(axis), rng.normal(scale=0.5, size=3)]
    J = right_jacobian_se3(xi)
    h = 1e-5
    for k, e in enumerate(np.eye(6)):
        numeric = (_expm_twist(xi + h * e) - _expm_twist(xi - h * e)) / (2 * h)
        analytic = _expm_twist(xi) @ (_expm_twist(h * J @ e) - _expm_twist(-h * J @ e)) / (2 * h)
        np.testing.assert_allclose(analytic, numeric, atol=1e-8, err_msg=f"column {k}")
    np.testing.assert_allclose(right_jacobian_se3_inv(xi) @ J, np.eye(6), atol=1e-12)


@pytest.mark.parametrize("shape", SHAPES)
def test_right_jacobian_se3_batch_equals_loop(rng, shape):
    """A stack of twists gives each one's Jacobian and inverse (small and large angles mixed)."""
    xi = rng.normal(size=shape + (6,))
    xi[..., :3] *= rng.choice([1e-3, 1.0], size=shape + (1,))
    for f in (right_jacobian_se3, right_jacobian_se3_inv):
        loop = np.stack([f(x) for x in xi.reshape(-1, 6)]).reshape(shape + (6, 6))
        np.testing.assert_allclose(f(xi), loop, rtol=0, atol=1e-15)
