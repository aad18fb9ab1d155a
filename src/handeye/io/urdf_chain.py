"""A URDF file's joints, read by Python's XML parser (:func:`urdf_joints`: the one reader of a
URDF's text, for robot arms and camera chains alike), and the fixed transform between two links
(e.g. a camera's ``camera_link`` and its optical frame, :func:`link_transform`).

URDF conventions translated here: a joint's ``<origin xyz="x y z" rpy="r p y"/>`` is the pose of
its child link in its parent link, metres and radians, ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``
(fixed-axis roll, pitch, yaw); a missing ``origin``, ``xyz`` or ``rpy`` is zero. A joint's
``<axis xyz>`` (default ``1 0 0``) is in the joint frame, normalised as urdfdom does; revolute and
prismatic joints need a ``<limit>`` (``lower`` / ``upper`` default 0), as urdfdom requires;
``<mimic joint multiplier offset>`` (defaults 1 and 0) couples a joint to another. The rules
are urdfdom's (ROS's reference parser), which the tests compare against through Pinocchio.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from handeye.errors import DatasetError, HandEyeError, InvalidArgumentError
from handeye.geometry.se3 import make_transform
from handeye.io._common import did_you_mean
from handeye.io.poses import parse_number

__all__ = [
    "JOINT_TYPES",
    "URDF_MAX_BYTES",
    "UrdfJoint",
    "chain_joints",
    "link_transform",
    "urdf_joints",
    "urdf_links",
    "urdf_root",
]

#: Largest URDF file read (a robot's description is a few hundred kB; meshes are separate files).
URDF_MAX_BYTES = 20_000_000


def _origin(joint: ET.Element, where: str) -> NDArray[np.float64]:
    """The joint's origin as T_parent_child (4, 4), metres."""
    origin = joint.find("origin")
    values = []
    for key in ("xyz", "rpy"):
        text = "0 0 0" if origin is None else origin.get(key, "0 0 0")
        try:
            v = [parse_number(s) for s in text.split()]
        except ValueError:
            v = []
        if len(v) != 3 or not np.all(np.isfinite(v)):
            raise InvalidArgumentError(
                f"{where}: origin {key}={text!r} is not three numbers (a xacro file? run xacro "
                "on it first and pass the URDF it prints)"
            )
        values.append(v)
    from scipy.spatial.transform import Rotation  # imported when used (start-up time)

    R = Rotation.from_euler("xyz", values[1]).as_matrix()
    return make_transform(R, values[0])


def urdf_root(
    path: Path, prefix: str = "", error: type[HandEyeError] = InvalidArgumentError
) -> ET.Element:
    """The ``<robot>`` element of a URDF file read by Python's XML parser (bounded size), or an
    ``error`` of one line starting with ``prefix`` saying what is wrong: the one check of a
    URDF's text, before any C++ parser sees it."""
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise error(f"{prefix}cannot read {path} ({exc.strerror})") from None
    if size > URDF_MAX_BYTES:
        raise error(f"{prefix}{path} is {size} bytes, more than a URDF ({URDF_MAX_BYTES})")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise error(f"{prefix}{path} is not XML ({exc}): not a valid URDF") from None
    except OSError as exc:
        raise error(f"{prefix}cannot read {path} ({exc.strerror})") from None
    if root.tag != "robot":
        raise error(f"{prefix}{path} has root <{root.tag}>, a URDF has <robot>")
    return root


#: The joint types of the URDF specification.
JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")


@dataclass(frozen=True, eq=False)
class UrdfJoint:
    """One ``<joint>`` of a URDF.

    Attributes
    ----------
    name, type, parent, child : str
        The joint's name, type (one of :data:`JOINT_TYPES`) and its parent and child links.
    origin : ndarray, shape (4, 4)
        ``T_parent_child`` at zero joint angle (metres).
    axis : ndarray, shape (3,)
        The unit axis in the joint frame (revolute, continuous, prismatic).
    lower, upper : float or None
        The ``<limit>`` (radians or metres) of a revolute or prismatic joint, else None.
    mimic : tuple of (str, float, float) or None
        ``(master joint, multiplier, offset)``: the angle is ``multiplier * master + offset``.
    """

    name: str
    type: str
    parent: str
    child: str
    origin: NDArray[np.float64]
    axis: NDArray[np.float64]
    lower: float | None = None
    upper: float | None = None
    mimic: tuple[str, float, float] | None = None


def _numbers(element: ET.Element | None, names: tuple[str, ...], where: str) -> list[float]:
    """The attributes ``names`` of ``element`` as finite numbers (an absent one is 0, or 1 for
    a mimic's ``multiplier``)."""
    out = []
    for name in names:
        text = "1" if name == "multiplier" else "0"
        text = text if element is None else element.get(name, text)
        try:
            value = parse_number(text)
        except ValueError:
            value = float("nan")
        if not np.isfinite(value):
            raise DatasetError(f"{where}: {name}={text!r} is not a finite number")
        out.append(value)
    return out


def _joint(e: ET.Element, path: Path) -> UrdfJoint:
    """One joint element, checked as urdfdom checks it."""
    name = e.get("name", "")
    where = f"{path}: joint {name!r}"
    kind = e.get("type", "")
    if not name or kind not in JOINT_TYPES:
        raise DatasetError(
            f"{where}: type {kind!r} is not one of {', '.join(JOINT_TYPES)}: not a valid URDF"
            if name
            else f"{path}: a <joint> without a name: not a valid URDF"
        )
    links = [(e.find(tag), tag) for tag in ("parent", "child")]
    for link, tag in links:
        if link is None or not link.get("link"):
            raise DatasetError(f"{where}: no <{tag} link=...>: not a valid URDF")
    axis = np.array([1.0, 0.0, 0.0])
    if kind in ("revolute", "continuous", "prismatic") and e.find("axis") is not None:
        axis_text = e.find("axis").get("xyz", "1 0 0")  # type: ignore[union-attr]
        try:
            axis = np.array([parse_number(v) for v in axis_text.split()], dtype=float)
        except ValueError:
            axis = np.zeros(0)
        if axis.shape != (3,) or not np.all(np.isfinite(axis)) or not np.linalg.norm(axis) > 0:
            raise DatasetError(f"{where}: axis xyz={axis_text!r} is not a non-zero 3-vector")
    lower = upper = None
    if kind in ("revolute", "prismatic"):
        limit = e.find("limit")
        if limit is None:
            raise DatasetError(f"{where}: a {kind} joint needs a <limit>: not a valid URDF")
        lower, upper = _numbers(limit, ("lower", "upper"), f"{where}: limit")
    m = e.find("mimic")
    mimic = None
    if m is not None:
        mult, off = _numbers(m, ("multiplier", "offset"), f"{where}: mimic")
        mimic = (m.get("joint", ""), mult, off)
    return UrdfJoint(
        name=name,
        type=kind,
        parent=links[0][0].get("link", ""),  # type: ignore[union-attr]
        child=links[1][0].get("link", ""),  # type: ignore[union-attr]
        origin=_origin(e, where),
        axis=axis / np.linalg.norm(axis),
        lower=lower,
        upper=upper,
        mimic=mimic,
    )


def urdf_joints(root: ET.Element, path: Path) -> dict[str, UrdfJoint]:
    """Every joint of a URDF's ``<robot>`` element (:func:`urdf_root`), by its child link.

    Raises
    ------
    DatasetError
        A joint that urdfdom would refuse (no name or links, an unknown type, a revolute or
        prismatic joint without ``<limit>``, a non-numeric value), two joints of one name or
        one child link (the links must form a tree); the message names the joint.
    """
    joints: dict[str, UrdfJoint] = {}
    names: set[str] = set()
    for e in root.findall("joint"):  # the robot's own (a <transmission> names joints too)
        j = _joint(e, path)
        if j.name in names or j.child in joints:
            twice = "name" if j.name in names else f"child link {j.child!r}"
            raise DatasetError(
                f"{path}: joint {j.name!r}: a second joint with this {twice} (the links of a "
                "URDF form a tree): not a valid URDF"
            )
        names.add(j.name)
        joints[j.child] = j
    return joints


def link_transform(path: str | Path, parent: str, child: str) -> NDArray[np.float64]:
    """``T_parent_child``: the pose of link ``child`` in link ``parent`` of a URDF file.

    Parameters
    ----------
    path : str or Path
        The URDF file (plain URDF: run xacro on a ``.xacro`` file first).
    parent, child : str
        Link names; ``child`` must be below ``parent`` through fixed joints only.

    Returns
    -------
    ndarray, shape (4, 4)
        The composed origins of the joints from ``parent`` down to ``child``, metres.

    Raises
    ------
    InvalidArgumentError
        The file is not a URDF, a link is unknown, ``child`` is not below ``parent``, or a joint
        on the way moves (not ``fixed``).
    """
    path = Path(path)
    root = urdf_root(path, "--camera-urdf: ")
    joints = urdf_joints(root, path)
    known = urdf_links(root, joints)
    for flag, name in (("--camera-link", parent), ("--optical-frame", child)):
        if name not in known:
            raise InvalidArgumentError(
                f"{flag}: no link {name!r} in {path}{did_you_mean(name, sorted(known))}"
            )
    chain = chain_joints(joints, parent, child)
    if chain is None:
        raise InvalidArgumentError(f"--optical-frame: {child!r} is not below {parent!r} in {path}")
    T = np.eye(4)
    for joint in chain:
        if joint.type != "fixed":
            raise InvalidArgumentError(
                f"--camera-urdf: {path}: joint {joint.name!r} is {joint.type!r}, not fixed: the "
                "camera link -> optical frame transform must not move"
            )
        T = T @ joint.origin
    return T


def urdf_links(root: ET.Element, joints: dict[str, UrdfJoint]) -> set[str]:
    """Every link name of a URDF: its ``<link>`` elements' and those its joints (by child
    link, :func:`urdf_joints`) name, which a link name given by the user is checked against."""
    names = {e.get("name", "") for e in root.findall("link")}
    return names | set(joints) | {j.parent for j in joints.values()}


def chain_joints(joints: dict[str, UrdfJoint], base: str, tip: str) -> list[UrdfJoint] | None:
    """The joints from link ``base`` down to link ``tip``, base first (``joints`` by child link,
    :func:`urdf_joints`); None when ``tip`` is not below ``base``."""
    out, link, seen = [], tip, set()
    while link != base:
        joint = joints.get(link)
        if joint is None or link in seen:
            return None
        seen.add(link)
        out.append(joint)
        link = joint.parent
    return out[::-1]
