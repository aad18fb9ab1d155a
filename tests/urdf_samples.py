"""URDF text of a DH robot model, written for the tests from the model's own table.

The layout follows the published ROS descriptions of Universal Robots arms: a ``base_link`` with
a fixed ``base_link_inertia`` turned by pi about z (the DH base frame), one link per joint, and a
``flange`` / ``tool0`` pair at the end whose two fixed rotations cancel (a generic
rotation, away from the gimbal lock of rpy angles), so ``tool0`` is the
model's flange. A ``camera_mount`` branch off the last link makes the file a tree, not a chain.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from handeye.kinematics import RobotModel


def _origin(T: np.ndarray) -> str:
    """A URDF ``<origin>``: xyz in metres, rpy the fixed-axis roll, pitch, yaw in radians."""
    rpy = Rotation.from_matrix(T[:3, :3]).as_euler("xyz")
    xyz = " ".join(repr(float(v)) for v in T[:3, 3])
    return f'<origin xyz="{xyz}" rpy="{" ".join(repr(float(v)) for v in rpy)}"/>'


def _rz(th: float) -> np.ndarray:
    T = np.eye(4)
    T[:2, :2] = [[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]
    return T


def _rx(al: float) -> np.ndarray:
    T = np.eye(4)
    T[1:3, 1:3] = [[np.cos(al), -np.sin(al)], [np.sin(al), np.cos(al)]]
    return T


def _trans(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = x, y, z
    return T


def joint_origins(robot: RobotModel) -> list[np.ndarray]:
    """Fixed transforms before each joint (n) and after the last (the tip), such that
    ``T_base_flange(q) = O_1 Rz(q_1) O_2 Rz(q_2) ... O_n Rz(q_n) O_tip``."""
    n = robot.n_joints
    out = []
    prev = np.eye(4)  # the fixed part of the previous link (standard DH)
    for i in range(n):
        a, al, d, off = robot.a[i], robot.alpha[i], robot.d[i], robot.theta_offset[i]
        if robot.convention == "standard":  # Rz(q + off) Tz(d) Tx(a) Rx(al)
            out.append(prev @ _rz(off))
            prev = _trans(0, 0, d) @ _trans(a, 0, 0) @ _rx(al)
        else:  # Rx(al) Tx(a) Rz(q + off) Tz(d); Tz(d) commutes with Rz
            out.append(_rx(al) @ _trans(a, 0, 0) @ _trans(0, 0, d) @ _rz(off))
    tip = prev @ robot.T_last_flange if robot.convention == "standard" else robot.T_last_flange
    return [*out, tip]


def model_urdf(robot: RobotModel, name: str = "arm") -> str:
    """URDF text of ``robot`` (module docstring); joints ``joint_1`` .. ``joint_n``."""
    O = joint_origins(robot)
    n = robot.n_joints
    links = ["base_link", "base_link_inertia"] + [f"link_{i + 1}" for i in range(n)]
    parts = [f'<?xml version="1.0"?>\n<robot name="{name}">']
    parts += [f'  <link name="{x}"/>' for x in [*links, "flange", "tool0", "camera_mount"]]
    parts.append(
        '  <joint name="base_link-base_link_inertia" type="fixed"><parent link="base_link"/>'
        f'<child link="base_link_inertia"/>{_origin(_rz(np.pi))}</joint>'
    )
    for i in range(n):
        lo, hi = float(robot.joint_lower[i]), float(robot.joint_upper[i])
        parts.append(
            f'  <joint name="joint_{i + 1}" type="revolute"><parent link="{links[i + 1]}"/>'
            f'<child link="{links[i + 2]}"/>{_origin(O[i])}<axis xyz="0 0 1"/>'
            f'<limit lower="{lo!r}" upper="{hi!r}" effort="150" velocity="3.14"/></joint>'
        )
    R_f = np.eye(4)
    R_f[:3, :3] = Rotation.from_euler("xyz", [1.2, 0.3, 1.4]).as_matrix()
    parts += [
        f'  <joint name="flange_fixed" type="fixed"><parent link="{links[-1]}"/>'
        f'<child link="flange"/>{_origin(O[n] @ R_f)}</joint>',
        '  <joint name="flange-tool0" type="fixed"><parent link="flange"/>'
        f'<child link="tool0"/>{_origin(np.linalg.inv(R_f))}</joint>',
        f'  <joint name="camera_mount_fixed" type="fixed"><parent link="{links[-1]}"/>'
        f'<child link="camera_mount"/>{_origin(_trans(0.05, 0.0, 0.02))}</joint>',
        "</robot>",
    ]
    return "\n".join(parts) + "\n"
