"""``handeye capture --simulate --auto --views 12``: unattended, it follows its own
suggestions, the predicted bounds fall after each view, and it ends calibrated close to the
simulation's truth, the data set and the calibration files on disk."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from handeye.capture import SimulatedCell
from handeye.cli.main import main
from handeye.geometry.se3 import pose_distance
from handeye.io import load_native
from handeye.io.result_file import load_result

#: The run's X against the truth: its 95 % bound is about 0.1 mm / 0.015 deg (measured 0.050
#: mm / 0.0051 deg at seed 0); these limits are the default goal's.
X_TOL_MM, X_TOL_DEG = 1.0, 0.1


@pytest.mark.slow
def test_simulate_auto_runs_unattended_and_ends_calibrated(tmp_path, capsys):
    """12 views captured without a hand; from the 3rd view on each view's predicted 95 %
    bounds are below the one before; the data set holds the 12 views; result.json's X is
    within the goal of the true X and the verdict is good."""
    out = tmp_path / "cap"
    args = ["capture", "--simulate", "--auto", "--views", "12", "--out", str(out), "--quiet"]
    assert main(args) == 0
    text = capsys.readouterr().out
    bounds = [
        tuple(map(float, m)) for m in re.findall(r"95 % bounds ([\d.]+) deg, ([\d.]+) mm", text)
    ]
    assert len(bounds) == 10, text
    rot, trans = np.array(bounds).T
    assert np.all(np.diff(rot) < 0) and np.all(np.diff(trans) < 0), bounds
    ds = load_native(out)
    assert len(ds.T_base_flange) == 12 and len(ds.image_paths) == 12
    assert (out / "joints.csv").is_file()
    result = load_result(out / "calibration" / "result.json")
    truth = SimulatedCell(rng=np.random.default_rng(0))
    ang, dist = pose_distance(result.X, truth.X)
    assert 1e3 * dist < X_TOL_MM and np.degrees(ang) < X_TOL_DEG
    raw = json.loads((out / "calibration" / "result.json").read_text())
    assert raw["verdict"]["level"] == "good"
    assert (out / "calibration" / "report.html").is_file()
    assert "verdict: good" in text and "error against the simulation's truth" in text


@pytest.mark.slow
def test_auto_run_stops_once_the_goal_is_met(tmp_path):
    """With stop_at_goal the run ends at the first view whose predicted bounds meet the goal
    (the 4th here: 0.067 deg and 0.33 mm against 0.1 deg and 1 mm) and calibrates those."""
    from handeye.capture import CaptureSession, FrameLimits, Truth, open_store, run_auto

    cell = SimulatedCell(rng=np.random.default_rng(0))
    store = open_store(tmp_path / "cap", cell.setup, cell.camera_dict(), cell.target_dict())
    s = CaptureSession(store, cell, cell.image_source(), mover=cell, limits=FrameLimits(),
                       truth=Truth(cell.X, cell.Y_chessboard))  # fmt: skip
    run = run_auto(s, 12, stop_at_goal=True)
    assert len(store) == 4 and s.guidance.met
    assert s.history.rot_deg_95[2] > s.goal.rot_deg_95 >= s.history.rot_deg_95[3]
    assert run.calibration["views_used"] == 4 and run.calibration["error"]["X_trans_mm"] < 1.0
