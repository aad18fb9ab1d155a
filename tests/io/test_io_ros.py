"""ROS writers: easy_handeye YAML loads back to X, launch file parses, URDF is valid XML."""

from __future__ import annotations

import ast
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from handeye.geometry.se3 import make_transform
from handeye.io.ros import RosFrames, rpy_from_transform, write_ros_files


@pytest.fixture
def X(rng):
    return make_transform(Rotation.random(random_state=rng).as_matrix(), rng.normal(0, 0.2, 3))


@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
def test_easy_handeye_yaml_round_trip(tmp_path, X, setup):
    """result.yaml holds X as xyz + xyzw quaternion and the frames easy_handeye expects."""
    paths = write_ros_files(X, setup, tmp_path, RosFrames("base", "flange", "cam"))
    d = yaml.safe_load(paths["yaml"].read_text())
    t = d["transformation"]
    R = Rotation.from_quat([t["qx"], t["qy"], t["qz"], t["qw"]]).as_matrix()  # scipy: xyzw
    np.testing.assert_allclose(R, X[:3, :3], atol=1e-12)
    np.testing.assert_allclose([t["x"], t["y"], t["z"]], X[:3, 3], atol=1e-15)
    assert t["qw"] >= 0 and d["tracking_base_frame"] == "cam"
    assert d["eye_on_hand"] is (setup == "eye_in_hand")
    key = "robot_effector_frame" if setup == "eye_in_hand" else "robot_base_frame"
    assert d[key] == ("flange" if setup == "eye_in_hand" else "base")
    # Current easy_handeye: HandeyeCalibration.from_dict reads these two keys.
    p = d["parameters"]
    assert p["eye_on_hand"] is (setup == "eye_in_hand")
    assert (p["robot_base_frame"], p["robot_effector_frame"], p["tracking_base_frame"]) == (
        "base",
        "flange",
        "cam",
    )
    assert {"namespace", "move_group_namespace", "move_group", "tracking_marker_frame"} <= set(p)
    d2 = yaml.safe_load(paths["yaml2"].read_text())
    q = d2["transform"]["rotation"]
    R2 = Rotation.from_quat([q["x"], q["y"], q["z"], q["w"]]).as_matrix()
    np.testing.assert_allclose(R2, X[:3, :3], atol=1e-12)
    assert d2["parameters"]["calibration_type"] == (
        "eye_in_hand" if setup == "eye_in_hand" else "eye_on_base"
    )


def test_launch_file_parses_with_ros2_arguments(tmp_path, X):
    """The launch file is valid Python whose static_transform_publisher arguments give back X."""
    paths = write_ros_files(X, "eye_in_hand", tmp_path)
    tree = ast.parse(paths["launch"].read_text())
    lists = [n for n in ast.walk(tree) if isinstance(n, ast.List) and len(n.elts) == 18]
    assert len(lists) == 1
    args = [ast.literal_eval(e) for e in lists[0].elts]
    kv = dict(zip(args[::2], args[1::2], strict=True))
    assert kv["--frame-id"] == "tool0" and kv["--child-frame-id"] == "camera_optical_frame"
    q = [float(kv[k]) for k in ("--qx", "--qy", "--qz", "--qw")]
    np.testing.assert_allclose(Rotation.from_quat(q).as_matrix(), X[:3, :3], atol=1e-12)
    np.testing.assert_allclose([float(kv[k]) for k in ("--x", "--y", "--z")], X[:3, 3])


def test_urdf_joint_parses_and_rpy_rebuilds_x(tmp_path, X):
    """The URDF snippet is XML; origin rpy = fixed-axis roll, pitch, yaw of X."""
    paths = write_ros_files(X, "eye_to_hand", tmp_path)
    joint = ET.fromstring(paths["urdf"].read_text().split("-->", 1)[1])
    assert joint.tag == "joint" and joint.get("type") == "fixed"
    assert joint.find("parent").get("link") == "base_link"
    origin = joint.find("origin")
    xyz = [float(v) for v in origin.get("xyz").split()]
    roll, pitch, yaw = (float(v) for v in origin.get("rpy").split())
    Rz, Ry, Rx = (
        Rotation.from_euler(a, v).as_matrix() for a, v in (("z", yaw), ("y", pitch), ("x", roll))
    )
    np.testing.assert_allclose(Rz @ Ry @ Rx, X[:3, :3], atol=1e-12)
    np.testing.assert_allclose(xyz, X[:3, 3])
    np.testing.assert_allclose(rpy_from_transform(X), [roll, pitch, yaw])
