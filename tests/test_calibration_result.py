"""CalibrationResult: frame-named properties for its setup only, identity equality."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import handeye
from handeye.calibration import CalibrationResult
from handeye.setup import Setup
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture

FRAME_NAMES = ("T_flange_cam", "T_base_target", "T_base_cam", "T_flange_target")


@pytest.fixture(scope="module", params=list(Setup))
def result(request) -> CalibrationResult:
    rng = np.random.default_rng(7)
    cap = simulate_capture(random_camera_poses(8, rng), rng, request.param, NoiseModel())
    return handeye.calibrate(cap.T_base_flange, cap.T_cam_target, request.param.value, "park")


def test_setup_is_a_member(result):
    """A string setup given to calibrate is stored as a Setup member."""
    assert isinstance(result.setup, Setup)


def test_frame_properties_are_x_and_y(result):
    """The setup's own frame names return X and Y themselves."""
    x_name, y_name = result.frames
    assert result.frames == result.setup.frames
    assert getattr(result, x_name) is result.X
    assert getattr(result, y_name) is result.Y


def test_other_setups_names_raise(result):
    """The other setup's frame names raise AttributeError saying which setup has them."""
    for name in result.setup.other.frames:
        with pytest.raises(
            AttributeError,
            match=rf"^{name} is not defined for {result.setup} \(it belongs to "
            rf"{result.setup.other}\): use {' / '.join(result.frames)}",
        ):
            getattr(result, name)
        assert not hasattr(result, name)


def test_frame_names_are_real_properties(result):
    """All four names are class properties, listed by dir() (visible to IDEs)."""
    for name in FRAME_NAMES:
        assert isinstance(getattr(CalibrationResult, name), property)
        assert name in dir(result)
    with pytest.raises(AttributeError):
        result.no_such_attribute  # noqa: B018


def test_equality_is_identity(result):
    """== compares identity, not arrays: no ambiguous-truth error, copies are not equal."""
    copy = dataclasses.replace(result)
    assert result == result
    assert result != copy and not (result == copy)
    assert hash(result) == hash(result)
    np.testing.assert_array_equal(copy.X, result.X)


def test_read_only(result):
    """The result is frozen."""
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.X = np.eye(4)  # type: ignore[misc]
    with pytest.raises(AttributeError):
        result.T_flange_cam = np.eye(4)  # type: ignore[misc]
