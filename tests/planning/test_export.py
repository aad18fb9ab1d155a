"""Plan export: JSON and CSV round trips, units, quaternion order, malformed files."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from handeye.errors import DatasetError
from handeye.geometry.se3 import exp_se3
from handeye.geometry.so3 import matrix_from_quat_wxyz
from handeye.planning import (
    flange_poses_from_camera,
    plan_star,
    read_plan_csv,
    read_plan_json,
    write_plan_csv,
    write_plan_json,
)

ROUND_TRIP = 1e-15


@pytest.fixture
def plan(rng):
    T = plan_star(7, 0.06, 0.38, 3)
    F = flange_poses_from_camera(T, exp_se3(rng.normal(0, 0.3, 6)), exp_se3(rng.normal(0, 1, 6)))
    q = rng.uniform(-3, 3, (7, 6))
    q[4] = np.nan  # an unreachable view
    return T, F, q


def test_json_round_trip(tmp_path, plan):
    """Poses, camera poses, joint angles (NaN for unreachable) and metadata come back."""
    T, F, q = plan
    path = write_plan_json(
        tmp_path / "p.json",
        F,
        T_target_cam=T,
        q=q,
        robot="ur5e",
        parameters={"n": 7, "radius_m": 0.06},
        prediction={"rot_deg": 0.1},
    )
    back = read_plan_json(path)
    np.testing.assert_array_equal(back.T_base_flange[:, :3, 3], F[:, :3, 3])
    np.testing.assert_allclose(back.T_base_flange, F, atol=ROUND_TRIP, rtol=0)
    np.testing.assert_allclose(back.T_target_cam, T, atol=ROUND_TRIP, rtol=0)
    np.testing.assert_array_equal(back.q, q)
    assert back.robot == "ur5e" and back.setup == "eye_in_hand"
    assert back.parameters == {"n": 7, "radius_m": 0.06} and back.prediction == {"rot_deg": 0.1}
    doc = json.loads(path.read_text())
    v = doc["views"][0]
    assert doc["position_unit"] == "m" and doc["quaternion_order"] == "wxyz"
    assert doc["views"][4]["joints_rad"] is None and doc["views"][4]["reachable"] is False
    # The stored quaternion is wxyz, w >= 0, and reproduces the rotation.
    qw = np.array(v["flange_quat_wxyz"])
    assert qw[0] >= 0
    np.testing.assert_allclose(matrix_from_quat_wxyz(qw), F[0, :3, :3], atol=1e-15)
    np.testing.assert_array_equal(v["flange_position_m"], F[0, :3, 3])


def test_json_without_joints(tmp_path, plan):
    """Without a robot, no joint angles are stored or returned."""
    _, F, _ = plan
    back = read_plan_json(write_plan_json(tmp_path / "p.json", F))
    assert back.q is None and back.T_target_cam is None
    np.testing.assert_allclose(back.T_base_flange, F, atol=ROUND_TRIP, rtol=0)


def test_csv_round_trip(tmp_path, plan):
    """CSV keeps positions exactly, rotations to rounding, joint angles with empty cells."""
    _, F, q = plan
    path = write_plan_csv(tmp_path / "p.csv", F, q)
    rows = list(csv.reader(path.open()))
    assert rows[0] == ["index", "x_m", "y_m", "z_m", "qw", "qx", "qy", "qz"] + [
        f"q{j}_rad" for j in range(1, 7)
    ]
    assert rows[5][8:] == [""] * 6
    back = read_plan_csv(path)
    np.testing.assert_array_equal(back.T_base_flange[:, :3, 3], F[:, :3, 3])
    np.testing.assert_allclose(back.T_base_flange, F, atol=ROUND_TRIP, rtol=0)
    np.testing.assert_array_equal(back.q, q)
    back = read_plan_csv(write_plan_csv(tmp_path / "n.csv", F))
    assert back.q is None


def test_malformed_files_raise(tmp_path, plan):
    """Wrong format tags, bad quaternions and bad headers raise DatasetError naming the place."""
    _, F, _ = plan
    p = tmp_path / "x.json"
    p.write_text(json.dumps({"format": "other"}))
    with pytest.raises(DatasetError, match="not a handeye plan"):
        read_plan_json(p)
    doc = json.loads(write_plan_json(tmp_path / "y.json", F).read_text())
    doc["views"][2]["flange_quat_wxyz"] = [2.0, 0.0, 0.0, 0.0]
    p.write_text(json.dumps(doc))
    with pytest.raises(DatasetError, match=r"views\[2\]: quaternion norm is 2, expected 1"):
        read_plan_json(p)
    doc["version"] = 9
    p.write_text(json.dumps(doc))
    with pytest.raises(DatasetError, match="unsupported plan version 9"):
        read_plan_json(p)
    c = tmp_path / "x.csv"
    c.write_text("a,b\n1,2\n")
    with pytest.raises(DatasetError, match="expected the header index,x_m"):
        read_plan_csv(c)
    c.write_text("index,x_m,y_m,z_m,qw,qx,qy,qz\n0,1,2,3,1,0,0\n")
    with pytest.raises(DatasetError, match="line 2: expected 8 fields, got 7"):
        read_plan_csv(c)


def test_read_plan_json_refuses_an_unknown_setup(tmp_path):
    """A plan file whose setup names no setup is a DatasetError naming the file and the values."""
    import json

    from handeye.errors import DatasetError
    from handeye.planning.export import read_plan_json

    path = tmp_path / "plan.json"
    view = {"flange_position_m": [0, 0, 0.5], "flange_quat_wxyz": [1, 0, 0, 0]}
    doc = {"format": "handeye-plan", "version": 1, "setup": "eye_on_hand", "views": [view]}
    path.write_text(json.dumps(doc), encoding="utf-8")
    with pytest.raises(DatasetError, match=r"plan.json: setup: expected one of .*eye_on_hand"):
        read_plan_json(path)
