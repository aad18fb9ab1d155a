"""Candidate capture poses: camera poses that see the whole board, which the robot can reach
within its joint limits without the camera, the flange or the board touching the table or the
robot's base.

Frames: ``T_target_cam`` camera poses in the board frame (origin at the board centre, z along
the normal towards the camera, as :func:`handeye.plan_star`), ``T_base_flange`` flange poses in
the robot base, metres; joint angles in radians. The board model is a set of points in that frame
(its corners or dots) plus its printed outline; a view is kept only if every point and the
outline project inside the image with a margin, in front of the camera, which sees the printed
side (the rule of the simulator's :class:`handeye.simulation.PnPNoise`).

The poses are drawn by :func:`handeye.simulation.random_camera_poses` (viewing direction uniform
in solid angle within ``max_tilt_deg`` of the normal, distance uniform in a range, roll uniform),
in batches from the caller's generator until ``size`` of them pass every check.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import HandEyeError, InvalidArgumentError
from handeye.geometry.se3 import make_transform
from handeye.kinematics import Robot, get_robot, is_reachable
from handeye.planning.flange import flange_poses_from_camera
from handeye.setup import Setup
from handeye.simulation import random_camera_poses
from handeye.simulation.camera import CameraModel, SimBoard

#: Poses per inverse-kinematics call between progress reports.
_IK_CHUNK = 25

__all__ = [
    "BoardModel",
    "CandidatePool",
    "Clearance",
    "PoseRange",
    "candidate_pool",
    "home_configuration",
    "sees_board",
]


@dataclass(frozen=True, eq=False)
class BoardModel:
    """A planar target as the planner sees it.

    Attributes
    ----------
    points : ndarray, shape (M, 3)
        Model points (corners, dots) in the board frame of the planner, metres, z = 0.
    outline : ndarray, shape (K, 3)
        Points of the printed outline in the same frame, metres (they must be in view too).
    T_target_board : ndarray, shape (4, 4)
        Pose of the target description's own frame (that of its object points, e.g.
        :class:`handeye.vision.targets.Chessboard`) in the planner's frame.
    """

    points: NDArray[np.float64]
    outline: NDArray[np.float64]
    T_target_board: NDArray[np.float64]

    @classmethod
    def from_sim_board(cls, board: SimBoard | None = None) -> BoardModel:
        """The simulator's chessboard (default :class:`handeye.simulation.camera.SimBoard`)."""
        board = board or SimBoard()
        return cls(board.target_points(), board.outline_target(), board.T_target_board)

    @classmethod
    def from_object_points(cls, object_points: ArrayLike, margin_m: float = 0.0) -> BoardModel:
        """A target from its object points in its own frame (z = 0, camera on the -z side,
        OpenCV's convention for printed boards): centred on the points' bounding box and turned
        half about x, so that z faces the camera; the outline is that box grown by
        ``margin_m`` metres."""
        P = np.asarray(object_points, float).reshape(-1, 3)
        if len(P) < 4 or np.ptp(P[:, 2]) > 1e-9:
            raise InvalidArgumentError(
                f"object_points: expected at least 4 points of a planar board (z = const), "
                f"got {len(P)} points with z spread {np.ptp(P[:, 2]) if len(P) else 0:.3g} m"
            )
        lo, hi = P[:, :2].min(0), P[:, :2].max(0)
        centre = np.array([*(0.5 * (lo + hi)), P[0, 2]])
        R = np.diag([1.0, -1.0, -1.0])  # half turn about x: board z (into it) -> target -z
        T = make_transform(R, -R @ centre)
        pts = P @ R.T + T[:3, 3]
        w, h = 0.5 * (hi - lo) + margin_m
        outline = np.array([[-w, -h, 0.0], [w, -h, 0.0], [w, h, 0.0], [-w, h, 0.0]])
        return cls(pts, outline, T)


def sees_board(
    T_target_cam: ArrayLike, camera: CameraModel, board: BoardModel, margin_px: float = 10.0
) -> NDArray[np.bool_]:
    """Whether each camera pose (N, 4, 4) sees the whole board: every model point and the
    outline in front of the camera and ``margin_px`` inside the image, printed side facing it."""
    T = np.asarray(T_target_cam, float).reshape(-1, 4, 4)
    R_ct = np.swapaxes(T[:, :3, :3], 1, 2)
    t_ct = -np.einsum("nij,nj->ni", R_ct, T[:, :3, 3])
    ok = T[:, 2, 3] > 0  # the camera on the printed side (target +z)
    for pts in (board.points, board.outline):
        p = pts @ np.swapaxes(R_ct, 1, 2) + t_ct[:, None, :]
        ok &= np.all(p[..., 2] > 1e-3, axis=1)
        ok &= np.all(camera.in_image(camera.project(p), margin_px), axis=1)
    return ok


@dataclass(frozen=True)
class PoseRange:
    """The camera poses to draw candidates from (board frame).

    Attributes
    ----------
    distance_m : (float, float)
        Camera distance from the aim point, metres.
    max_tilt_deg : float
        Largest angle between the viewing direction and the board normal, degrees.
    max_roll_deg : float
        Roll about the optical axis uniform in +- this, degrees.
    aim_jitter_m : float
        The aim point uniform in a square of this half-width about the board centre, metres.
    margin_px : float
        Board points and outline at least this far inside the image, pixels.
    """

    distance_m: tuple[float, float] = (0.3, 0.55)
    max_tilt_deg: float = 40.0
    max_roll_deg: float = 180.0
    aim_jitter_m: float = 0.02
    margin_px: float = 10.0

    def __post_init__(self) -> None:
        lo, hi = self.distance_m
        if not (0 < lo <= hi < 10):
            raise InvalidArgumentError(
                f"distance_m: expected 0 < near <= far < 10 (metres), got {self.distance_m}"
            )
        if not (0 <= self.max_tilt_deg < 90):
            raise InvalidArgumentError(
                f"max_tilt_deg: expected 0 <= tilt < 90 degrees, got {self.max_tilt_deg}"
            )
        if not (0 <= self.max_roll_deg <= 180 and self.aim_jitter_m >= 0 and self.margin_px >= 0):
            raise InvalidArgumentError(
                f"max_roll_deg in [0, 180], aim_jitter_m >= 0, margin_px >= 0 expected, got "
                f"{self.max_roll_deg}, {self.aim_jitter_m}, {self.margin_px}"
            )


@dataclass(frozen=True)
class Clearance:
    """Where the robot may not put the camera, the flange or a flange-held board.

    Attributes
    ----------
    table_z_m : float or None
        Height of the table plane in the robot base, metres. None: eye-in-hand the board's
        plane (the board lies on the table), eye-to-hand the base's xy plane.
    above_m : float
        The camera and flange (eye-in-hand) or flange and board centre (eye-to-hand) at least
        this far above the table, metres.
    base_radius_m : float
        ... and at least this far from the base's z axis (no pose through the robot's base
        column), metres.
    """

    table_z_m: float | None = None
    above_m: float = 0.05
    base_radius_m: float = 0.15

    def table_height(self, setup: Setup, Y: NDArray) -> float:
        """The table plane's height in the base, metres (see ``table_z_m``)."""
        if self.table_z_m is not None:
            return float(self.table_z_m)
        return float(Y[2, 3]) if setup == Setup.EYE_IN_HAND else 0.0

    def check(self, points_base: NDArray, table_z: float) -> NDArray[np.bool_]:
        """Which of (N, K, 3) point sets (base frame, metres) clear the table and the base."""
        above = points_base[..., 2] >= table_z + self.above_m
        out = np.hypot(points_base[..., 0], points_base[..., 1]) >= self.base_radius_m
        return np.all(above & out, axis=-1)


@dataclass(frozen=True, eq=False)
class CandidatePool:
    """Capture poses that passed every check, in the order drawn.

    Attributes
    ----------
    T_target_cam : ndarray, shape (P, 4, 4)
        Camera poses in the board frame, metres.
    T_base_flange : ndarray, shape (P, 4, 4)
        Flange poses in the robot base, metres.
    q : ndarray, shape (P, n)
        Joint angles in radians (each the solution nearest ``q_home``).
    drawn : int
        Poses drawn in all.
    rejected : dict of str to int
        How many were left out by each check (``"not visible"``, ``"clearance"``,
        ``"unreachable"``), in that order of checking.
    robot : str
    """

    T_target_cam: NDArray[np.float64]
    T_base_flange: NDArray[np.float64]
    q: NDArray[np.float64]
    drawn: int
    rejected: dict[str, int] = field(default_factory=dict)
    robot: str = ""

    def __len__(self) -> int:
        return len(self.T_target_cam)

    def describe(self) -> str:
        """One line: kept, drawn, and the count left out by each check."""
        why = ", ".join(f"{v} {k}" for k, v in self.rejected.items())
        return f"{len(self)} candidate poses kept of {self.drawn} drawn ({why})"


def _clear(setup: Setup, T_target_cam: NDArray, F: NDArray, X: NDArray, Y: NDArray, c: Clearance):
    """Whether each pose keeps the moving parts clear of the table and the base."""
    if setup == Setup.EYE_IN_HAND:
        moving = np.stack([F[:, :3, 3], (Y @ T_target_cam)[:, :3, 3]], axis=1)
    else:
        moving = np.stack([F[:, :3, 3], (F @ Y)[:, :3, 3]], axis=1)
    return c.check(moving, c.table_height(setup, Y))


def home_configuration(
    robot: Robot, X: NDArray, Y: NDArray, setup: Setup, poses: PoseRange
) -> NDArray[np.float64] | None:
    """Joint angles (radians) of the overhead view (camera on the board normal, at the middle
    of the distance range), the solution nearest the middle of the joint ranges; None if the
    robot cannot reach it (each pose then takes the solution nearest the middle)."""
    d = 0.5 * (poses.distance_m[0] + poses.distance_m[1])
    T = make_transform(np.diag([1.0, -1.0, -1.0]), [0.0, 0.0, d])  # looking down the normal
    F = flange_poses_from_camera(T[None], X, Y, setup)
    rep = is_reachable(robot, F)
    return rep.q[0] if rep.reachable[0] else None


def candidate_pool(
    size: int,
    rng: np.random.Generator,
    X: ArrayLike,
    Y: ArrayLike,
    *,
    setup: Setup | str = Setup.EYE_IN_HAND,
    robot: Robot | str = "ur5e",
    camera: CameraModel | None = None,
    board: BoardModel | None = None,
    poses: PoseRange | None = None,
    clearance: Clearance | None = None,
    q_home: ArrayLike | None = None,
    max_draws: int | None = None,
    progress: Callable[[str, int, int], None] | None = None,
) -> CandidatePool:
    """``size`` candidate capture poses that pass the visibility, clearance and reach checks.

    Parameters
    ----------
    size : int
        Candidates wanted.
    rng : numpy.random.Generator
        Source of the random poses.
    X, Y : array_like, shape (4, 4)
        Rough hand-eye transform and board pose: ``T_flange_cam`` and ``T_base_target``
        (eye-in-hand) or ``T_base_cam`` and ``T_flange_target`` (eye-to-hand), metres.
    setup : Setup or {"eye_in_hand", "eye_to_hand"}
    robot : Robot or str
        Robot model for the inverse kinematics and its joint limits.
    camera : CameraModel, optional
        Intrinsics and image size (default the simulator's).
    board : BoardModel, optional
        Default the simulator's chessboard.
    poses : PoseRange, optional
        Distance, tilt and roll ranges (default :class:`PoseRange`).
    clearance : Clearance, optional
        Default :class:`Clearance`.
    q_home : array_like, shape (n,), optional
        Joint angles (radians) each pose's IK solution is chosen nearest to, so that all take
        the same arm configuration (shoulder, elbow, wrist branch). Default
        :func:`home_configuration`.
    max_draws : int, optional
        Give up after drawing this many poses (default ``200 * size``).
    progress : callable, optional
        ``progress("candidate poses", kept, size)`` as the inverse kinematics proceeds (a
        redundant arm's numerical IK takes tens of milliseconds per pose).

    Returns
    -------
    CandidatePool

    Raises
    ------
    HandEyeError
        Fewer than ``size`` poses passed every check within ``max_draws``; the message gives
        the counts per check and what to change.
    """
    setup = Setup.parse(setup)
    robot = get_robot(robot)
    X = np.asarray(X, float)
    Y = np.asarray(Y, float)
    camera = camera or CameraModel()
    board = board or BoardModel.from_sim_board()
    poses = poses or PoseRange()
    clearance = clearance or Clearance()
    if int(size) != size or size < 1:
        raise InvalidArgumentError(f"size: expected a positive integer, got {size!r}")
    limit = 200 * size if max_draws is None else int(max_draws)
    if q_home is None:
        q_home = home_configuration(robot, X, Y, setup, poses)
    kept_T, kept_F, kept_q = [], [], []
    rejected = {"not visible": 0, "clearance": 0, "unreachable": 0}
    drawn = 0
    n_kept = 0
    while n_kept < size and drawn < limit:
        # Draw about what the acceptance rate so far says is missing, plus a tenth.
        rate = max(n_kept / drawn, 0.05) if drawn else 1.0
        batch = min(int(np.ceil(1.1 * (size - n_kept) / rate)) + 16, limit - drawn)
        T = random_camera_poses(
            batch, rng, poses.distance_m, poses.max_tilt_deg, poses.max_roll_deg,
            poses.aim_jitter_m,
        )  # fmt: skip
        drawn += batch
        ok = sees_board(T, camera, board, poses.margin_px)
        rejected["not visible"] += int((~ok).sum())
        T = T[ok]
        F = flange_poses_from_camera(T, X, Y, setup)
        ok = _clear(setup, T, F, X, Y, clearance)
        rejected["clearance"] += int((~ok).sum())
        T, F = T[ok], F[ok]
        for lo in range(0, len(F), _IK_CHUNK):  # in chunks, so that progress can be shown
            Fc, Tc = F[lo : lo + _IK_CHUNK], T[lo : lo + _IK_CHUNK]
            rep = is_reachable(robot, Fc, q_home, chain_seeds=False)
            ok = rep.reachable
            rejected["unreachable"] += int((~ok).sum())
            kept_T.append(Tc[ok])
            kept_F.append(Fc[ok])
            kept_q.append(rep.q[ok])
            n_kept += int(ok.sum())
            if progress is not None:
                progress("candidate poses", min(n_kept, size), size)
            if n_kept >= size:
                break
    if n_kept < size:
        why = ", ".join(f"{v} {k}" for k, v in rejected.items())
        raise HandEyeError(
            f"only {n_kept} of {drawn} drawn camera poses are visible, clear and reachable by "
            f"{robot.name} ({why}); move the board (Y) within reach, widen the distance or tilt "
            f"range, or ask for fewer"
        )
    cat = np.concatenate
    return CandidatePool(
        cat(kept_T)[:size], cat(kept_F)[:size], cat(kept_q)[:size], drawn, rejected, robot.name
    )
