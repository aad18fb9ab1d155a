"""The robot-camera clock offset from pose streams: recovery on simulated streams."""

from __future__ import annotations

import numpy as np
import pytest

from handeye.errors import DatasetError
from handeye.geometry.se3 import invert, make_transform
from handeye.io.time_offset import correlate_offset, estimate_time_offset
from handeye.setup import Setup
from handeye.simulation import default_ground_truth, perturb_pose
from handeye.simulation.streams import wobble

#: The issue's target: recovered within 2 ms with a 30 Hz camera.
TARGET_S = 2e-3


def streams(rng, setup, offset_s, duration_s=10.0, cam_hz=30.0):
    """Robot at 100 Hz (0.01 deg / 0.1 mm noise), camera at cam_hz (0.05 deg / 0.5 mm): the
    camera sample stamped t shows the robot at t + offset_s."""
    X, Y = default_ground_truth(setup)
    motion = wobble(make_transform(np.eye(3), [0.5, 0.0, 0.5]), rng)
    t_r = np.arange(0.0, duration_s, 0.01)
    t_c = np.arange(0.2, duration_s - 0.2, 1.0 / cam_hz)
    F = perturb_pose(motion.pose_at(t_r), 0.01, 0.1, rng)
    H = Setup(setup).hand_poses(motion.pose_at(t_c + offset_s))
    C = perturb_pose(invert(X) @ invert(H) @ Y, 0.05, 0.5, rng)
    return t_r, F, t_c, C


@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
def test_offset_recovered_within_2ms_at_30hz(rng, setup):
    """A 37 ms offset between a 100 Hz robot and a 30 Hz camera is recovered within 2 ms, and
    the stated uncertainty is positive and below the target."""
    t_r, F, t_c, C = streams(rng, setup, 0.037)
    est = estimate_time_offset(t_r, F, t_c, C, setup)
    assert abs(est.offset_s - 0.037) < TARGET_S
    assert 0 < est.sigma_s < TARGET_S
    assert est.correlation > 0.9


def test_coarse_correlation_finds_negative_offset(rng):
    """The rotation-rate correlation alone finds a -120 ms offset to a few milliseconds."""
    t_r, F, t_c, C = streams(rng, "eye_in_hand", -0.12)
    coarse, peak = correlate_offset(t_r, F, t_c, C, 0.5)
    assert abs(coarse + 0.12) < 5e-3 and peak > 0.9


def test_offset_errors():
    """Too short streams are refused with the counts."""
    T = np.tile(np.eye(4), (5, 1, 1))
    t = np.arange(5.0)
    with pytest.raises(DatasetError, match="need 10 or more samples per stream, got 5 robot"):
        estimate_time_offset(t, T, t, T)


def test_progress_moves_through_every_step(rng):
    """The estimate reports each of its steps (coarse search, refinement, each jackknife
    block) in order and ends complete, so a long search never sits on a finished bar."""
    from handeye.io.time_offset import N_BLOCKS

    t_r, F, t_c, C = streams(rng, "eye_in_hand", 0.02)
    ticks: list[tuple[int, int]] = []
    quiet = estimate_time_offset(t_r, F, t_c, C, "eye_in_hand")
    told = estimate_time_offset(
        t_r, F, t_c, C, "eye_in_hand", progress=lambda i, n: ticks.append((i, n))
    )
    n = N_BLOCKS + 2
    assert ticks == [(i, n) for i in range(n + 1)]
    assert told == quiet  # reporting changes nothing
