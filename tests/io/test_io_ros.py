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


def _origin_matrix(xyz: str, rpy: str) -> np.ndarray:
    """A URDF origin's T_parent_child, rebuilt independently: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    roll, pitch, yaw = (float(v) for v in rpy.split())
    Rz, Ry, Rx = (
        Rotation.from_euler(a, v).as_matrix() for a, v in (("z", yaw), ("y", pitch), ("x", roll))
    )
    return make_transform(Rz @ Ry @ Rx, [float(v) for v in xyz.split()])


@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
def test_urdf_file_is_well_formed_and_rebuilds_x(tmp_path, X, setup):
    """The whole URDF file parses with xml.dom.minidom (what xacro uses) and urdf_parser_py
    (ROS's URDF reader); its fixed joint's origin xyz and fixed-axis rpy rebuild X."""
    import xml.dom.minidom

    from urdf_parser_py.urdf import URDF

    paths = write_ros_files(X, setup, tmp_path)
    text = paths["urdf"].read_text()
    dom = xml.dom.minidom.parse(str(paths["urdf"]))
    comments = [n for n in dom.childNodes if n.nodeType == n.COMMENT_NODE]
    assert comments and all("--" not in c.data for c in comments)
    robot = URDF.from_xml_string(text)
    (joint,) = robot.joints
    assert joint.type == "fixed" and joint.child == "camera_optical_frame"
    assert joint.parent == ("tool0" if setup == "eye_in_hand" else "base_link")
    # Standalone: both links are there, and the tree's root is the parent.
    assert sorted(link.name for link in robot.links) == sorted([joint.parent, joint.child])
    assert robot.get_root() == joint.parent
    xyz = " ".join(map(repr, joint.origin.xyz))
    rpy = " ".join(map(repr, joint.origin.rpy))
    np.testing.assert_allclose(_origin_matrix(xyz, rpy), X, atol=1e-12)
    np.testing.assert_allclose(rpy_from_transform(X), joint.origin.rpy, atol=0)


@pytest.mark.parametrize(
    ("call", "parent", "child"),
    [
        ('<xacro:handeye_camera_mount parent="flange" child="cam_link"/>', "flange", "cam_link"),
        ("<xacro:handeye_camera_mount/>", "tool0", "cam"),
    ],
)
def test_xacro_macro_joins_a_robot(tmp_path, X, call, parent, child):
    """xacro:include of the macro file, then a call with parent / child (or their defaults,
    the calibration's frames), adds one fixed joint at X to the including robot; the processed
    robot parses with urdf_parser_py."""
    import xacro
    from urdf_parser_py.urdf import URDF

    paths = write_ros_files(X, "eye_in_hand", tmp_path, RosFrames(flange="tool0", camera="cam"))
    main = tmp_path / "robot.urdf.xacro"
    main.write_text(
        '<?xml version="1.0"?>\n<robot name="cell" xmlns:xacro="http://www.ros.org/wiki/xacro">'
        f'<link name="{parent}"/><link name="{child}"/>'
        f'<xacro:include filename="{paths["xacro"]}"/>{call}</robot>'
    )
    robot = URDF.from_xml_string(xacro.process_file(str(main)).toxml())
    assert [j.name for j in robot.joints] == [f"{child}_handeye_joint"]
    assert robot.get_chain(parent, child, links=False) == [f"{child}_handeye_joint"]
    o = robot.joints[0].origin
    T = _origin_matrix(" ".join(map(repr, o.xyz)), " ".join(map(repr, o.rpy)))
    np.testing.assert_allclose(T, X, atol=1e-12)


@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
def test_camera_link_child_composes_back_to_x(tmp_path, rng, setup):
    """With the driver's camera_link -> optical transform, every file publishes camera_link at
    the composed truth T_parent_link, so parent -> camera_link -> optical gives back X."""
    T_parent_link = make_transform(
        Rotation.random(random_state=rng).as_matrix(), rng.normal(0, 0.2, 3)
    )
    # A RealSense-like link -> optical: 15 mm along y, then the optical rotation rpy (-90, 0, -90).
    T_link_cam = make_transform(
        Rotation.from_euler("xyz", [-90, 0, -90], degrees=True).as_matrix(), [0, 0.015, 0]
    )
    X = T_parent_link @ T_link_cam
    frames = RosFrames(camera="camera_link")
    paths = write_ros_files(X, setup, tmp_path, frames, T_camlink_cam=T_link_cam)
    t = yaml.safe_load(paths["yaml"].read_text())["transformation"]
    R = Rotation.from_quat([t["qx"], t["qy"], t["qz"], t["qw"]]).as_matrix()
    np.testing.assert_allclose(
        make_transform(R, [t["x"], t["y"], t["z"]]), T_parent_link, atol=1e-12
    )
    root = ET.parse(paths["urdf"]).getroot()
    origin = root.find("joint/origin")
    assert root.find("joint/child").get("link") == "camera_link"
    T = _origin_matrix(origin.get("xyz"), origin.get("rpy"))
    np.testing.assert_allclose(T, T_parent_link, atol=1e-12)
    np.testing.assert_allclose(T @ T_link_cam, X, atol=1e-12)
    assert "camera link" in paths["urdf"].read_text()


def test_easy_handeye_namespace_default_and_given(tmp_path, X):
    """result.yaml carries the namespace easy_handeye's publisher stores the calibration under:
    its launch files' default (easy_handeye_eye_on_hand / _eye_on_base) or the one given, as
    /name/; a malformed one is refused naming the option."""
    from handeye.errors import InvalidArgumentError

    for setup, ns in (("eye_in_hand", "/easy_handeye_eye_on_hand/"), ("eye_to_hand", None)):
        d = yaml.safe_load(write_ros_files(X, setup, tmp_path)["yaml"].read_text())
        assert d["parameters"]["namespace"] == (ns or "/easy_handeye_eye_on_base/")
    paths = write_ros_files(X, "eye_in_hand", tmp_path, namespace="cell_2/wrist_eye_on_hand")
    d = yaml.safe_load(paths["yaml"].read_text())
    assert d["parameters"]["namespace"] == "/cell_2/wrist_eye_on_hand/"
    with pytest.raises(InvalidArgumentError, match="--easy-handeye-namespace: 'a b'"):
        write_ros_files(X, "eye_in_hand", tmp_path, namespace="a b")
