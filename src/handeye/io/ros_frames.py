"""Where a calibration goes in a tf tree the robot already publishes (:func:`camera_mount`).

A bag's ``/tf`` and ``/tf_static`` (or a URDF's fixed joints) often hold part of the camera
already: the driver's ``camera_link -> camera_color_optical_frame``, and sometimes a CAD mount
``tool0 -> camera_link``. tf gives each frame one parent, so the ROS files must not publish a
frame that has one under another parent. The rule, from the camera frame PnP works in (the
images' ``header.frame_id``) up through its parents:

- its topmost ancestor ``C`` not connected to the robot is published (the camera frame itself
  when the tree has no parent for it), under X's parent frame ``P`` (flange or base), at
  ``X @ inv(T_C_cam)``: tf composes ``P -> C -> ... -> cam`` back to X;
- when the camera's chain already hangs from the robot (a CAD mount ``J -> C``, ``J`` the first
  robot frame above the camera), the files publish that same link ``J -> C`` at
  ``T_J_P @ X @ inv(T_C_cam)`` (``T_J_P`` from the tree, which must not move): a replacement
  of the CAD mount, never a second parent; the CAD mount's own ``T_P_cam`` is kept to say how
  far it is from the calibration.

Frames and units: ``T_a_b`` is frame b's pose in frame a, metres.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from handeye.errors import InvalidArgumentError
from handeye.geometry.se3 import pose_distance
from handeye.io.ros import RosExport
from handeye.io.tf_tree import TfTree, frame_name
from handeye.setup import Setup

__all__ = ["CameraMount", "camera_mount", "tf_export"]


@dataclass(frozen=True, eq=False)
class CameraMount:
    """What the ROS files publish for a camera in an existing tree.

    Attributes
    ----------
    camera : str
        The frame PnP works in (the images' frame id).
    child, parent : str
        The published link ``parent -> child``.
    T_child_cam : ndarray, shape (4, 4), or None
        The camera frame's pose in ``child`` (from the tree); None when ``child`` is the camera.
    T_parent_xparent : ndarray, shape (4, 4), or None
        X's parent frame's pose in ``parent`` (from the tree); None when they are one frame.
    T_xparent_cam_cad : ndarray, shape (4, 4), or None
        The tree's own mount of the camera (a CAD model's), as X is: None when it has none.
    """

    camera: str
    child: str
    parent: str
    T_child_cam: NDArray[np.float64] | None
    T_parent_xparent: NDArray[np.float64] | None
    T_xparent_cam_cad: NDArray[np.float64] | None

    def cad_difference(self, X: NDArray[np.float64]) -> tuple[float, float] | None:
        """``(mm, deg)`` between the tree's mount and X, or None without one."""
        if self.T_xparent_cam_cad is None:
            return None
        rot, pos = pose_distance(self.T_xparent_cam_cad, X)
        return 1e3 * float(pos), float(np.degrees(rot))

    def describe(self, X: NDArray[np.float64]) -> list[str]:
        """One line per fact a user should read: what is published and why, the CAD check."""
        via = (
            ""
            if self.T_child_cam is None
            else f" (the tree's {self.child} -> {self.camera} composed)"
        )
        lines = [f"publishing {self.parent} -> {self.child}{via}"]
        diff = self.cad_difference(X)
        if diff is not None:
            lines.append(
                f"the tree already mounts {self.child} under {self.parent} (a CAD mount): the "
                f"files replace that link; stop publishing the old one (tf takes one parent). The "
                f"CAD mount is {diff[0]:.2f} mm / {diff[1]:.3f} deg from the calibration"
            )
        return lines


def camera_mount(tree: TfTree, camera: str, x_parent: str, t: float) -> CameraMount:
    """Where the calibration of ``camera`` (X's child) goes in ``tree`` (see the module
    docstring); ``x_parent`` is X's parent frame (flange eye-in-hand, base eye-to-hand) and
    ``t`` a time (s) at which the tree's links are looked up.

    Raises
    ------
    InvalidArgumentError
        The camera is above X's parent in the tree, or the camera's chain hangs from the robot
        through links that move relative to X's parent (the tree mounts the camera in the other
        setup's place).
    """
    camera, x_parent = frame_name(camera), frame_name(x_parent)
    known = set(tree.frames)
    up = tree.ancestors(camera) if camera in known else [camera]
    robot = set(tree.ancestors(x_parent)) if x_parent in known else {x_parent}
    joined = [k for k, f in enumerate(up) if f in robot]
    if not joined:  # the camera's own tree is apart from the robot's
        child = up[-1]
        return CameraMount(camera, child, x_parent, _lookup(tree, child, camera, t), None, None)
    j = joined[0]
    if j == 0:
        raise InvalidArgumentError(
            f"tf: the camera frame {camera} is {x_parent}'s ancestor in the tree; give the frame "
            "the images are in (--camera-frame)"
        )
    parent, child = up[j], up[j - 1]
    T_parent_x = _static(tree, parent, x_parent, t, camera)
    cad = tree.lookup(x_parent, camera, [t])[0]
    return CameraMount(camera, child, parent, _lookup(tree, child, camera, t), T_parent_x, cad)


def _lookup(tree: TfTree, a: str, b: str, t: float) -> NDArray[np.float64] | None:
    return None if a == b else tree.lookup(a, b, [t])[0]


def _static(tree: TfTree, a: str, b: str, t: float, camera: str) -> NDArray[np.float64] | None:
    """``T_a_b`` when the tree's links between them never move; None when a is b."""
    if a == b:
        return None
    moving = [k for side in tree.chain(a, b) for k in side if k.t is not None]
    if moving:
        raise InvalidArgumentError(
            f"tf: the tree mounts the camera ({camera}) under {a}, which moves relative to {b} "
            f"(through {moving[0].parent} -> {moving[0].child}): the tree's camera is in the "
            "other setup's place; check --setup, or the frames"
        )
    return tree.lookup(a, b, [t])[0]


def tf_export(
    ros: RosExport,
    setup: Setup | str,
    tree: TfTree,
    image_frame: str | None,
    t: float,
    *,
    chosen: bool,
) -> tuple[RosExport, CameraMount | None]:
    """What the ROS files publish for a data set that comes with a tf tree (a bag's).

    ``ros`` holds the user's options. Unless the user ``chosen`` the camera frame (a camera
    frame or camera-link option), the camera frame is ``image_frame`` (the images' frame id;
    ``ros.frames.camera`` when None) placed by :func:`camera_mount`. A chosen frame is checked
    only: it may not have another parent in the tree; given without its link transform, the
    tree's ``T_frame_cam`` is used when the frame is above the images' frame.

    Raises
    ------
    InvalidArgumentError
        The published frame already has another parent in the tree, or :func:`camera_mount`'s
        refusals.
    """
    setup = Setup.parse(setup)
    x_parent = ros.frames.parent(setup)
    if chosen:
        return _checked(ros, tree, image_frame, x_parent, t), None
    mount = camera_mount(tree, image_frame or ros.frames.camera, x_parent, t)
    role = "flange" if setup is Setup.EYE_IN_HAND else "base"
    frames = replace(ros.frames, camera=mount.child, **{role: mount.parent})
    replaces = mount.T_xparent_cam_cad is not None
    export = RosExport(frames, mount.T_child_cam, ros.namespace, mount.T_parent_xparent, replaces)
    return export, mount


def _checked(
    ros: RosExport, tree: TfTree, image_frame: str | None, x_parent: str, t: float
) -> RosExport:
    """The user's export, refused when its child has another parent in the tree."""
    child = frame_name(ros.frames.camera)
    link = tree.links.get(child)
    if link is not None and link.parent != frame_name(x_parent):
        raise InvalidArgumentError(
            f"--camera-frame {child}: the bag's tf already gives it the parent {link.parent}; tf "
            f"takes one parent: leave the camera options out (the tree's frames are then used) "
            "or publish a frame without a parent"
        )
    up = tree.ancestors(image_frame) if image_frame else []
    if ros.T_camlink_cam is None and image_frame and child != image_frame and child in up:
        return replace(ros, T_camlink_cam=tree.lookup(child, image_frame, [t])[0])
    return ros
