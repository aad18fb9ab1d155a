"""Validation of pose inputs: every bad input gets its exception and message."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from handeye import HandEyeWarning, InvalidPoseError
from handeye.geometry import check_pose_pairs, check_rotations, check_transform, check_transforms
from handeye.geometry.se3 import make_transform


@pytest.fixture
def poses(rng):
    return make_transform(Rotation.random(6, rng).as_matrix(), rng.normal(scale=0.3, size=(6, 3)))


def test_valid_input_is_returned_as_float64(poses):
    """A valid float32 stack comes back as float64 with the same values."""
    out = check_transforms(poses.astype(np.float32), "T")
    assert out.dtype == np.float64
    np.testing.assert_allclose(out, poses, atol=1e-6)


@pytest.mark.parametrize(
    "bad, match",
    [
        (np.zeros((12, 3, 4)), r"T_base_flange: expected shape \(N, 4, 4\), got \(12, 3, 4\)"),
        (np.zeros((4, 4)), r"expected shape \(N, 4, 4\), got \(4, 4\)"),
        ("abc", "cannot be read as a numeric array"),
    ],
)
def test_shape_errors(bad, match):
    """Wrong shapes and non-numeric input name the argument and the shapes."""
    with pytest.raises(InvalidPoseError, match=match):
        check_transforms(bad, "T_base_flange")


def test_non_finite(poses):
    """A NaN names the pose index and the number of affected poses."""
    poses[3, 0, 3] = np.nan
    with pytest.raises(InvalidPoseError, match=r"T_base_flange\[3\]: contains non-finite"):
        check_transforms(poses, "T_base_flange")


def test_last_row(poses):
    """A wrong last row names the index and shows the row."""
    poses[2, 3] = [0, 0, 1, 1]
    with pytest.raises(InvalidPoseError, match=r"T\[2\]: last row .* must be \[0, 0, 0, 1\]"):
        check_transforms(poses, "T")


def test_not_orthonormal_names_index_and_deviation(poses):
    """A scaled rotation is refused with its deviation, and the escape hatch is named."""
    poses[4, :3, :3] *= 1.001
    with pytest.raises(
        InvalidPoseError,
        match=r"T_base_flange\[4\]: rotation is not orthonormal "
        r"\(max \|R\^T R - I\| = 2\.0e-03 > 1e-06\).*normalize=True",
    ):
        check_transforms(poses, "T_base_flange")


def test_normalize_reorthonormalises_rounded_rotations(poses):
    """normalize=True projects rounded rotations and leaves the translation alone."""
    noisy = poses.copy()
    noisy[:, :3, :3] = np.round(noisy[:, :3, :3], 4)
    out = check_transforms(noisy, "T", normalize=True)
    R = out[:, :3, :3]
    np.testing.assert_allclose(
        np.swapaxes(R, 1, 2) @ R, np.broadcast_to(np.eye(3), R.shape), atol=1e-12
    )
    np.testing.assert_allclose(out[:, :3, 3], poses[:, :3, 3])
    assert np.abs(R - poses[:, :3, :3]).max() < 1e-3


def test_normalize_refuses_garbage(poses):
    """normalize=True does not turn a non-rotation into a rotation."""
    poses[1, :3, :3] = np.diag([1.0, 1.0, 1.5])
    with pytest.raises(InvalidPoseError, match=r"T\[1\]: rotation is too far from orthonormal"):
        check_transforms(poses, "T", normalize=True)


def test_reflection_is_refused_even_with_normalize(poses):
    """det(R) < 0 is a reflection, refused whatever normalize says."""
    poses[0, :3, 0] *= -1
    for normalize in (False, True):
        with pytest.raises(InvalidPoseError, match=r"T\[0\]: rotation has det = -1\.000 < 0"):
            check_transforms(poses, "T", normalize=normalize)


def test_millimetre_warning(poses):
    """Translations of hundreds warn that they look like millimetres."""
    poses[:, :3, 3] *= 1000
    with pytest.warns(HandEyeWarning, match=r"T: translations up to .* look like millimetres"):
        check_transforms(poses, "T")


def test_pairs_and_minimum_views(poses):
    """Stacks must pair one to one and hold at least 3 views."""
    with pytest.raises(InvalidPoseError, match=r"must pair one to one .* got 6 and 5 poses"):
        check_pose_pairs(poses, poses[:5], "T_base_flange", "T_cam_target")
    with pytest.raises(InvalidPoseError, match=r"need at least 3 views .* got 2"):
        check_pose_pairs(poses[:2], poses[:2], "T_base_flange", "T_cam_target")


def test_single_transform_and_rotations(poses):
    """check_transform takes one (4, 4); check_rotations takes (N, 3, 3)."""
    np.testing.assert_array_equal(check_transform(poses[0], "X"), poses[0])
    with pytest.raises(InvalidPoseError, match=r"X: expected shape \(4, 4\), got \(3, 3\)"):
        check_transform(np.eye(3), "X")
    R = check_rotations(poses[:, :3, :3], "R")
    assert R.shape == (6, 3, 3)
    with pytest.raises(InvalidPoseError, match=r"R: expected shape \(N, 3, 3\)"):
        check_rotations(np.eye(4)[None], "R")
