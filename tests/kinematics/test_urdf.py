"""URDF arms (handeye.kinematics.urdf): the same arm from its URDF and from its DH table agrees;
IK round trips; the closed form is kept where the chain is a built-in UR model; errors; the
package's own URDF reader against urdfdom (ROS's reference parser, through Pinocchio, when it
is installed)."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from handeye.errors import DatasetError, InvalidArgumentError
from handeye.kinematics import (
    PANDA,
    UR5E,
    forward_kinematics,
    geometric_jacobian,
    is_reachable,
    solve_ik,
    within_joint_limits,
)
from handeye.kinematics.urdf import load_urdf
from urdf_samples import model_urdf


def _pinocchio():
    """Pinocchio (urdfdom inside), the independent reference: installed with the test extra."""
    return pytest.importorskip("pinocchio", reason="the reference parser (pip install pin)")


EXACT = 1e-9  # metres and radians, exact data


def _rz(angle: float) -> np.ndarray:
    T = np.eye(4)
    T[:2, :2] = [[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]]
    return T


@pytest.fixture(scope="module")
def ur5e_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("urdf") / "ur5e.urdf"
    path.write_text(model_urdf(UR5E, "ur5e"))
    return path


def _q(rng, robot, m):
    return rng.uniform(np.maximum(robot.joint_lower, -np.pi), np.minimum(robot.joint_upper, np.pi),
                       (m, robot.n_joints))  # fmt: skip


def test_ur5e_urdf_forward_kinematics_and_jacobian_equal_the_dh_model(ur5e_file, rng):
    """The UR5e written as URDF from its DH table: FK and Jacobian equal the DH model's to 1e-9;
    the chain's joints, limits and its match with the built-in closed form are read."""
    robot = load_urdf(ur5e_file, "base_link_inertia", "tool0")
    assert robot.joint_names == tuple(f"joint_{i}" for i in range(1, 7))
    assert robot.ik_method == "ur_analytic" and robot.match.model.name == "ur5e"
    np.testing.assert_array_equal(robot.joint_lower, UR5E.joint_lower)
    q = _q(rng, UR5E, 200)
    np.testing.assert_allclose(forward_kinematics(robot, q), forward_kinematics(UR5E, q),
                               atol=EXACT, rtol=0)  # fmt: skip
    np.testing.assert_allclose(geometric_jacobian(robot, q[:20]), geometric_jacobian(UR5E, q[:20]),
                               atol=EXACT, rtol=0)  # fmt: skip
    assert within_joint_limits(robot, q).all()


def test_base_offset_is_found_and_the_closed_form_round_trips(ur5e_file, rng):
    """From base_link (the DH base turned by pi about z): FK is Rz(pi) @ the DH model's; the
    closed form returns the DH model's solutions (modulo 2 pi), each reproducing the pose to
    1e-9."""
    robot = load_urdf(ur5e_file, "base_link", "tool0")
    np.testing.assert_allclose(robot.match.T_base_dhbase, _rz(np.pi), atol=EXACT)
    np.testing.assert_allclose(robot.match.T_dhflange_tip, np.eye(4), atol=EXACT)
    q = _q(rng, UR5E, 6)
    T = forward_kinematics(robot, q)
    np.testing.assert_allclose(T, _rz(np.pi) @ forward_kinematics(UR5E, q), atol=EXACT)
    for i in range(len(q)):
        res = solve_ik(robot, T[i], q_seed=q[i])
        assert res.reachable and res.method == "ur_analytic"
        np.testing.assert_allclose(res.q, q[i], atol=1e-7)
        np.testing.assert_allclose(forward_kinematics(robot, res.solutions), T[i][None].repeat(
            len(res.solutions), 0), atol=EXACT)  # fmt: skip
        ref = solve_ik(UR5E, _rz(np.pi).T @ T[i], q_seed=q[i]).solutions
        # Modulo 2 pi: a turn exactly pi from the seed is a tie either solver may break.
        diff = (res.solutions - ref + np.pi) % (2 * np.pi) - np.pi
        np.testing.assert_allclose(diff, 0.0, atol=1e-7)


def test_numeric_ik_on_the_urdf_chain_round_trips(ur5e_file, rng):
    """Without the match the numerical IK solves the URDF chain: the plan's poses are reachable
    and the joints reproduce them to 1e-9."""
    robot = load_urdf(ur5e_file, "base_link", "tool0", match_builtin=False)
    assert robot.ik_method == "numeric" and robot.match is None
    T = forward_kinematics(robot, _q(rng, UR5E, 2))
    rep = is_reachable(robot, T, position_tol=EXACT, rotation_tol=EXACT)
    assert rep.reachable.all()
    np.testing.assert_allclose(forward_kinematics(robot, rep.q), T, atol=EXACT)


def test_panda_urdf_equals_its_modified_dh_model_and_uses_numeric_ik(tmp_path, rng):
    """The Panda (modified DH) from URDF: FK equals the DH model's to 1e-9, joint limits read;
    no built-in closed form matches a 7-joint arm."""
    path = tmp_path / "panda.urdf"
    path.write_text(model_urdf(PANDA, "panda"))
    robot = load_urdf(path, "base_link_inertia", "tool0")
    assert robot.ik_method == "numeric" and robot.n_joints == 7
    np.testing.assert_allclose(robot.joint_upper, PANDA.joint_upper, atol=0)
    q = _q(rng, PANDA, 100)
    np.testing.assert_allclose(forward_kinematics(robot, q), forward_kinematics(PANDA, q),
                               atol=EXACT, rtol=0)  # fmt: skip


_TWO_LINK = """<?xml version="1.0"?>
<robot name="two">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="tip"/>
  <joint name="j1" type="{kind1}"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.2" rpy="0.1 0.2 0.3"/><axis xyz="{axis1}"/>{limit1}</joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0.6 0 0.8"/>
    <limit lower="-1" upper="1.5" effort="1" velocity="1"/></joint>
  <joint name="j3" type="fixed"><parent link="l2"/><child link="tip"/>
    <origin xyz="0.1 0.05 0" rpy="0 1.0 0"/></joint>
</robot>
"""
_LIMIT = '<limit lower="-2" upper="2" effort="1" velocity="1"/>'


def _two_link(tmp_path, kind1="revolute", axis1="0 1 0", limit1=_LIMIT):
    path = tmp_path / "two.urdf"
    path.write_text(_TWO_LINK.format(kind1=kind1, axis1=axis1, limit1=limit1))
    return path


@pytest.mark.parametrize("kind1", ["revolute", "continuous"])
def test_unaligned_and_continuous_axes_match_pinocchio(tmp_path, rng, kind1):
    """Axes off z (y, and 0.6 x + 0.8 z) and a continuous joint (range +-2 pi): FK equals
    Pinocchio's own, composed independently here, to 1e-9."""
    path = _two_link(tmp_path, kind1, limit1=_LIMIT if kind1 == "revolute" else "")
    robot = load_urdf(path, "base", "tip")
    lo = -2.0 if kind1 == "revolute" else -2 * np.pi
    np.testing.assert_allclose(robot.joint_lower, [lo, -1.0])
    pin = _pinocchio()
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    for q in rng.uniform(-1, 1, (10, 2)):
        x = pin.neutral(model)
        if kind1 == "revolute":
            x[0] = q[0]
        else:
            x[:2] = np.cos(q[0]), np.sin(q[0])
        x[-1] = q[1]
        pin.framesForwardKinematics(model, data, x)
        ref = data.oMf[model.getFrameId("tip")].homogeneous
        np.testing.assert_allclose(forward_kinematics(robot, q), ref, atol=EXACT)


def test_bad_urdf_input_is_a_one_line_error(tmp_path):
    """Missing file, not a URDF, an unknown link (the links listed), a base that is not an
    ancestor of the tip, a prismatic joint: each a HandEyeError naming the problem."""
    with pytest.raises(DatasetError, match="not found"):
        load_urdf(tmp_path / "none.urdf", "base", "tip")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot><link></robot")
    with pytest.raises(DatasetError, match="not a valid URDF"):
        load_urdf(bad, "base", "tip")
    path = _two_link(tmp_path)
    with pytest.raises(InvalidArgumentError, match="no link named 'tool0'; links: base, l1"):
        load_urdf(path, "base", "tool0")
    with pytest.raises(InvalidArgumentError, match="'tip' is not an ancestor of tip link 'l1'"):
        load_urdf(path, "tip", "l1")
    with pytest.raises(InvalidArgumentError, match="no joint moves between"):
        load_urdf(path, "l2", "tip")
    prismatic = _two_link(tmp_path, "prismatic")
    with pytest.raises(InvalidArgumentError, match="joint 'j1' on the chain is prismatic"):
        load_urdf(prismatic, "base", "tip")


@pytest.mark.parametrize("robot", [UR5E, PANDA], ids=lambda r: r.name)
def test_reader_equals_urdfdom_and_needs_no_pinocchio(monkeypatch, tmp_path, rng, robot):
    """A whole arm's URDF (fixed joints at both ends): the chain the package's reader compiles
    gives the poses urdfdom's model gives (Pinocchio's forward kinematics) to 1e-9, with its
    limits; and it loads with Pinocchio unimportable."""
    path = tmp_path / f"{robot.name}.urdf"
    path.write_text(model_urdf(robot, robot.name))
    ours = load_urdf(path, "base_link", "tool0")
    pin = _pinocchio()
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    base, tip = (model.getFrameId(n, pin.FrameType.BODY) for n in ("base_link", "tool0"))
    np.testing.assert_allclose(ours.joint_lower, model.lowerPositionLimit, atol=0)
    np.testing.assert_allclose(ours.joint_upper, model.upperPositionLimit, atol=0)
    for q in _q(rng, ours, 10):
        pin.framesForwardKinematics(model, data, q)
        ref = (data.oMf[base].inverse() * data.oMf[tip]).homogeneous
        np.testing.assert_allclose(forward_kinematics(ours, q), ref, atol=EXACT)
    monkeypatch.setitem(sys.modules, "pinocchio", None)
    again = load_urdf(path, "base_link", "tool0")
    np.testing.assert_array_equal(again.origins, ours.origins)


@pytest.mark.parametrize(
    ("joint", "match"),
    [
        ('<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/></joint>',
         r"joint 'j1': a revolute joint needs a <limit>: not a valid URDF"),
        ('<joint name="j1" type="hinge"><parent link="base"/><child link="l1"/></joint>',
         r"joint 'j1': type 'hinge' is not one of revolute"),
        ('<joint name="j1" type="fixed"><child link="l1"/></joint>',
         r"joint 'j1': no <parent link=...>"),
        ('<joint name="j1" type="continuous"><parent link="base"/><child link="l1"/>'
         '<axis xyz="0 0 0"/></joint>', r"axis xyz='0 0 0' is not a non-zero 3-vector"),
        ('<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>'
         '<limit lower="-1" upper="nan" effort="1" velocity="1"/></joint>',
         r"limit: upper='nan' is not a finite number"),
        ('<joint name="j1" type="fixed"><parent link="base"/><child link="l1"/></joint>'
         '<joint name="j2" type="fixed"><parent link="base"/><child link="l1"/></joint>',
         r"joint 'j2': a second joint with this child link 'l1'"),
    ],
)  # fmt: skip
def test_joints_urdfdom_refuses_are_refused(tmp_path, joint, match):
    """The joints urdfdom refuses (no limit on a revolute joint, an unknown type, no parent, a
    zero axis, a NaN limit, two parents of one link) are one-line DatasetErrors naming the
    joint."""
    path = tmp_path / "bad.urdf"
    path.write_text(f'<robot name="r"><link name="base"/><link name="l1"/>{joint}</robot>')
    with pytest.raises(DatasetError, match=match):
        load_urdf(path, "base", "l1")
