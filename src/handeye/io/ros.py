"""Writers of a calibration for ROS users: easy_handeye YAML, ROS 2 launch file, URDF joint.

The transform written is X: eye-in-hand ``T_flange_cam`` (parent = the robot's flange frame,
child = the camera frame), eye-to-hand ``T_base_cam`` (parent = the robot's base frame). The
camera frame is the one PnP works in (OpenCV's optical frame: x right, y down, z forward), so
the default child name is ``camera_optical_frame``. When the camera's driver already publishes
``camera_link -> optical frame`` (``T_camlink_cam``), the optical frame must not get a second
parent: the files then publish ``camera_link`` at ``X @ inv(T_camlink_cam)``
(:func:`published_transform`), and tf composes the chain back to X.

External conventions translated here (and nowhere else):

- quaternions are written **xyzw** (ROS ``geometry_msgs/Quaternion``, easy_handeye), translated
  from our wxyz with w >= 0;
- URDF ``rpy`` are fixed-axis roll-pitch-yaw, ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``;
- easy_handeye (ROS 1) stores ``eye_on_hand``, the two frame names and ``transformation: {x, y,
  z, qx, qy, qz, qw}`` (metres) and the calibration's ``namespace`` (``/<name>/``; its
  publisher looks for ``~/.ros/easy_handeye/<name>.yaml``, ``<name>`` being
  ``<namespace_prefix>_eye_on_hand`` or ``_eye_on_base``); easy_handeye2 (ROS 2) stores
  ``parameters`` and ``transform: {translation: {x, y, z}, rotation: {x, y, z, w}}``;
- the URDF file is a standalone ``<robot>`` (both links and the fixed joint); the xacro file
  defines a macro with ``parent`` / ``child`` parameters that adds the joint to the user's
  robot (``xacro:include`` then a call of the macro).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, fields
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
import yaml
from numpy.typing import ArrayLike, NDArray

from handeye.errors import InvalidArgumentError
from handeye.geometry.checks import check_transform
from handeye.geometry.se3 import invert
from handeye.geometry.so3 import quat_wxyz_from_matrix
from handeye.io.result_file import rpy_from_matrix
from handeye.setup import Setup

__all__ = [
    "FRAME_NAME_PATTERN",
    "REPLACES_NOTE",
    "ROS_FILES",
    "XACRO_MACRO",
    "RosExport",
    "RosFrames",
    "default_namespace",
    "easy_handeye2_dict",
    "easy_handeye_dict",
    "frame_name_error",
    "launch_file_text",
    "published_transform",
    "quat_xyzw_from_transform",
    "rpy_from_transform",
    "urdf_joint_text",
    "write_ros_files",
    "xacro_macro_text",
]


#: A frame name as tf2 and the generated files take it: segments of letters, digits and ``_``
#: (not starting with a digit) separated by ``/``, and no leading ``/`` (tf2's
#: ``BufferCore::validateFrameId`` refuses an empty frame id and one starting with ``/``: a
#: ``/tool0`` published by the launch file never joins the robot's ``tool0``). Anything else
#: (quotes, spaces, newlines) could break or inject code into the generated launch file.
FRAME_NAME_PATTERN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*")


def frame_name_error(value: object, what: str) -> str | None:
    """Why ``value`` is not a tf2 frame name (:data:`FRAME_NAME_PATTERN`), as one line starting
    with ``what`` and ending with the fix (the name tf2 takes when one is near); None: it is."""
    if isinstance(value, str) and FRAME_NAME_PATTERN.fullmatch(value):
        return None
    shown = repr(value) if len(repr(value)) <= 80 else repr(value)[:77] + "..."
    head = f"{what}: {shown} is not a ROS frame name"
    near = re.sub(r"[\s.\-]+", "_", value.strip().strip("/")) if isinstance(value, str) else ""
    near_ok = len(near) <= 80 and FRAME_NAME_PATTERN.fullmatch(near) is not None
    if near_ok and isinstance(value, str) and value.startswith("/"):
        return f"{head}: tf2 refuses a leading '/' (ROS 1 style); give {near!r}"
    rule = "use letters, digits and '_' (not starting with a digit), segments separated by '/'"
    return f"{head}: {rule}" + (f"; e.g. {near!r}" if near_ok else "")


@dataclass(frozen=True)
class RosFrames:
    """ROS frame names of the calibration.

    Attributes
    ----------
    base : str
        The robot's base frame (parent of X eye-to-hand).
    flange : str
        The robot's flange / tool frame (parent of X eye-in-hand).
    camera : str
        The camera frame PnP works in (child of X).
    target : str
        The board's frame (easy_handeye's ``tracking_marker_frame``).
    """

    base: str = "base_link"
    flange: str = "tool0"
    camera: str = "camera_optical_frame"
    target: str = "calibration_target"

    def __post_init__(self) -> None:
        for f in fields(self):
            flag = "" if f.name == "target" else f" (--{f.name}-frame)"
            error = frame_name_error(getattr(self, f.name), f"{f.name} frame{flag}")
            if error is not None:
                raise InvalidArgumentError(error)

    def parent(self, setup: Setup | str) -> str:
        """The frame X is expressed in: flange (eye-in-hand) or base (eye-to-hand)."""
        return self.flange if Setup.parse(setup) is Setup.EYE_IN_HAND else self.base


def default_namespace(setup: Setup | str) -> str:
    """easy_handeye's namespace of a calibration launched with its default prefix:
    ``/easy_handeye_eye_on_hand/`` or ``/easy_handeye_eye_on_base/``."""
    hand = Setup.parse(setup) is Setup.EYE_IN_HAND
    return f"/easy_handeye_{'eye_on_hand' if hand else 'eye_on_base'}/"


def _namespace(name: str) -> str:
    """A ROS namespace as easy_handeye stores it (``/a/b/``), or an error naming the option."""
    stripped = name.strip("/")
    if not stripped or not FRAME_NAME_PATTERN.fullmatch(stripped):
        raise InvalidArgumentError(
            f"--easy-handeye-namespace: {name!r} is not a ROS namespace: use letters, digits "
            "and '_' (not starting with a digit), segments separated by '/'"
        )
    return f"/{stripped}/"


@dataclass(frozen=True, eq=False)
class RosExport:
    """What the ROS files publish: frame names, the camera link's optical frame, a namespace.

    Attributes
    ----------
    frames : RosFrames
        The frame names; ``frames.camera`` is the published child (the camera link when
        ``T_camlink_cam`` is given, else the optical frame).
    T_camlink_cam : ndarray, shape (4, 4), or None
        Pose of the optical frame (the one PnP works in) in the published camera frame, metres,
        as the camera's driver or URDF publishes it; None: the child is the optical frame.
    namespace : str or None
        easy_handeye's calibration namespace (``/name/``); None: :func:`default_namespace`.
    T_parent_xparent : ndarray, shape (4, 4), or None
        Pose of X's own parent frame (flange or base) in the published parent frame
        (``frames.flange`` or ``frames.base``), when that is another frame above it in the
        robot's tf tree (where an existing camera mount hangs,
        :func:`handeye.io.ros_frames.camera_mount`); None: the same frame.
    replaces : bool
        The published link exists already in the robot's tree (a CAD mount): every file says
        to remove or stop publishing that one (:data:`REPLACES_NOTE`).
    """

    frames: RosFrames = field(default_factory=RosFrames)
    T_camlink_cam: NDArray[np.float64] | None = None
    namespace: str | None = None
    T_parent_xparent: NDArray[np.float64] | None = None
    replaces: bool = False

    def __post_init__(self) -> None:
        if self.T_camlink_cam is not None:
            T = check_transform(self.T_camlink_cam, "T_camlink_cam (--camera-link-to-optical)")
            object.__setattr__(self, "T_camlink_cam", T)
        if self.T_parent_xparent is not None:
            T = check_transform(self.T_parent_xparent, "T_parent_xparent")
            object.__setattr__(self, "T_parent_xparent", T)
        if self.namespace is not None:
            object.__setattr__(self, "namespace", _namespace(self.namespace))

    def published(self, X: ArrayLike) -> np.ndarray:
        """The published link's transform for X (:func:`published_transform`), metres."""
        return published_transform(X, self.T_camlink_cam, self.T_parent_xparent)


def published_transform(
    X: ArrayLike,
    T_camlink_cam: ArrayLike | None = None,
    T_parent_xparent: ArrayLike | None = None,
) -> np.ndarray:
    """The pose of the published camera frame in the published parent frame, metres.

    ``T_parent_xparent @ X @ inv(T_camlink_cam)``: the camera link's pose, so that tf's
    ``parent -> camera_link -> optical`` chain composes back to X; X itself when both are None
    (the parent is X's own, flange or base, and the child is the optical frame).
    """
    X = check_transform(X, "X")
    if T_camlink_cam is not None:
        X = X @ invert(check_transform(T_camlink_cam, "T_camlink_cam"))
    if T_parent_xparent is not None:
        X = check_transform(T_parent_xparent, "T_parent_xparent") @ X
    return X


def quat_xyzw_from_transform(X: ArrayLike) -> list[float]:
    """Rotation of X (4, 4) as a ROS quaternion [x, y, z, w] with w >= 0."""
    w, x, y, z = quat_wxyz_from_matrix(check_transform(X, "X")[:3, :3])
    return [float(x), float(y), float(z), float(w)]


def rpy_from_transform(X: ArrayLike) -> list[float]:
    """URDF roll, pitch, yaw (radians) of X: ``R = Rz(yaw) Ry(pitch) Rx(roll)``."""
    R = check_transform(X, "X")[:3, :3]
    return [float(v) for v in rpy_from_matrix(R)]


def easy_handeye_dict(
    X: ArrayLike, setup: Setup | str, frames: RosFrames, namespace: str | None = None
) -> dict:
    """easy_handeye's (ROS 1) calibration dictionary, as its ``HandeyeCalibration.to_dict``.

    Current easy_handeye reads ``parameters`` (a ``HandeyeCalibrationParameters``) and
    ``transformation``; releases before 0.4 read the flat ``eye_on_hand``, frame and
    ``transformation`` keys. Both are written, so either version loads the file. The
    transformation is ``robot_effector_frame -> tracking_base_frame`` (eye-on-hand) or
    ``robot_base_frame -> tracking_base_frame`` (eye-on-base): the pose of the camera in the
    parent frame, metres and an xyzw quaternion. ``namespace`` is the calibration's namespace
    (default :func:`default_namespace`): easy_handeye's publisher stores the parameters under it.
    """
    setup = Setup.parse(setup)
    ns = default_namespace(setup) if namespace is None else _namespace(namespace)
    X = check_transform(X, "X")
    qx, qy, qz, qw = quat_xyzw_from_transform(X)
    x, y, z = (float(v) for v in X[:3, 3])
    eye_on_hand = setup is Setup.EYE_IN_HAND
    out = {
        "parameters": {
            "namespace": ns,
            "move_group_namespace": "/",
            "move_group": "manipulator",
            "eye_on_hand": eye_on_hand,
            "robot_base_frame": frames.base,
            "robot_effector_frame": frames.flange,
            "tracking_base_frame": frames.camera,
            "tracking_marker_frame": frames.target,
        },
        "eye_on_hand": eye_on_hand,
        "tracking_base_frame": frames.camera,
        "transformation": {"x": x, "y": y, "z": z, "qx": qx, "qy": qy, "qz": qz, "qw": qw},
    }
    key = "robot_effector_frame" if eye_on_hand else "robot_base_frame"
    out[key] = frames.parent(setup)
    return out


def easy_handeye2_dict(X: ArrayLike, setup: Setup | str, frames: RosFrames, name: str) -> dict:
    """easy_handeye2's (ROS 2) calibration dictionary."""
    setup = Setup.parse(setup)
    X = check_transform(X, "X")
    qx, qy, qz, qw = quat_xyzw_from_transform(X)
    x, y, z = (float(v) for v in X[:3, 3])
    return {
        "parameters": {
            "name": name,
            "calibration_type": "eye_in_hand" if setup is Setup.EYE_IN_HAND else "eye_on_base",
            "robot_base_frame": frames.base,
            "robot_effector_frame": frames.flange,
            "tracking_base_frame": frames.camera,
            "tracking_marker_frame": frames.target,
        },
        "transform": {
            "translation": {"x": x, "y": y, "z": z},
            "rotation": {"x": qx, "y": qy, "z": qz, "w": qw},
        },
    }


#: What each ROS file says when its link replaces one the robot publishes already.
REPLACES_NOTE = (
    "This link replaces the one your robot already publishes between these frames (a CAD "
    "mount): remove that joint, or stop publishing it; tf takes one parent per frame."
)


def launch_file_text(
    X: ArrayLike, setup: Setup | str, frames: RosFrames, replaces: bool = False
) -> str:
    """A ROS 2 Python launch file publishing X with ``tf2_ros static_transform_publisher``;
    ``replaces``: its comment says :data:`REPLACES_NOTE`."""
    setup = Setup.parse(setup)
    X = check_transform(X, "X")
    qx, qy, qz, qw = quat_xyzw_from_transform(X)
    x, y, z = (float(v) for v in X[:3, 3])
    args = [
        ("--x", x),
        ("--y", y),
        ("--z", z),
        ("--qx", qx),
        ("--qy", qy),
        ("--qz", qz),
        ("--qw", qw),
    ]
    parent = frames.parent(setup)
    # Every value goes in through repr(): a Python literal, whatever the string holds.
    pairs = [(k, repr(v)) for k, v in args]
    pairs += [("--frame-id", parent), ("--child-frame-id", frames.camera)]
    lines = "\n".join(f"                {k!r}, {v!r}," for k, v in pairs)
    note = f"# {REPLACES_NOTE}\n" if replaces else ""
    return f"""# Publish the hand-eye calibration written by handeye ({setup.value}):
# {parent!r} -> {frames.camera!r}. Run: ros2 launch handeye_calibration.launch.py
{note}
from launch import LaunchDescription
from launch_ros.actions import Node


def generate_launch_description():
    return LaunchDescription([
        Node(
            package="tf2_ros",
            executable="static_transform_publisher",
            name="handeye_calibration_publisher",
            arguments=[
{lines}
            ],
        ),
    ])
"""


_URDF_OPTICAL_NOTE = (
    "     The child is the optical frame PnP works in (x right, y down, z forward). If your\n"
    "     camera driver publishes camera_link to that optical frame, calibrate again with\n"
    "     the camera link to optical transform (option camera-link-to-optical or\n"
    "     camera-urdf) and the child becomes camera_link, so the optical frame keeps one parent."
)
_URDF_LINK_NOTE = (
    "     The child is the camera link: its pose is the calibrated optical frame's composed\n"
    "     with the inverse of the given camera link to optical frame transform."
)


def _origin(X: np.ndarray) -> str:
    """A URDF ``<origin>`` of X: translation (metres) and fixed-axis roll, pitch, yaw (radians),
    each number as ``repr`` prints it (round-trips to the last bit)."""
    xyz = " ".join(f"{float(v)!r}" for v in X[:3, 3])
    rpy = " ".join(f"{v!r}" for v in rpy_from_transform(X))
    return f'<origin xyz="{xyz}" rpy="{rpy}"/>'


def _urdf_comment(
    setup: Setup, parent: str, child: str, use: str, child_is_link: bool, replaces: bool = False
) -> str:
    """The leading comment of the URDF files (well-formed: it holds no ``--``)."""
    note = f"\n     {REPLACES_NOTE}" if replaces else ""
    return (
        f"<!-- Hand-eye calibration ({setup}) written by handeye: the pose of {child} in "
        f"{parent}.\n     {use}\n"
        f"{_URDF_LINK_NOTE if child_is_link else _URDF_OPTICAL_NOTE}{note} -->\n"
    )


def urdf_joint_text(
    X: ArrayLike,
    setup: Setup | str,
    frames: RosFrames,
    name: str = "handeye",
    child_is_link: bool = False,
    replaces: bool = False,
) -> str:
    """A standalone URDF ``<robot>``: the two links and one fixed joint placing the camera frame
    at X in its parent (flange eye-in-hand, base eye-to-hand).

    It loads by itself (``robot_state_publisher``, RViz, ``urdf_parser_py``) to show or publish
    the calibrated mount; to add the mount to a robot that already has both links, use the
    macro of :func:`xacro_macro_text`. The joint's ``origin`` holds X's translation (metres) and
    fixed-axis roll, pitch, yaw (radians). ``child_is_link``: X is already the camera link's
    pose (:func:`published_transform`).
    """
    setup = Setup.parse(setup)
    X = check_transform(X, "X")
    parent, child = frames.parent(setup), frames.camera
    use = (
        "Load it by itself (robot_state_publisher, RViz); to add the mount to your robot, use\n"
        "     handeye_calibration.urdf.xacro."
    )
    return (
        '<?xml version="1.0"?>\n'
        + _urdf_comment(setup, parent, child, use, child_is_link, replaces)
        + '<robot name="handeye_calibration">\n'
        f"  <link name={quoteattr(parent)}/>\n"
        f"  <link name={quoteattr(child)}/>\n"
        f'  <joint name={quoteattr(f"{name}_camera_joint")} type="fixed">\n'
        f"    <parent link={quoteattr(parent)}/>\n"
        f"    <child link={quoteattr(child)}/>\n"
        f"    {_origin(X)}\n"
        "  </joint>\n"
        "</robot>\n"
    )


#: The ROS files :func:`write_ros_files` writes, by kind: (file name, how a user loads it; with
#: ``{namespace}``, easy_handeye's namespace without slashes, and ``{name}``, easy_handeye2's
#: calibration name, to fill in).
ROS_FILES = {
    "yaml": (
        "result.yaml",
        "easy_handeye (ROS 1): copy to ~/.ros/easy_handeye/{namespace}.yaml, then roslaunch "
        "easy_handeye publish.launch (or pass calibration_file:=<this file>)",
    ),
    "yaml2": (
        "result_easy_handeye2.yaml",
        "easy_handeye2 (ROS 2): copy to ~/.ros2/easy_handeye2/calibrations/{name}.calib, then "
        "ros2 launch easy_handeye2 publish.launch.py name:={name}",
    ),
    "launch": (
        "handeye_calibration.launch.py",
        "ROS 2: ros2 launch handeye_calibration.launch.py (a tf2_ros static_transform_publisher)",
    ),
    "urdf": (
        "handeye_calibration.urdf",
        "a standalone URDF of the two frames: robot_state_publisher or RViz",
    ),
    "xacro": (
        "handeye_calibration.urdf.xacro",
        'in your robot\'s xacro: <xacro:include filename=".../handeye_calibration.urdf.xacro"/>'
        ' then <xacro:handeye_camera_mount parent="..." child="..."/>',
    ),
}

#: The name of the macro in ``handeye_calibration.urdf.xacro``.
XACRO_MACRO = "handeye_camera_mount"


def xacro_macro_text(
    X: ArrayLike,
    setup: Setup | str,
    frames: RosFrames,
    child_is_link: bool = False,
    replaces: bool = False,
) -> str:
    """A xacro file defining the macro :data:`XACRO_MACRO` with parameters ``parent`` and
    ``child`` (defaults: the calibration's frames): one fixed joint ``${child}_handeye_joint``
    placing ``child`` at X in ``parent`` (metres, fixed-axis rpy in radians).

    Use: ``<xacro:include filename=".../handeye_calibration.urdf.xacro"/>`` then
    ``<xacro:handeye_camera_mount parent="tool0" child="camera_link"/>`` in a robot that has
    both links. ``child_is_link``: X is already the camera link's pose.
    """
    setup = Setup.parse(setup)
    X = check_transform(X, "X")
    parent, child = frames.parent(setup), frames.camera
    use = (
        '<xacro:include filename=".../handeye_calibration.urdf.xacro"/>, then\n'
        f'     <xacro:{XACRO_MACRO} parent="{parent}" child="{child}"/> in a robot that has both '
        "links."
    )
    params = quoteattr(f"parent:={parent} child:={child}")
    return (
        '<?xml version="1.0"?>\n'
        + _urdf_comment(setup, parent, child, use, child_is_link, replaces)
        + '<robot xmlns:xacro="http://www.ros.org/wiki/xacro">\n'
        f'  <xacro:macro name="{XACRO_MACRO}" params={params}>\n'
        '    <joint name="${child}_handeye_joint" type="fixed">\n'
        '      <parent link="${parent}"/>\n'
        '      <child link="${child}"/>\n'
        f"      {_origin(X)}\n"
        "    </joint>\n"
        "  </xacro:macro>\n"
        "</robot>\n"
    )


def write_ros_files(
    X: ArrayLike,
    setup: Setup | str,
    out_dir: str | Path,
    frames: RosFrames | None = None,
    name: str = "",
    *,
    T_camlink_cam: ArrayLike | None = None,
    namespace: str | None = None,
    T_parent_xparent: ArrayLike | None = None,
    replaces: bool = False,
) -> dict[str, Path]:
    """Write ``result.yaml`` (easy_handeye), ``result_easy_handeye2.yaml``,
    ``handeye_calibration.launch.py``, ``handeye_calibration.urdf`` (standalone) and
    ``handeye_calibration.urdf.xacro`` (a macro) into ``out_dir``.

    Each file publishes ``frames.camera`` at :func:`published_transform` of X (metres): X itself,
    or the camera link's pose ``X @ inv(T_camlink_cam)`` when ``T_camlink_cam`` (the optical
    frame's pose in the camera link) is given. ``namespace``: easy_handeye's, see
    :func:`easy_handeye_dict`; ``name``: easy_handeye2's calibration name; ``replaces``: the
    link exists already in the robot's tree, and every file says :data:`REPLACES_NOTE`.

    Returns
    -------
    dict of str to Path
        The written files by kind (``"yaml"``, ``"yaml2"``, ``"launch"``, ``"urdf"``,
        ``"xacro"``).
    """
    setup = Setup.parse(setup)
    frames = frames or RosFrames()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    X = published_transform(X, T_camlink_cam, T_parent_xparent)
    paths = {kind: out / file for kind, (file, _) in ROS_FILES.items()}
    head = f"# {REPLACES_NOTE}\n" if replaces else ""
    paths["yaml"].write_text(
        head + yaml.safe_dump(easy_handeye_dict(X, setup, frames, namespace), sort_keys=False),
        encoding="utf-8",
    )
    eh2 = easy_handeye2_dict(X, setup, frames, name or "handeye")
    paths["yaml2"].write_text(head + yaml.safe_dump(eh2, sort_keys=False), encoding="utf-8")
    paths["launch"].write_text(launch_file_text(X, setup, frames, replaces), encoding="utf-8")
    link = T_camlink_cam is not None
    paths["urdf"].write_text(
        urdf_joint_text(X, setup, frames, child_is_link=link, replaces=replaces), "utf-8"
    )
    paths["xacro"].write_text(
        xacro_macro_text(X, setup, frames, child_is_link=link, replaces=replaces), "utf-8"
    )
    return paths
