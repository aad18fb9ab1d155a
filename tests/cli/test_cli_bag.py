"""handeye calibrate on ROS bags and with --time-offset: exit codes, outputs, one-line errors."""

from __future__ import annotations

import numpy as np
import pytest

from handeye.cli.main import main
from handeye.geometry.se3 import invert
from handeye.simulation import default_ground_truth, random_camera_poses
from handeye.simulation.streams import stop_and_go
from helpers import SHARED_SETS, needs_datasets

pytest.importorskip("rosbags")

from handeye.io.bag_write import BagContent, write_bag  # noqa: E402


@pytest.fixture(scope="module")
def pose_bag(tmp_path_factory):
    """A ROS 2 bag: 6 stop-and-go views on /tf, a tracker's board poses at 30 Hz (written once
    for the module; the tests only read it)."""
    rng = np.random.default_rng(14)
    X, Y = default_ground_truth("eye_in_hand")
    motion = stop_and_go(Y @ random_camera_poses(6, rng) @ invert(X), 0.4, 0.3)
    t_r = np.arange(0.0, motion.duration_s, 0.02)
    t_c = np.arange(0.02, motion.duration_s - 0.05, 1 / 30)
    content = BagContent(
        tf=[
            (float(t), "base_link", "tool0", T)
            for t, T in zip(t_r, motion.pose_at(t_r), strict=True)
        ],
        target_poses=list(zip(t_c, invert(motion.pose_at(t_c) @ X) @ Y, strict=True)),
    )
    return write_bag(tmp_path_factory.mktemp("bag") / "capture", content)


@pytest.mark.slow
def test_calibrate_pose_bag(pose_bag, tmp_path, capsys):
    """A bag with a board pose topic calibrates (exit 0, result written) and the output says
    how many frames were considered, kept and left out for motion."""
    out = tmp_path / "out"
    argv = ["calibrate", str(pose_bag), "--target-pose-topic", "/target_pose", "--out", str(out)]
    argv += ["--no-heldout", "--no-html", "--refiner", "lsq-pose", "--quiet"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "capture: eye_in_hand, 6 views used" in printed
    assert "frames considered" in printed and "left out for motion" in printed
    assert (out / "result.json").is_file()


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--time-offset", "soon"], "--time-offset: expected 'auto' or seconds, got 'soon'"),
        (["--max-linear-speed", "0"], "--max-linear-speed: expected a speed > 0, got 0.0"),
        (["--target-pose-topic", "/nope"], "no topic '/nope' in the bag; topics:"),
        (["--image-topic", "/target_pose"], "images need a target description"),
    ],
)
def test_bag_option_errors(pose_bag, tmp_path, capsys, extra, message):
    """Bad bag options are one line on stderr with exit code 1, and nothing is written."""
    out = tmp_path / "out"
    argv = ["calibrate", str(pose_bag), "--out", str(out), "--quiet"]
    if "--target-pose-topic" not in extra and "--image-topic" not in extra:
        argv += ["--target-pose-topic", "/target_pose"]
    assert main(argv + extra) == 1
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


@needs_datasets
def test_bag_options_refused_for_other_formats(tmp_path, capsys):
    """--image-topic on a CSV data set and --time-offset on a fishros file are refused."""
    out = str(tmp_path / "out")
    assert (
        main(["calibrate", str(SHARED_SETS["fishros_i5"]), "--image-topic", "/a", "--out", out])
        == 1
    )
    assert "--image-topic applies to ROS bags only" in capsys.readouterr().err
    assert (
        main(["calibrate", str(SHARED_SETS["fishros_i5"]), "--time-offset", "0", "--out", out])
        == 1
    )
    assert "--time-offset applies to ETH streams and ROS bags" in capsys.readouterr().err


@pytest.mark.slow
@needs_datasets
def test_ethz_time_offset_auto_is_used():
    """load_ethz(time_offset_s='auto') pairs the streams at the estimate, stated in the notes."""
    from handeye.io import load_ethz

    ds = load_ethz(SHARED_SETS["ethz"], time_offset_s="auto")
    est = ds.extra["time_offset"]
    assert ds.extra["time_offset_s"] == est.offset_s and abs(est.offset_s) < 0.2
    assert est.sigma_s > 0 and any("estimated time offset" in n for n in ds.notes)
