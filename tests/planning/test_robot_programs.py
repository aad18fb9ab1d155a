"""Plans as robot programs (handeye.planning.robot_programs): each file read back gives the plan's
joint angles and timing; unusable plans are refused; the CLI picks the format from the name."""

from __future__ import annotations

import re

import numpy as np
import pytest
import yaml

from handeye.cli.main import main
from handeye.errors import InvalidArgumentError
from handeye.planning.export import plan_format, read_plan_json
from handeye.planning.robot_programs import (
    write_plan_moveit,
    write_plan_trajectory,
    write_plan_urscript,
)

NAMES = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
         "wrist_2_joint", "wrist_3_joint")  # fmt: skip
_NUMBER = r"-?\d+(?:\.\d*)?(?:e[-+]?\d+)?"
_MOVEJ = re.compile(
    rf"^\s*movej\(\[((?:{_NUMBER}, )*{_NUMBER})\], a=({_NUMBER}), v=({_NUMBER})\)$", re.M
)


def _movej(text: str) -> tuple[np.ndarray, list[tuple[float, float]]]:
    """Joint vectors and (a, v) of every movej line of a URScript program."""
    found = _MOVEJ.findall(text)
    return (np.array([[float(x) for x in m[0].split(", ")] for m in found]),
            [(float(m[1]), float(m[2])) for m in found])  # fmt: skip


def test_urscript_movej_lines_read_back_to_the_joints(tmp_path, rng):
    """Every view is one movej with the plan's joints (exact to the last bit), the given a and
    v, followed by a blocking popup (default) or a sleep of the dwell time."""
    q = rng.uniform(-3, 3, (7, 6))
    text = write_plan_urscript(tmp_path / "p.script", q, joint_speed=0.4).read_text()
    Q, av = _movej(text)
    np.testing.assert_array_equal(Q, q)
    assert av == [(1.0, 0.4)] * 7
    assert text.count("blocking=True)") == 7 and text.rstrip().endswith("handeye_capture()")
    assert re.search(r'popup\("Capture view 3 of 7, then continue", "handeye", blocking=True\)',
                     text)  # fmt: skip
    text = write_plan_urscript(tmp_path / "s.script", q, pause="sleep", dwell_s=1.5).read_text()
    lines = text.splitlines()
    moves = [i for i, line in enumerate(lines) if "movej(" in line]
    assert all(lines[i + 1].strip() == "sleep(1.5)" for i in moves) and "popup" not in text


def test_moveit_waypoints_load_back(tmp_path, rng):
    """The MoveIt YAML has the joint names and, per view in order, a joint_values mapping equal
    to the plan's joints."""
    q = rng.uniform(-3, 3, (4, 6))
    path = write_plan_moveit(tmp_path / "p.moveit.yaml", q, NAMES, robot="ur5e")
    doc = yaml.safe_load(path.read_text())
    assert doc["joint_names"] == list(NAMES) and doc["planning_group"] == "manipulator"
    assert [w["name"] for w in doc["waypoints"]] == ["view_00", "view_01", "view_02", "view_03"]
    back = np.array([[w["joint_values"][n] for n in NAMES] for w in doc["waypoints"]])
    np.testing.assert_array_equal(back, q)


def test_joint_trajectory_loads_back_with_times_from_the_speed_limit(tmp_path, rng):
    """The JointTrajectory YAML: two points per view at the plan's joints with zero velocity;
    times from the start: lead-in, then per view the dwell and the largest joint change over
    the speed limit, as builtin_interfaces Durations."""
    q = rng.uniform(-3, 3, (5, 6))
    path = write_plan_trajectory(tmp_path / "p.trajectory.yaml", q, NAMES, joint_speed=0.8,
                                 dwell_s=1.5, lead_in_s=4.0)  # fmt: skip
    doc = yaml.safe_load(path.read_text())
    assert doc["joint_names"] == list(NAMES) and len(doc["points"]) == 10
    pos = np.array([p["positions"] for p in doc["points"]])
    np.testing.assert_array_equal(pos, np.repeat(q, 2, axis=0))
    assert all(p["velocities"] == [0.0] * 6 for p in doc["points"])
    t = np.array([p["time_from_start"]["sec"] + 1e-9 * p["time_from_start"]["nanosec"]
                  for p in doc["points"]])  # fmt: skip
    expected = [4.0]
    for k in range(5):
        expected.append(expected[-1] + 1.5)
        if k < 4:
            expected.append(expected[-1] + np.abs(q[k + 1] - q[k]).max() / 0.8)
    np.testing.assert_allclose(t, expected, atol=1e-9)
    assert all(0 <= p["time_from_start"]["nanosec"] < 10**9 for p in doc["points"])


def test_robot_programs_refuse_what_a_robot_cannot_run(tmp_path):
    """Unreachable views are named, not skipped; no joints, a 7-joint URScript, too few joint
    names, a bad pause or speed are one-line errors; nothing is written."""
    q = np.zeros((4, 6))
    q[[1, 3]] = np.nan
    out = tmp_path / "p.script"
    with pytest.raises(InvalidArgumentError, match="views 1, 3 are unreachable"):
        write_plan_urscript(out, q)
    with pytest.raises(InvalidArgumentError, match="needs joint angles"):
        write_plan_moveit(out, None, NAMES)
    with pytest.raises(InvalidArgumentError, match="Universal Robots arms .6 joints.; this plan"):
        write_plan_urscript(out, np.zeros((2, 7)))
    with pytest.raises(InvalidArgumentError, match="5 names for 6 joints"):
        write_plan_trajectory(out, np.zeros((2, 6)), NAMES[:5])
    with pytest.raises(InvalidArgumentError, match="pause: expected one of"):
        write_plan_urscript(out, np.zeros((2, 6)), pause="wait")
    with pytest.raises(InvalidArgumentError, match="joint_speed: expected a positive number"):
        write_plan_trajectory(out, np.zeros((2, 6)), NAMES, joint_speed=0.0)
    assert not out.exists()


def test_plan_format_from_the_name_or_the_option():
    """Endings select the format (case-insensitive), --format overrides, other endings are
    JSON, and a bare .yaml asks which YAML is meant."""
    assert [plan_format(n) for n in ("a.json", "a.CSV", "a.script", "a.urscript", "x.txt")] == [
        "json", "csv", "urscript", "urscript", "json"]  # fmt: skip
    assert plan_format("a.moveit.yaml") == "moveit"
    assert plan_format("a.trajectory.yml") == "trajectory"
    assert plan_format("a.json", "urscript") == "urscript"
    with pytest.raises(InvalidArgumentError, match="give --format moveit or --format trajectory"):
        plan_format("a.yaml")
    with pytest.raises(InvalidArgumentError, match="format: expected one of"):
        plan_format("a.json", "srdf")


def test_cli_writes_each_program_of_the_same_plan(tmp_path, capsys):
    """`handeye plan --robot ur5e` with .script, .moveit.yaml and .trajectory.yaml outputs
    writes the JSON plan's joints in each; a program without a robot is refused up front."""
    base = ["plan", "--views", "6", "--robot", "ur5e", "--trials", "0"]
    assert main([*base, "-o", str(tmp_path / "p.json")]) == 0
    q = read_plan_json(tmp_path / "p.json").q
    assert main([*base, "-o", str(tmp_path / "p.script")]) == 0
    np.testing.assert_array_equal(_movej((tmp_path / "p.script").read_text())[0], q)
    assert main([*base, "-o", str(tmp_path / "p.moveit.yaml")]) == 0
    doc = yaml.safe_load((tmp_path / "p.moveit.yaml").read_text())
    assert doc["robot"] == "ur5e" and doc["joint_names"] == list(NAMES)
    assert main([*base, "-o", str(tmp_path / "t.yaml"), "--format", "trajectory"]) == 0
    pos = [p["positions"] for p in yaml.safe_load((tmp_path / "t.yaml").read_text())["points"]]
    np.testing.assert_array_equal(np.array(pos)[::2], q)
    assert "(trajectory)" in capsys.readouterr().out
    out = tmp_path / "n.script"
    assert main(["plan", "--trials", "0", "-o", str(out)]) == 1
    assert "a robot program needs joint angles; give --robot or --urdf" in capsys.readouterr().err
    assert not out.exists()
