"""Kinematic models of serial robot arms: Denavit-Hartenberg parameters, joint limits, flange.

A :class:`RobotModel` holds what forward and inverse kinematics need and nothing else. Two
Denavit-Hartenberg conventions exist and both are in use by manufacturers, so every model states
its own:

``"standard"`` (distal DH, Denavit & Hartenberg 1955; used by Universal Robots)
    Link ``i`` is ``T_{i-1,i} = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``; joint ``i`` turns about
    the z axis of frame ``i - 1``.
``"modified"`` (proximal DH, Craig 1989; used by Franka Emika)
    Link ``i`` is ``T_{i-1,i} = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i)``; joint ``i``
    turns about the z axis of frame ``i``. The arrays ``a`` and ``alpha`` are stored per link
    row, i.e. row ``i`` holds ``a_{i-1}`` and ``alpha_{i-1}``, as the manufacturers print them.

In both conventions ``theta_i = q_i + theta_offset_i``. The last DH frame ``n`` is carried to the
flange by the fixed transform ``T_last_flange`` (pose of the flange in frame ``n``), and the base
frame of the kinematics is frame 0 of the DH table. Lengths are in metres, angles in radians.

Built-in models, from the manufacturers' published parameters:

* :data:`UR5E`: Universal Robots UR5e, standard DH from Universal Robots' article "DH parameters
  for calculations of kinematics and dynamics" (d1 = 0.1625, a2 = -0.425, a3 = -0.3922,
  d4 = 0.1333, d5 = 0.0997, d6 = 0.0996 m; alpha = [pi/2, 0, 0, pi/2, -pi/2, 0]); frame 6 is the
  tool flange, so ``T_last_flange`` is the identity; every joint is limited to +-2 pi (the
  controller's +-360 degrees).
* :data:`PANDA`: Franka Emika Panda, modified DH from Franka's "Robot and interface
  specifications" (frames 1-7 plus the flange frame F at d = 0.107 m along z7); joint limits
  from the same datasheet.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from handeye.errors import InvalidArgumentError

__all__ = ["PANDA", "UR5E", "Robot", "RobotModel", "builtin_models", "get_robot", "known_robots"]

_CONVENTIONS = ("standard", "modified")
#: Joint names of the built-in models in their manufacturers' ROS descriptions.
_ROS_JOINT_NAMES = {
    "ur5e": (
        "shoulder_pan_joint",
        "shoulder_lift_joint",
        "elbow_joint",
        "wrist_1_joint",
        "wrist_2_joint",
        "wrist_3_joint",
    ),
    "panda": tuple(f"panda_joint{i}" for i in range(1, 8)),
}
_IK_METHODS = ("numeric", "ur_analytic")


def _frozen_array(value: object, name: str, shape: tuple[int, ...]) -> np.ndarray:
    arr = np.array(value, dtype=np.float64)
    if arr.shape != shape:
        raise InvalidArgumentError(f"{name}: expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidArgumentError(f"{name}: contains non-finite values")
    arr.setflags(write=False)
    return arr


class Robot:
    """What every robot model offers the kinematics and the planners: a name, joint limits and
    the chain's frames. :class:`RobotModel` (a DH table) and
    :class:`handeye.kinematics.UrdfRobot` (a URDF chain) are the two kinds; every function of
    :mod:`handeye.kinematics` takes either.

    Attributes (of every kind): ``name`` (str), ``joint_lower`` and ``joint_upper`` (ndarray,
    shape (n,), radians), ``joint_names`` (tuple of str, the names a robot controller or ROS
    uses, in joint order), ``ik_method`` (``"ur_analytic"`` or ``"numeric"``: the solver that
    :func:`handeye.kinematics.solve_ik` uses) and ``description`` (str).
    """

    name: str
    joint_lower: np.ndarray
    joint_upper: np.ndarray

    @property
    def n_joints(self) -> int:
        """Number of joints ``n``."""
        return int(self.joint_lower.shape[0])

    @property
    def joint_middle(self) -> np.ndarray:
        """Middle of the joint ranges, radians, shape (n,)."""
        return 0.5 * (self.joint_lower + self.joint_upper)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The joints' names, in joint order (``joint_1`` .. ``joint_n`` unless the kind knows
        better)."""
        return tuple(f"joint_{i + 1}" for i in range(self.n_joints))

    def joint_frames(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joint-axis frames (..., n, 4, 4) (z along joint i's axis, origin on it) and
        ``T_base_flange`` (..., 4, 4) at joint angles q (..., n), radians and metres, in the
        base frame. A DH model's are computed by :mod:`handeye.kinematics.forward`."""
        raise NotImplementedError(type(self).__name__)

    @property
    def joint_coupling(self) -> np.ndarray | None:
        """None when :meth:`joint_frames` gives one frame per joint of q, turned by that joint;
        else ``E`` (m, n): the m frames turn by ``E @ q`` plus constants (a URDF's mimic joints),
        and the Jacobian is the frames' (6, m) times E."""
        return None

    def reach_bound(self) -> tuple[np.ndarray, float]:
        """A point fixed in the base (metres) and an upper bound on the flange's distance to
        it over all joint angles, metres."""
        raise NotImplementedError(type(self).__name__)


@dataclass(frozen=True, eq=False, init=False)
class RobotModel(Robot):
    """Kinematic model of a serial arm with revolute joints.

    Parameters
    ----------
    name : str
        Registry name, e.g. ``"ur5e"``.
    convention : {"standard", "modified"}
        Denavit-Hartenberg convention of the table (see the module docstring).
    a : array_like, shape (n,)
        Link lengths in metres (``a_i`` for standard DH, ``a_{i-1}`` for modified DH).
    alpha : array_like, shape (n,)
        Link twists in radians (``alpha_i`` standard, ``alpha_{i-1}`` modified).
    d : array_like, shape (n,)
        Link offsets along the joint axes, in metres.
    joint_lower, joint_upper : array_like, shape (n,)
        Joint limits in radians, ``joint_lower < joint_upper``.
    theta_offset : array_like, shape (n,), optional
        Added to the joint angles before the DH transforms, radians. Zeros by default.
    T_last_flange : array_like, shape (4, 4), optional
        Pose of the flange in the last DH frame, metres. Identity by default.
    ik_method : {"numeric", "ur_analytic"}
        ``"ur_analytic"`` selects the closed-form solver for the Universal Robots geometry (six
        joints, standard DH, ``a1 = a4 = a5 = a6 = 0``, ``d2 = d3 = 0``, three parallel middle
        axes); the geometry is checked. ``"numeric"`` works for any chain.
    description : str, optional
        Where the parameters come from.

    Notes
    -----
    Arrays are stored read-only, so a model can be shared freely. Derive variants with
    :func:`dataclasses.replace`, e.g. narrower joint limits.
    """

    name: str
    convention: str
    a: np.ndarray
    alpha: np.ndarray
    d: np.ndarray
    joint_lower: np.ndarray
    joint_upper: np.ndarray
    theta_offset: np.ndarray
    T_last_flange: np.ndarray
    ik_method: str = "numeric"
    description: str = field(default="", repr=False)

    # Written out (not generated) so that the fields hold the checked read-only arrays while the
    # arguments stay array_like, with None for the default offset and flange.
    def __init__(
        self,
        name: str,
        convention: str,
        a: ArrayLike,
        alpha: ArrayLike,
        d: ArrayLike,
        joint_lower: ArrayLike,
        joint_upper: ArrayLike,
        theta_offset: ArrayLike | None = None,
        T_last_flange: ArrayLike | None = None,
        ik_method: str = "numeric",
        description: str = "",
    ) -> None:
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "convention", convention)
        object.__setattr__(self, "ik_method", ik_method)
        object.__setattr__(self, "description", description)
        if convention not in _CONVENTIONS:
            raise InvalidArgumentError(
                f"convention: expected one of {_CONVENTIONS}, got {convention!r}"
            )
        if ik_method not in _IK_METHODS:
            raise InvalidArgumentError(
                f"ik_method: expected one of {_IK_METHODS}, got {ik_method!r}"
            )
        n = np.asarray(a).shape[0] if np.ndim(a) == 1 else -1
        if n < 1:
            raise InvalidArgumentError(
                f"a: expected a 1-D array of link lengths, got {np.shape(a)}"
            )
        links = {
            "a": a,
            "alpha": alpha,
            "d": d,
            "joint_lower": joint_lower,
            "joint_upper": joint_upper,
        }
        for key, value in links.items():
            object.__setattr__(self, key, _frozen_array(value, key, (n,)))
        offset = np.zeros(n) if theta_offset is None else theta_offset
        object.__setattr__(self, "theta_offset", _frozen_array(offset, "theta_offset", (n,)))
        flange = _frozen_array(
            np.eye(4) if T_last_flange is None else T_last_flange, "T_last_flange", (4, 4)
        )
        R = flange[:3, :3]
        if (
            not np.allclose(flange[3], [0.0, 0.0, 0.0, 1.0], atol=1e-12)
            or not np.allclose(R.T @ R, np.eye(3), atol=1e-9)
            or np.linalg.det(R) < 0
        ):
            raise InvalidArgumentError("T_last_flange: not a rigid transform")
        object.__setattr__(self, "T_last_flange", flange)
        bad = np.flatnonzero(~(self.joint_lower < self.joint_upper))
        if bad.size:
            i = int(bad[0])
            raise InvalidArgumentError(
                f"joint_lower[{i}] = {self.joint_lower[i]:.6g} is not below "
                f"joint_upper[{i}] = {self.joint_upper[i]:.6g}"
            )
        if self.ik_method == "ur_analytic":
            self._check_ur_geometry()

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The joints' names in the manufacturer's ROS description (``joint_1`` .. otherwise)."""
        names = _ROS_JOINT_NAMES.get(self.name)
        if names is not None and len(names) == self.n_joints:
            return names
        return tuple(f"joint_{i + 1}" for i in range(self.n_joints))

    def _check_ur_geometry(self) -> None:
        ok = (
            self.n_joints == 6
            and self.convention == "standard"
            and np.allclose(self.a[[0, 3, 4, 5]], 0.0)
            and np.allclose(self.d[[1, 2]], 0.0)
            and np.allclose(self.alpha, [np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0])
            and abs(self.a[1]) > 0
            and abs(self.a[2]) > 0
            and abs(self.d[5]) > 0
        )
        if not ok:
            raise InvalidArgumentError(
                f"{self.name}: ik_method 'ur_analytic' needs the Universal Robots geometry "
                "(6 joints, standard DH, alpha = [pi/2, 0, 0, pi/2, -pi/2, 0], a1 = a4 = a5 = "
                "a6 = 0, d2 = d3 = 0, a2, a3, d6 non-zero); use ik_method='numeric'"
            )


UR5E = RobotModel(
    name="ur5e",
    convention="standard",
    a=[0.0, -0.425, -0.3922, 0.0, 0.0, 0.0],
    alpha=[np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0],
    d=[0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996],
    joint_lower=np.full(6, -2.0 * np.pi),
    joint_upper=np.full(6, 2.0 * np.pi),
    ik_method="ur_analytic",
    description=(
        "Universal Robots UR5e, standard DH from Universal Robots' published DH table; "
        "frame 6 is the tool flange; joint limits +-2 pi."
    ),
)
"""Universal Robots UR5e (standard DH, analytic IK)."""

_PANDA_FLANGE = np.eye(4)
_PANDA_FLANGE[2, 3] = 0.107

PANDA = RobotModel(
    name="panda",
    convention="modified",
    a=[0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088],
    alpha=[0.0, -np.pi / 2, np.pi / 2, np.pi / 2, -np.pi / 2, np.pi / 2, np.pi / 2],
    d=[0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0],
    joint_lower=[-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973],
    joint_upper=[2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973],
    T_last_flange=_PANDA_FLANGE,
    ik_method="numeric",
    description=(
        "Franka Emika Panda, modified (Craig) DH from Franka's robot and interface "
        "specifications; flange F at d = 0.107 m along z7; datasheet joint limits."
    ),
)
"""Franka Emika Panda (modified DH, numerical IK over 7 joints)."""

_REGISTRY: dict[str, RobotModel] = {UR5E.name: UR5E, PANDA.name: PANDA}


def builtin_models() -> tuple[RobotModel, ...]:
    """The built-in models, sorted by name."""
    return tuple(_REGISTRY[k] for k in known_robots())


def known_robots() -> tuple[str, ...]:
    """Names accepted by :func:`get_robot`, sorted."""
    return tuple(sorted(_REGISTRY))


def get_robot(name: str | Robot) -> Robot:
    """Return a built-in robot model by name (case-insensitive), or a model unchanged.

    Parameters
    ----------
    name : str or Robot
        ``"ur5e"`` or ``"panda"``; a :class:`Robot` (a :class:`RobotModel`, or a URDF arm from
        :func:`handeye.kinematics.load_urdf`) is returned as it is.

    Returns
    -------
    Robot

    Raises
    ------
    HandEyeError
        If the name is unknown; the message lists the known names.
    """
    if isinstance(name, Robot):
        return name
    key = str(name).strip().lower()
    if key not in _REGISTRY:
        raise InvalidArgumentError(
            f"unknown robot {name!r}; known robots: {', '.join(known_robots())}"
        )
    return _REGISTRY[key]
