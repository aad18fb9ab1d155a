"""Hostile and careless inputs, round 2 (issue 24): broken or wrong outputs and URDFs. Each case
reproduced as found, its refusal or handling checked, and that nothing of the user's was touched."""

from __future__ import annotations

import pytest

from handeye.cli.main import main
from handeye.errors import InvalidArgumentError
from handeye.io.ros import RosFrames
from test_hardening import FAST, _fail, _native

# ------------------------------------------------------------------ frame names as tf2 takes them


@pytest.mark.parametrize(
    "option, value, fix",
    [
        ("--flange-frame", "/tool0", "'tool0'"),
        ("--base-frame", "/robot1/base_link", "'robot1/base_link'"),
        ("--camera-frame", "camera optical", "'camera_optical'"),
    ],
)
def test_frame_names_as_tf2_takes_them(tmp_path, capsys, option, value, fix) -> None:
    """``--flange-frame /tool0`` (tf2 refuses a leading '/': the camera would hang under a frame
    the robot does not publish) is refused in one line naming the fix, before any work: the
    data set is not read further and no --out is written."""
    data = _native(tmp_path / "data")
    before = {p: p.read_bytes() for p in data.rglob("*") if p.is_file()}
    out = tmp_path / "out"
    head = rf"^handeye calibrate: error: \w+ frame \({option}\): {value!r} is not a ROS frame name"
    err = _fail(capsys, ["calibrate", str(data), "--out", str(out), option, value, *FAST], head)
    assert err.rstrip().endswith(fix) and ("leading '/'" in err) == value.startswith("/"), err
    assert not out.exists()
    assert {p: p.read_bytes() for p in data.rglob("*") if p.is_file()} == before


def test_frame_names_in_the_api() -> None:
    """The same rule in the library (RosFrames, which every writer of frames takes); names tf2
    takes pass."""
    with pytest.raises(InvalidArgumentError, match=r"leading '/'.*give 'tool0'$"):
        RosFrames(flange="/tool0")
    with pytest.raises(InvalidArgumentError, match=r"'/' is not a ROS frame name: use letters"):
        RosFrames(camera="/")
    with pytest.raises(InvalidArgumentError, match=r"^camera .{,250}$"):
        RosFrames(camera="x" * 10_000 + " ")
    assert RosFrames("robot1/base_link", "_tool0", "cam/optical_frame").flange == "_tool0"
