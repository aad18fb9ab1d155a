"""Any serial arm from its URDF: :func:`load_urdf` returns a :class:`UrdfRobot`, which every
function of :mod:`handeye.kinematics` (and so the planners) accepts wherever a built-in model
goes.

The URDF is read by the package's own reader (:func:`handeye.io.urdf_chain.urdf_joints`:
Python's XML parser and urdfdom's rules, no extra to install); the tests check it against
urdfdom, ROS's reference parser, through Pinocchio. The joints on the path from ``base_link`` to
``tip_link`` are compiled into a chain of fixed transforms and joint axes,

    ``T_base_tip(q) = O_1 R(w_1, q_1) O_2 R(w_2, q_2) ... O_n R(w_n, q_n) O_tip``,

(``O_i`` the placement of joint i in the frame of the joint before it, fixed joints folded in,
``R(w, q)`` the rotation by ``q`` radians about the unit axis ``w``), evaluated in numpy,
vectorised over any batch of configurations like the built-in models; the damped
least-squares IK of :mod:`handeye.kinematics.numeric_ik` runs on it unchanged.

Where the closed form is better it is kept: if the chain equals a built-in model with the UR
closed form (:data:`handeye.kinematics.UR5E`) up to fixed base and tip transforms
(``T_base_tip(q) = T_base_dhbase @ T_dhbase_dhflange(q) @ T_dhflange_tip`` to 1e-9 m and rad at
random configurations, the same joint angles), :func:`~handeye.kinematics.solve_ik` solves the
pose with the closed form (all 8 branches, no missed solutions, about 30 times faster), polishes
each solution by Gauss-Newton steps on the URDF chain and judges it there, with the URDF's
joint limits; :attr:`UrdfRobot.ik_method` says which solver runs. Any other arm (a UR3e or
UR10e, whose lengths differ from the built-in UR5e, a Panda, a 7-joint arm) uses the numerical
solver.

Supported joints on the path: revolute and continuous (a continuous joint gets the range
+-2 pi, the Universal Robots controllers' own); fixed joints are folded into the transforms. A
prismatic, floating or planar joint on the path is refused with its name. A ``<mimic>`` joint
on the path follows its master, ``q_mimic = multiplier * q_master + offset``: it is no variable
of the IK or the planners (``q`` holds the other joints; :attr:`UrdfRobot.joint_names` names
them), its angle turns its frame in the forward kinematics and its column of the Jacobian adds
to the master's, and its limits narrow the master's. A mimic joint whose master is not on the
path, or is itself a mimic joint, is refused with its name.

Frames and units: ``T_base_flange`` is the pose of ``tip_link`` in ``base_link``, metres; joint
angles in radians, in the order of the path from the base.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import DatasetError, InvalidArgumentError, listing
from handeye.geometry.se3 import invert, pose_distance
from handeye.io.urdf_chain import UrdfJoint, chain_joints, urdf_joints, urdf_links, urdf_root
from handeye.kinematics.robots import Robot, RobotModel, builtin_models

__all__ = ["UrdfMatch", "UrdfRobot", "load_urdf"]

#: A continuous joint's range, radians.
CONTINUOUS_RANGE = 2.0 * np.pi
#: Largest difference (m, rad) between the chain and a built-in model for a match.
MATCH_TOL = 1e-9
#: Farthest a joint's origin may lie from its parent link (metres): no robot arm's link is
#: longer, and composing far larger offsets overflows.
MAX_LINK_M = 100.0


@dataclass(frozen=True, eq=False)
class UrdfMatch:
    """A built-in model with the UR closed form that the URDF chain equals.

    ``T_base_tip(q) = T_base_dhbase @ forward_kinematics(model, q) @ T_dhflange_tip`` (metres);
    ``model`` carries the URDF's joint limits.
    """

    model: RobotModel
    T_base_dhbase: NDArray[np.float64]
    T_dhflange_tip: NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class UrdfRobot(Robot):
    """A serial arm read from a URDF (see the module docstring); build it with
    :func:`load_urdf`.

    Attributes
    ----------
    name : str
        ``"<robot name>:<base_link>-><tip_link>"``.
    base_link, tip_link : str
        The URDF links whose relative pose is ``T_base_flange``.
    path_joints : tuple of str, length m
        The joints of the path, from the base, mimic joints included.
    joint_lower, joint_upper : ndarray, shape (n,)
        Limits of the joints of ``q`` (the path's joints but its mimic ones) in radians, the
        mimic joints' limits included.
    origins : ndarray, shape (m + 1, 4, 4)
        ``O_1 .. O_m`` and ``O_tip`` of the chain (metres).
    axes : ndarray, shape (m, 3)
        Unit joint axes in their joint frames.
    mimic : tuple of (int, int, float, float)
        Each mimic joint on the path as ``(its index in path_joints, its master's index,
        multiplier, offset)``: its angle is ``multiplier * master + offset`` radians.
    match : UrdfMatch or None
        The built-in model whose closed form solves the IK, if the chain equals one.
    source : str
        The file the model was read from.
    """

    name: str
    base_link: str
    tip_link: str
    path_joints: tuple[str, ...]
    joint_lower: NDArray[np.float64]
    joint_upper: NDArray[np.float64]
    origins: NDArray[np.float64]
    axes: NDArray[np.float64]
    mimic: tuple[tuple[int, int, float, float], ...] = ()
    match: UrdfMatch | None = None
    source: str = field(default="", repr=False)
    _axis_frames: NDArray[np.float64] = field(init=False, repr=False)
    _coupling: NDArray[np.float64] | None = field(init=False, repr=False)
    _offset: NDArray[np.float64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_axis_frames", _frozen(_z_to_axis(self.axes)))
        m = len(self.path_joints)
        free = [i for i in range(m) if i not in {k for k, *_ in self.mimic}]
        E, c = np.zeros((m, len(free))), np.zeros(m)
        E[free, np.arange(len(free))] = 1.0
        for k, master, mult, off in self.mimic:
            E[k] = mult * E[master]
            c[k] = off
        object.__setattr__(self, "_coupling", _frozen(E) if self.mimic else None)
        object.__setattr__(self, "_offset", _frozen(c))

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The URDF's names of the joints of ``q``: the path's, from the base, but its mimic
        joints."""
        mimic = {k for k, *_ in self.mimic}
        return tuple(n for i, n in enumerate(self.path_joints) if i not in mimic)

    @property
    def joint_coupling(self) -> NDArray[np.float64] | None:
        """``E`` (m, n) with the path's joint angles ``E @ q + offset`` (its mimic joints), or
        None when the path has none (:meth:`Robot.joint_coupling`)."""
        return self._coupling

    def path_angles(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """The angles (..., m) of every joint of the path, radians, at q (..., n)."""
        if self._coupling is None:
            return q
        return q @ self._coupling.T + self._offset

    @property
    def ik_method(self) -> str:
        """``"ur_analytic"`` when :attr:`match` is set, else ``"numeric"``."""
        return "numeric" if self.match is None else "ur_analytic"

    @property
    def description(self) -> str:
        """Where the model comes from, and which IK solves it."""
        via = "numerical IK" if self.match is None else f"closed form of {self.match.model.name}"
        mimic = "".join(
            f" ({self.path_joints[k]} = {mult:g} * {self.path_joints[j]} + {off:g} rad, mimic)"
            for k, j, mult, off in self.mimic
        )
        return (
            f"{self.source}: {self.base_link} -> {self.tip_link}, {self.n_joints} joints{mimic}, "
            f"{via}"
        )

    def joint_frames(self, q: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
        """Joint-axis frames (..., m, 4, 4), one per joint of the path (mimic ones included),
        and ``T_base_flange`` (:meth:`Robot.joint_frames`)."""
        return _chain_frames(self.origins, self.axes, self._axis_frames, self.path_angles(q))

    def reach_bound(self) -> tuple[NDArray[np.float64], float]:
        """The first joint's origin (fixed in the base) and a bound on the tip's distance to it:
        the transforms after it only rotate and translate, so the sum of their translation
        lengths bounds the distance (triangle inequality)."""
        shoulder = self.origins[0, :3, 3].copy()
        return shoulder, float(np.linalg.norm(self.origins[1:, :3, 3], axis=-1).sum())


def _rotations(axes: NDArray, q: NDArray) -> NDArray[np.float64]:
    """Rotation matrices (..., n, 3, 3) by q (..., n) about the unit axes (n, 3) (Rodrigues)."""
    c, s = np.cos(q)[..., None, None], np.sin(q)[..., None, None]
    K = np.zeros(axes.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -axes[..., 2], axes[..., 1], -axes[..., 0]
    K = K - np.swapaxes(K, -1, -2)
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


def _chain_frames(
    origins: NDArray, axes: NDArray, axis_frames: NDArray, q: NDArray
) -> tuple[NDArray, NDArray]:
    """Joint frames ``F_{i-1} O_i`` turned by ``axis_frames`` (:func:`_z_to_axis`) so that z is
    the joint axis, (..., n, 4, 4), and the tip pose (..., 4, 4) of the chain at q (..., n)."""
    n = axes.shape[0]
    R = _rotations(axes, q)
    frames = np.empty(q.shape + (4, 4))
    T = np.broadcast_to(np.eye(4), q.shape[:-1] + (4, 4))
    for i in range(n):
        frames[..., i, :, :] = T @ origins[i]
        T = frames[..., i, :, :].copy()
        T[..., :3, :3] = T[..., :3, :3] @ R[..., i, :, :]
    tip = T @ origins[n]
    # Turn each joint frame so that its z axis is the joint axis: the Jacobian reads z.
    return frames @ axis_frames, tip


def _z_to_axis(axes: NDArray) -> NDArray[np.float64]:
    """Rigid rotations (n, 4, 4) taking z to each unit axis (any one that does)."""
    out = np.tile(np.eye(4), (axes.shape[0], 1, 1))
    for i, w in enumerate(axes):
        x = np.cross(w, [1.0, 0.0, 0.0] if abs(w[0]) < 0.9 else [0.0, 1.0, 0.0])
        x /= np.linalg.norm(x)
        out[i, :3, :3] = np.stack([x, np.cross(w, x), w], axis=1)
    return out


def load_urdf(
    path: str | Path,
    base_link: str,
    tip_link: str,
    *,
    match_builtin: bool = True,
) -> UrdfRobot:
    """Read the chain from ``base_link`` to ``tip_link`` of a URDF file.

    Parameters
    ----------
    path : str or Path
        A URDF file (XML; run xacro first on a ``.xacro``).
    base_link, tip_link : str
        Link names: the robot base (the frame ``T_base_flange`` is expressed in) and the flange
        (``tool0`` in the ROS descriptions of Universal Robots arms). ``base_link`` must be an
        ancestor of ``tip_link``.
    match_builtin : bool
        Whether to look for a built-in model with the UR closed form that the chain equals (the
        module docstring); False always uses the numerical IK.

    Returns
    -------
    UrdfRobot

    Raises
    ------
    DatasetError
        The file is missing or not a URDF.
    InvalidArgumentError
        A link is unknown (the message lists the links), ``base_link`` is not an ancestor of
        ``tip_link``, or a joint on the path is not revolute or continuous.
    """
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f"{path}: URDF file not found")
    root = urdf_root(path, error=DatasetError)
    joints = urdf_joints(root, path)
    _check_links(root, joints, (base_link, tip_link), path)
    chain = chain_joints(joints, base_link, tip_link)
    if chain is None:
        raise InvalidArgumentError(
            f"base link {base_link!r} is not an ancestor of tip link {tip_link!r} in the URDF "
            "tree; give the robot's base and its flange link"
        )
    moving, origins, axes, lower, upper = _compile(chain)
    if not moving:
        raise InvalidArgumentError(
            f"no joint moves between {base_link!r} and {tip_link!r}; give the robot's base and "
            "its flange link"
        )
    names = tuple(j.name for j in moving)
    mimics = {j.name: j.mimic for j in joints.values() if j.mimic is not None}
    mimic = _path_mimic(names, mimics, f"{base_link} -> {tip_link}")
    lower, upper = _free_limits(names, mimic, lower, upper)
    robot = UrdfRobot(
        name=f"{root.get('name', 'robot')}:{base_link}->{tip_link}",
        base_link=base_link,
        tip_link=tip_link,
        path_joints=names,
        joint_lower=_frozen(lower),
        joint_upper=_frozen(upper),
        origins=_frozen(origins),
        axes=_frozen(axes),
        mimic=mimic,
        source=str(path),
    )
    if match_builtin:
        match = _match_builtin(robot)
        if match is not None:
            robot = replace(robot, match=match)
    return robot


def _check_links(
    root: ET.Element, joints: dict[str, UrdfJoint], wanted: tuple[str, ...], path: Path
) -> None:
    """Refuse a link name the file does not hold, listing the ones it does."""
    links = urdf_links(root, joints)
    for link in wanted:
        if link not in links:
            raise InvalidArgumentError(
                f"{path}: no link named {link!r}; links: {listing(sorted(links))}"
            )


def _path_mimic(
    names: tuple[str, ...], mimics: dict[str, tuple[str, float, float]], chain: str
) -> tuple[tuple[int, int, float, float], ...]:
    """The path's mimic joints as ``(index, master's index, multiplier, offset)``; a master off
    the path or itself a mimic joint refused with the joint's name."""
    out = []
    for k, name in enumerate(names):
        if name not in mimics:
            continue
        master, mult, off = mimics[name]
        if master not in names or master in mimics:
            where = "itself a mimic joint" if master in mimics else f"not on the chain {chain}"
            raise InvalidArgumentError(
                f"joint {name!r} on the chain mimics {master!r}, {where}: not supported; give a "
                "chain whose mimic joints follow a joint of the chain"
            )
        out.append((k, names.index(master), mult, off))
    return tuple(out)


def _free_limits(
    names: tuple[str, ...],
    mimic: tuple[tuple[int, int, float, float], ...],
    lo: NDArray,
    hi: NDArray,
) -> tuple[NDArray, NDArray]:
    """The limits of the joints of q: each master's narrowed by its mimic joints' limits
    (``lo_k <= multiplier * q + offset <= hi_k``), the mimic joints' rows dropped."""
    lo, hi = lo.copy(), hi.copy()
    for k, j, mult, off in mimic:
        if mult == 0.0:
            ends = (-np.inf, np.inf) if lo[k] <= off <= hi[k] else (np.inf, -np.inf)
        else:
            ends = tuple(sorted(((lo[k] - off) / mult, (hi[k] - off) / mult)))
        lo[j], hi[j] = max(lo[j], ends[0]), min(hi[j], ends[1])
        if not lo[j] < hi[j]:
            raise InvalidArgumentError(
                f"joint {names[k]!r} mimics {names[j]!r} ({mult:g} * q + {off:g} rad): no angle "
                f"of {names[j]!r} keeps both within their limits; fix the <limit> or <mimic>"
            )
    keep = [i for i in range(len(names)) if i not in {k for k, *_ in mimic}]
    return lo[keep], hi[keep]


def _frozen(a: ArrayLike) -> NDArray[np.float64]:
    arr = np.array(a, dtype=np.float64)
    arr.setflags(write=False)
    return arr


def _compile(
    chain: list[UrdfJoint],
) -> tuple[list[UrdfJoint], NDArray, NDArray, NDArray, NDArray]:
    """The chain's moving joints, origins (n + 1, 4, 4) with the fixed joints folded in, axes
    (n, 3) and joint limits (n,) in radians."""
    moving, origins, axes, lower, upper = [], [], [], [], []
    T = np.eye(4)
    for joint in chain:
        T = T @ joint.origin
        if joint.type == "fixed":
            continue
        if joint.type not in ("revolute", "continuous"):
            raise InvalidArgumentError(
                f"joint {joint.name!r} on the chain is {joint.type} (not revolute or "
                "continuous); only revolute and continuous joints are supported"
            )
        moving.append(joint)
        origins.append(T)
        T = np.eye(4)
        axes.append(joint.axis)
        continuous = joint.type == "continuous"
        lower.append(-CONTINUOUS_RANGE if continuous else joint.lower)
        upper.append(CONTINUOUS_RANGE if continuous else joint.upper)
    origins.append(T)
    lo, hi = np.array(lower, dtype=float), np.array(upper, dtype=float)
    bad = np.flatnonzero(~(lo < hi))
    if bad.size:
        i = int(bad[0])
        raise InvalidArgumentError(
            f"joint {moving[i].name!r}: limits [{lo[i]:.6g}, {hi[i]:.6g}] rad are not a range "
            "(lower < upper); fix the <limit> element"
        )
    O = np.array(origins)
    far = np.abs(O[:, :3, 3]).max(axis=1)
    bad = np.flatnonzero(~(far <= MAX_LINK_M) | ~np.isfinite(O).all(axis=(1, 2)))
    if bad.size:
        i = int(bad[0])
        where = f"joint {moving[i].name!r}" if i < len(moving) else "the tip link"
        raise InvalidArgumentError(
            f"{where}: origin {far[i]:.6g} m from its parent, beyond the {MAX_LINK_M:g} m of a "
            "robot arm's link (or not finite); fix its <origin xyz>"
        )
    return moving, O, np.array(axes, dtype=float).reshape(-1, 3), lo, hi


def _match_builtin(robot: UrdfRobot) -> UrdfMatch | None:
    """The first built-in UR closed-form model the chain equals up to base and tip transforms.

    With ``U(q) = P D(q) S`` (URDF and built-in poses), the motions ``inv(U_i) U_j`` and
    ``inv(D_i) D_j`` satisfy ``A S^-1 = S^-1 B``: a hand-eye problem on exact data, solved by
    Park's closed form from random configurations; P follows from one pose, and the match is
    accepted only if it holds to :data:`MATCH_TOL` at fresh random configurations.
    """
    from handeye.kinematics.forward import _fk
    from handeye.solvers.motions import motions_from_poses
    from handeye.solvers.park import solve_park

    rng = np.random.default_rng(1)
    for model in builtin_models():
        if model.ik_method != "ur_analytic" or model.n_joints != robot.n_joints:
            continue
        Q = rng.uniform(-np.pi, np.pi, (12, robot.n_joints))
        U, D = robot.joint_frames(Q)[1], _fk(model, Q)
        S = invert(solve_park(motions_from_poses(U, invert(D), "eye_in_hand", "all")))
        P = U[0] @ invert(S) @ invert(D[0])
        Q2 = rng.uniform(-np.pi, np.pi, (12, robot.n_joints))
        rot, pos = pose_distance(P @ _fk(model, Q2) @ S, robot.joint_frames(Q2)[1])
        if max(float(np.max(rot)), float(np.max(pos))) <= MATCH_TOL:
            limited = replace(model, joint_lower=robot.joint_lower, joint_upper=robot.joint_upper)
            return UrdfMatch(limited, _frozen(P), _frozen(S))
    return None
