"""link_transform: the fixed chain between two URDF links, against the composed truth."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from handeye.errors import InvalidArgumentError
from handeye.geometry.se3 import make_transform
from handeye.io.urdf_chain import link_transform

#: A RealSense-like camera: base link -> link -> color frame -> color optical frame, and a
#: moving joint elsewhere.
URDF = """<?xml version="1.0"?>
<robot name="cam">
  <link name="camera_bottom_screw_frame"/><link name="camera_link"/>
  <link name="camera_color_frame"/><link name="camera_color_optical_frame"/>
  <link name="pan"/>
  <joint name="screw_to_link" type="fixed">
    <parent link="camera_bottom_screw_frame"/><child link="camera_link"/>
    <origin xyz="0.0106 0.0175 0.0125" rpy="0 0 0"/>
  </joint>
  <joint name="link_to_color" type="fixed">
    <parent link="camera_link"/><child link="camera_color_frame"/>
    <origin xyz="0 0.015 0" rpy="0.001 -0.002 0.003"/>
  </joint>
  <joint name="color_to_optical" type="fixed">
    <parent link="camera_color_frame"/><child link="camera_color_optical_frame"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>
  <joint name="pan_joint" type="revolute">
    <parent link="camera_color_optical_frame"/><child link="pan"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
</robot>
"""


def _T(xyz, rpy):
    return make_transform(Rotation.from_euler("xyz", rpy).as_matrix(), xyz)


@pytest.fixture
def urdf(tmp_path):
    p = tmp_path / "cam.urdf"
    p.write_text(URDF)
    return p


def test_chain_is_the_product_of_the_joint_origins(urdf):
    """camera_link -> optical is the color joint's origin times the optical joint's; a link to
    itself is the identity."""
    truth = _T([0, 0.015, 0], [0.001, -0.002, 0.003]) @ _T([0, 0, 0], [-np.pi / 2, 0, -np.pi / 2])
    T = link_transform(urdf, "camera_link", "camera_color_optical_frame")
    np.testing.assert_allclose(T, truth, atol=1e-15)
    T3 = link_transform(urdf, "camera_bottom_screw_frame", "camera_color_optical_frame")
    np.testing.assert_allclose(T3, _T([0.0106, 0.0175, 0.0125], [0, 0, 0]) @ truth, atol=1e-15)
    np.testing.assert_array_equal(link_transform(urdf, "camera_link", "camera_link"), np.eye(4))


@pytest.mark.parametrize(
    ("parent", "child", "message"),
    [
        ("camera_lnk", "camera_color_optical_frame", "--camera-link: no link 'camera_lnk'"),
        ("camera_color_optical_frame", "camera_link", "is not below 'camera_color_optical_frame'"),
        ("camera_link", "pan", "joint 'pan_joint' is 'revolute', not fixed"),
    ],
)
def test_bad_links_are_one_line_errors(urdf, parent, child, message):
    """An unknown link (with a suggestion), a child above its parent and a moving joint on the
    way each raise one line naming them."""
    with pytest.raises(InvalidArgumentError, match=message) as exc:
        link_transform(urdf, parent, child)
    assert "\n" not in str(exc.value)
    if parent == "camera_lnk":
        assert "did you mean 'camera_link'" in str(exc.value)


def test_xacro_and_non_urdf_files_are_refused(tmp_path):
    """An unexpanded xacro value, a non-URDF root and non-XML each say what to do."""
    xacro = tmp_path / "a.urdf.xacro"
    xacro.write_text(URDF.replace('xyz="0 0.015 0"', 'xyz="0 ${offset} 0"'))
    with pytest.raises(InvalidArgumentError, match="run xacro on it first"):
        link_transform(xacro, "camera_link", "camera_color_optical_frame")
    (tmp_path / "b.xml").write_text("<sdf/>")
    with pytest.raises(InvalidArgumentError, match="has root <sdf>, a URDF has <robot>"):
        link_transform(tmp_path / "b.xml", "a", "b")
    (tmp_path / "c.urdf").write_text("<robot>")
    with pytest.raises(InvalidArgumentError, match="is not XML"):
        link_transform(tmp_path / "c.urdf", "a", "b")
