"""The fixed transform between two links of a URDF file (e.g. a camera's ``camera_link`` and its
optical frame), read from the joints' ``origin`` elements.

URDF conventions translated here: a joint's ``<origin xyz="x y z" rpy="r p y"/>`` is the pose of
its child link in its parent link, metres and radians, ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``
(fixed-axis roll, pitch, yaw); a missing ``origin``, ``xyz`` or ``rpy`` is zero.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from handeye.errors import HandEyeError, InvalidArgumentError
from handeye.geometry.se3 import make_transform
from handeye.io._common import did_you_mean
from handeye.io.poses import parse_number

__all__ = ["URDF_MAX_BYTES", "link_transform", "urdf_root"]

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
    links = {e.get("name", "") for e in root.iter("link")}
    joints = {}  # child link -> its joint
    for j in root.iter("joint"):
        c = j.find("child")
        if c is not None:
            joints[c.get("link", "")] = j
    known = links | set(joints) | {p.get("link", "") for p in root.iter("parent")}
    for flag, name in (("--camera-link", parent), ("--optical-frame", child)):
        if name not in known:
            raise InvalidArgumentError(
                f"{flag}: no link {name!r} in {path}{did_you_mean(name, sorted(known))}"
            )
    T = np.eye(4)
    link, seen = child, set()
    while link != parent:
        joint = joints.get(link)
        if joint is None or link in seen:
            raise InvalidArgumentError(
                f"--optical-frame: {child!r} is not below {parent!r} in {path}"
            )
        seen.add(link)
        where = f"--camera-urdf: {path}: joint {joint.get('name')!r}"
        if joint.get("type") != "fixed":
            raise InvalidArgumentError(
                f"{where} is {joint.get('type')!r}, not fixed: the camera link -> optical frame "
                "transform must not move"
            )
        T = _origin(joint, where) @ T
        p = joint.find("parent")
        link = "" if p is None else p.get("link", "")
    return T
