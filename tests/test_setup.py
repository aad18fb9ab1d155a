"""The Setup type: parsing, frame names, hand poses, the other setup, str and JSON behaviour."""

from __future__ import annotations

import json

import numpy as np
import pytest

from handeye.errors import InvalidArgumentError
from handeye.geometry.se3 import exp_se3, invert
from handeye.setup import Setup


def test_parse_accepts_members_and_values():
    """parse returns the member for a member or its string value."""
    assert Setup.parse("eye_in_hand") is Setup.EYE_IN_HAND
    assert Setup.parse("eye_to_hand") is Setup.EYE_TO_HAND
    assert Setup.parse(Setup.EYE_TO_HAND) is Setup.EYE_TO_HAND


@pytest.mark.parametrize("bad", ["eye_on_hand", "EYE_IN_HAND", "", None, 1])
def test_parse_rejects_unknown_values(bad):
    """An unknown value raises InvalidArgumentError naming the argument and the allowed values."""
    with pytest.raises(
        InvalidArgumentError,
        match=r"setup: expected one of \('eye_in_hand', 'eye_to_hand'\), got ",
    ):
        Setup.parse(bad)
    with pytest.raises(InvalidArgumentError, match=r"^dataset\.setup: expected one of"):
        Setup.parse(bad, name="dataset.setup")


def test_frames():
    """Each setup names X and Y by their frames."""
    assert Setup.EYE_IN_HAND.frames == ("T_flange_cam", "T_base_target")
    assert Setup.EYE_TO_HAND.frames == ("T_base_cam", "T_flange_target")
    assert Setup.EYE_IN_HAND.x_frame == "T_flange_cam"
    assert Setup.EYE_TO_HAND.y_frame == "T_flange_target"


def test_other():
    """other swaps the setups and is its own inverse."""
    assert Setup.EYE_IN_HAND.other is Setup.EYE_TO_HAND
    assert Setup.EYE_TO_HAND.other is Setup.EYE_IN_HAND
    for s in Setup:
        assert s.other.other is s


def test_hand_poses(rng):
    """Eye-in-hand uses T_base_flange itself, eye-to-hand its inverses, for a stack or one pose."""
    F = exp_se3(rng.normal(size=(5, 6)))
    assert Setup.EYE_IN_HAND.hand_poses(F) is F
    np.testing.assert_array_equal(Setup.EYE_TO_HAND.hand_poses(F), invert(F))
    np.testing.assert_array_equal(Setup.EYE_TO_HAND.hand_poses(F[0]), invert(F[0]))


def test_str_enum_equality_and_formatting():
    """A member equals, hashes, formats and prints as its string value."""
    assert Setup.EYE_IN_HAND == "eye_in_hand" and "eye_to_hand" == Setup.EYE_TO_HAND
    assert {"eye_in_hand": 1}[Setup.EYE_IN_HAND] == 1
    assert f"{Setup.EYE_TO_HAND}" == "eye_to_hand" and str(Setup.EYE_IN_HAND) == "eye_in_hand"
    assert type(str(Setup.EYE_IN_HAND)) is str
    assert tuple(Setup) == ("eye_in_hand", "eye_to_hand")


def test_json_is_the_plain_string():
    """json.dumps writes a member exactly as its string value, as a value and as a key."""
    assert json.dumps(Setup.EYE_IN_HAND) == json.dumps("eye_in_hand") == '"eye_in_hand"'
    doc = {"setup": Setup.EYE_TO_HAND, Setup.EYE_IN_HAND: 1}
    assert json.dumps(doc) == '{"setup": "eye_to_hand", "eye_in_hand": 1}'
