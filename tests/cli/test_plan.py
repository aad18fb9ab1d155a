"""`handeye plan`: exit codes, printed predictions, written plan files, help."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from handeye.cli.main import main
from handeye.planning import forward_kinematics, plan_star, read_plan_csv, read_plan_json


def test_plan_writes_a_reachable_plan(tmp_path, capsys):
    """With a UR5e, the plan is reachable, its predictions printed and both files written; the
    stored joints reproduce the stored flange poses and the camera poses are the star's."""
    out, csv = tmp_path / "p.json", tmp_path / "p.csv"
    argv = ["plan", "--views", "10", "--robot", "ur5e", "--trials", "20", "--seed", "1",
            "-o", str(out), "--csv", str(csv)]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "star {10/3}" in text and "Tsai bound (eq. 5-6): rotation" in text
    assert "Monte Carlo (20 trials, tsai, pairs all, seed 1)" in text
    assert "ur5e: 10 of 10 views reachable" in text
    plan = read_plan_json(out)
    assert plan.robot == "ur5e" and plan.parameters["step"] == 3
    np.testing.assert_allclose(plan.T_target_cam, plan_star(10, 0.06, 0.38, 3), atol=1e-15)
    T = forward_kinematics("ur5e", plan.q)
    np.testing.assert_allclose(T, plan.T_base_flange, atol=1e-9)
    assert plan.prediction["mc_trials"] == 20 and plan.prediction["tsai_trans_sigma_mm"] > 0
    np.testing.assert_allclose(read_plan_csv(csv).q, plan.q, atol=0)


def test_plan_without_robot_and_with_baseline(tmp_path, capsys):
    """Without a robot no joints are stored; --compare-random adds the baseline's figures."""
    out = tmp_path / "p.json"
    argv = ["plan", "--views", "5", "--step", "1", "--trials", "10", "--compare-random",
            "--setup", "eye_to_hand", "-o", str(out)]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "star {5/1}" in text and "random baseline" in text
    plan = read_plan_json(out)
    assert plan.q is None and plan.setup == "eye_to_hand"


def test_unreachable_plan_exits_1_and_still_writes(tmp_path, capsys):
    """A board out of reach gives exit code 1, one line per unreachable view, and a file."""
    out = tmp_path / "p.json"
    argv = ["plan", "--views", "5", "--robot", "ur5e", "--trials", "0",
            "--board-pose", *"1.5 0 0 0 0 0 1".split(), "-o", str(out)]  # fmt: skip
    assert main(argv) == 1
    text = capsys.readouterr().out
    assert "0 of 5 views reachable" in text and "view 0: out of workspace" in text
    assert read_plan_json(out).q.shape == (5, 6)


def test_bad_parameters_are_one_line_errors(tmp_path, capsys):
    """A step not coprime with N is a HandEyeError: one line on stderr, exit code 1."""
    argv = ["plan", "--views", "10", "--step", "2", "--trials", "0", "-o",
            str(tmp_path / "p.json")]  # fmt: skip
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "step: expected 1 <= s < 10" in err


def test_plan_help_in_a_subprocess():
    """`python -m handeye plan --help` states the units of the parameters."""
    out = subprocess.run(
        [sys.executable, "-m", "handeye", "plan", "--help"],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    for phrase in ("circumradius r of the star, metres", "|Pc|", "in degrees", "in mm", "wxyz"):
        assert phrase in out.stdout


@pytest.mark.slow
def test_plan_with_a_urdf_arm_end_to_end(tmp_path, capsys):
    """`handeye plan --urdf` with the UR5e's URDF (written from its DH table): every view is
    reachable, the stored joints reproduce the stored flange poses through the URDF chain, and
    they equal the plan of the built-in model (the closed form runs on both)."""
    from handeye.kinematics import UR5E, load_urdf
    from urdf_samples import model_urdf

    urdf = tmp_path / "ur5e.urdf"
    urdf.write_text(model_urdf(UR5E, "ur5e"))
    out = tmp_path / "p.json"
    argv = ["plan", "--views", "10", "--urdf", str(urdf), "--base-link", "base_link_inertia",
            "--tip-link", "tool0", "--trials", "0", "-o", str(out)]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "closed form of ur5e" in text and "10 of 10 views reachable" in text
    plan = read_plan_json(out)
    assert plan.robot == "ur5e:base_link_inertia->tool0"
    robot = load_urdf(urdf, "base_link_inertia", "tool0")
    np.testing.assert_allclose(forward_kinematics(robot, plan.q), plan.T_base_flange, atol=1e-9)
    assert main(["plan", "--views", "10", "--robot", "ur5e", "--trials", "0",
                 "-o", str(tmp_path / "b.json")]) == 0  # fmt: skip
    np.testing.assert_allclose(read_plan_json(tmp_path / "b.json").q, plan.q, atol=1e-9)


def test_urdf_options_are_checked_before_any_work(tmp_path, capsys):
    """--urdf needs both links and excludes --robot; links without --urdf are refused."""
    cases = [
        (["--urdf", "a.urdf"], "--base-frame and --flange-frame"),
        (["--urdf", "a.urdf", "--robot", "ur5e"], "either --robot or --urdf"),
        (["--tip-link", "tool0"], "go with --urdf FILE"),
    ]
    for extra, message in cases:
        assert main(["plan", "--trials", "0", "-o", str(tmp_path / "p.json"), *extra]) == 1
        assert message in capsys.readouterr().err


def test_board_pose_in_the_other_quaternion_order_is_warned(tmp_path, capsys):
    """The scalar-first identity typed where x y z qx qy qz qw is expected turns the board
    upside down: the plan is written, and a warning says its flange poses lie under the base
    plane and which order the quaternion is read in; the board flat on the table has none."""
    out = tmp_path / "p.json"
    argv = ["plan", "--views", "8", "--trials", "0", "-o", str(out)]
    assert main([*argv, "--board-pose", "0.5", "0", "0", "1", "0", "0", "0"]) == 0
    text = capsys.readouterr().out
    assert "warning: 8 of 8 flange poses lie below the robot base's xy plane" in text
    assert "--quat-order xyzw" in text and out.is_file()
    out.unlink()
    assert main([*argv, "--board-pose", "0.5", "0", "0", "0", "0", "0", "1"]) == 0
    assert "warning" not in capsys.readouterr().out


def test_plan_file_records_the_poses_it_was_planned_for(tmp_path):
    """The plan's parameters hold --hand-eye and --board-pose (the defaults' numbers when not
    given) as the command line takes them: pasted back, they plan the same star."""
    import json

    out, again = tmp_path / "p.json", tmp_path / "q.json"
    assert (
        main(["plan", "--views", "6", "--trials", "0", "--setup", "eye_on_base", "-o", str(out)])
        == 0
    )
    params = json.loads(out.read_text())["parameters"]
    X, Y = params["hand_eye_xyz_quat_xyzw"], params["board_pose_xyz_quat_xyzw"]
    assert len(X) == 7 and len(Y) == 7
    argv = ["plan", "--views", "6", "--trials", "0", "--setup", "eye_to_hand", "-o", str(again),
            "--hand-eye", *map(repr, X), "--board-pose", *map(repr, Y)]  # fmt: skip
    assert main(argv) == 0
    first, second = (json.loads(p.read_text())["views"] for p in (out, again))
    np.testing.assert_allclose([v["flange_position_m"] for v in first],
                               [v["flange_position_m"] for v in second], atol=1e-12)  # fmt: skip
