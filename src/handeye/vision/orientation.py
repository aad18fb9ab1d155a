"""A symmetric target's orientation in every view, chosen from the robot motion.

A target whose pattern looks the same after a rotation ``S_k`` about its normal (see
:meth:`handeye.vision.targets.Target.symmetries`) gives each view's pose only up to
``T_cam_target @ inv(S_k)``. With robot poses, the right candidate is the one that satisfies
the hand-eye constraint. The first view fixes the target frame (a flip of every view at once is
the same calibration with Y turned by S_k); each other view is decided by two tests, in order:

1. **Rotation angles.** ``A_k X = X B_k`` makes the robot motion A_k and the camera motion B_k
   between two views conjugate, so their rotation angles are equal (for eye-to-hand the same
   holds for the inverted flange poses, whose relative rotations have the same angles). Flipping
   view j changes its camera rotation angles to the other views; the score of a candidate is
   the median, over the views already decided, of ``|angle(B) - angle(A)|``.
2. **Closed-form consistency** (only with the setup, and only when test 1 finds two candidates
   that fit): the angle test is blind when a flip keeps every angle, e.g. when view j differs
   from the others by a quarter turn about the board's normal (the angle of ``Q`` and of
   ``Q @ Rz(pi)`` agree when ``Q[0, 0] + Q[1, 1] == 0``). Then the rotation axes decide: X is
   solved in closed form (Shah's, for X and Y at once) on the decided views plus view j in the
   candidate's orientation, and the score is the largest rotation angle between a view's
   ``Y_i = H_i X C_i`` and the fitted Y (``H`` the hand poses of
   :meth:`handeye.setup.Setup.hand_poses`): zero on exact data for the true orientation; for a
   wrong one, the 180-degree turn about the normal shows in Y wherever the motions fix X.

Decision rule and noise model (both tests): PnP rotations err by a few tenths of a degree and
robot rotations by less, so the true candidate's score stays well under ``tol_deg`` (2 deg by
default), while a wrong candidate scores tens of degrees. A candidate is chosen when its score is
at most ``tol_deg`` and every other candidate's exceeds ``2 * tol_deg``; undecided views are
tried again as more views are decided. A view is left out, with the reason, when no candidate
fits (the image and its robot pose do not belong together) or when the robot poses cannot tell
the candidates apart: when the hand rotates about one axis only, or the decided views are too
few, the flipped view fits a different X as well as the true one, and no test on these poses can
decide; the remedy is views that rotate the hand about other axes, or a target whose pattern
fixes its orientation (a ChArUco board, a chessboard with ``rows + cols`` odd).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from handeye.errors import DegenerateMotionError
from handeye.geometry.se3 import invert
from handeye.setup import Setup
from handeye.solvers.robot_world import solve_shah

__all__ = ["OrientationChoice", "closing_scores", "orientations_from_robot", "rotation_angle_deg"]

#: Default tolerance of both tests, degrees (see the module docstring).
ROBOT_ANGLE_TOL_DEG = 2.0


def rotation_angle_deg(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Angle of the rotation ``R_a^T @ R_b``, degrees."""
    c = (np.trace(R_a.T @ R_b) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


@dataclass(frozen=True)
class OrientationChoice:
    """The orientation chosen per view, and why the others were left out.

    Attributes
    ----------
    choice : dict of int to int
        View index -> index k of the symmetry: the view's pose is ``T_cam_target @ inv(S[k])``.
    how : dict of int to str
        View index -> ``"first"`` (fixes the frame), ``"angle"`` or ``"closed form"``.
    reasons : dict of int to str
        View index -> why it was left out (starts with ``"ambiguous orientation"``).
    """

    choice: dict[int, int] = field(default_factory=dict)
    how: dict[int, str] = field(default_factory=dict)
    reasons: dict[int, str] = field(default_factory=dict)


def orientations_from_robot(
    T_cam_target: NDArray[np.float64],
    S: NDArray[np.float64],
    T_base_flange: NDArray[np.float64],
    setup: Setup | str | None = None,
    tol_deg: float = ROBOT_ANGLE_TOL_DEG,
) -> OrientationChoice:
    """Each view's orientation of a symmetric target from the robot poses (module docstring).

    Parameters
    ----------
    T_cam_target : ndarray, shape (N, 4, 4)
        Pose of the target in the camera per view, in the orientation the detector chose,
        metres. View 0 fixes the target frame.
    S : ndarray, shape (K, 4, 4)
        The target's symmetries (``S[0]`` the identity), transforms of the target frame.
    T_base_flange : ndarray, shape (N, 4, 4)
        Pose of the flange in the robot base per view, metres.
    setup : Setup or {"eye_in_hand", "eye_to_hand"}, optional
        Where the camera is mounted. Without it only the rotation-angle test runs (it needs no
        setup), and views it cannot decide are left out.
    tol_deg : float
        Largest score of the chosen candidate, and half the least score of the others, degrees.

    Returns
    -------
    OrientationChoice
    """
    setup = None if setup is None else Setup.parse(setup)
    n = len(T_cam_target)
    S_inv = np.asarray(np.linalg.inv(S), dtype=np.float64)
    state = _State(T_cam_target, S_inv, T_base_flange, setup, tol_deg)
    state.decide(0, 0, "first")
    pending = list(range(1, n))
    progress = True
    while pending and progress:
        progress = False
        for test in (state.by_angle, state.by_closed_form):
            decided = [j for j in pending if test(j)]
            if decided:
                pending = [j for j in pending if j not in decided]
                progress = True
                break
    for j in pending:
        state.out.reasons[j] = state.reason(j)
    return state.out


def closing_scores(
    T_cam_target: NDArray[np.float64],
    T_base_flange: NDArray[np.float64],
    candidates: NDArray[np.float64],
    T_base_flange_j: NDArray[np.float64],
    setup: Setup | str,
) -> NDArray[np.float64]:
    """How well each candidate pose of a new view closes the hand-eye chain of decided views.

    For each candidate, X and Y are solved by Shah's closed form (AX = YB, Kronecker product)
    on the decided views plus the new view in that pose; the score is the largest, over these
    views, rotation angle between a view's ``Y_i = H_i X T_cam_target[i]`` (``H`` the setup's
    hand poses) and the fitted Y: the decided views agree with each other, so a candidate that
    cannot join them without a view disagreeing scores high, whichever view it is. Shah's form
    works on the absolute poses, so it needs no rotation logarithm, whose axis sign is
    undefined for a motion of 180 deg (two views of a symmetric board a half turn apart look
    the same).

    Parameters
    ----------
    T_cam_target : ndarray, shape (N, 4, 4)
        Target pose in the camera of the decided views, metres (N >= 2).
    T_base_flange : ndarray, shape (N, 4, 4)
        Their flange poses in the robot base, metres.
    candidates : ndarray, shape (K, 4, 4)
        The new view's candidate target poses in the camera, metres.
    T_base_flange_j : ndarray, shape (4, 4)
        The new view's flange pose in the robot base, metres.
    setup : Setup or {"eye_in_hand", "eye_to_hand"}

    Returns
    -------
    ndarray, shape (K,)
        The score of each candidate, degrees.
    """
    setup = Setup.parse(setup)
    H = setup.hand_poses(np.concatenate([T_base_flange, T_base_flange_j[None]]))
    C = np.concatenate([T_cam_target, T_cam_target[:1]])
    scores = np.empty(len(candidates))
    for k, cand in enumerate(candidates):
        C[-1] = cand
        # P_i U = V Q_i with P = T_cam_target, Q = inv(H): U = inv(Y), V = inv(X).
        try:
            U, V = solve_shah(C, invert(H))
        except DegenerateMotionError:
            # The poses do not fix the rotations: any candidate may fit, none is ruled out.
            scores[k] = 0.0
            continue
        R_Y, R_fit = (H @ invert(V) @ C)[:, :3, :3], U[:3, :3].T
        scores[k] = max(rotation_angle_deg(R, R_fit) for R in R_Y)
    return scores


@dataclass(eq=False)
class _State:
    """The candidates of every view and the choices made so far."""

    C: NDArray[np.float64]
    S_inv: NDArray[np.float64]
    F: NDArray[np.float64]
    setup: Setup | None
    tol: float
    out: OrientationChoice = field(default_factory=OrientationChoice)

    def pose(self, j: int, k: int) -> NDArray[np.float64]:
        """View j's pose in orientation k, (4, 4)."""
        out: NDArray[np.float64] = self.C[j] @ self.S_inv[k]
        return out

    def decide(self, j: int, k: int, how: str) -> None:
        """Record view j's orientation k."""
        self.out.choice[j] = k
        self.out.how[j] = how

    def angle_scores(self, j: int) -> NDArray[np.float64]:
        """Per candidate of view j: median |camera - robot rotation angle| to the decided views."""
        R_f = self.F[:, :3, :3]
        scores = []
        for k in range(len(self.S_inv)):
            R_j = self.pose(j, k)[:3, :3]
            d = [
                abs(
                    rotation_angle_deg(self.pose(i, c)[:3, :3], R_j)
                    - rotation_angle_deg(R_f[i], R_f[j])
                )
                for i, c in self.out.choice.items()
            ]
            scores.append(float(np.median(d)))
        return np.array(scores)

    def closing_scores(self, j: int, candidates: NDArray[np.intp]) -> NDArray[np.float64]:
        """:func:`closing_scores` of view j's candidates ``candidates`` against the decided
        views; inf for the others."""
        assert self.setup is not None
        C = np.array([self.pose(i, c) for i, c in self.out.choice.items()])
        scores = np.full(len(self.S_inv), np.inf)
        cands = np.array([self.pose(j, int(k)) for k in candidates])
        scores[candidates] = closing_scores(
            C, self.F[list(self.out.choice)], cands, self.F[j], self.setup
        )
        return scores

    def _pick(self, scores: NDArray[np.float64]) -> int | None:
        """The candidate the decision rule chooses, or None."""
        rank = np.argsort(scores)
        if scores[rank[0]] <= self.tol and scores[rank[1]] > 2 * self.tol:
            return int(rank[0])
        return None

    def by_angle(self, j: int) -> bool:
        """Decide view j by the rotation-angle test; whether it was decided."""
        k = self._pick(self.angle_scores(j))
        if k is not None:
            self.decide(j, k, "angle")
        return k is not None

    def by_closed_form(self, j: int) -> bool:
        """Decide view j by the closed-form consistency among the candidates the angle test
        could not tell apart; whether it was decided."""
        if self.setup is None or len(self.out.choice) < 2:
            return False
        angles = self.angle_scores(j)
        if angles.min() > self.tol:
            return False  # no candidate fits: not a tie to break
        k = self._pick(self.closing_scores(j, np.flatnonzero(angles <= 2 * self.tol)))
        if k is not None:
            self.decide(j, k, "closed form")
        return k is not None

    def reason(self, j: int) -> str:
        """The reason view j is left out."""
        angles = np.sort(self.angle_scores(j))
        best, second = angles[0], angles[1]
        n_ref = len(self.out.choice)
        if best > self.tol:
            return (
                f"ambiguous orientation: no orientation of the symmetric target matches the "
                f"robot motion (median rotation-angle mismatch {best:.2f} deg > {self.tol} deg "
                f"over {n_ref} views): check that this image and its robot pose belong together"
            )
        remedy = (
            "add views that rotate the hand about other axes, or use a target whose pattern "
            "fixes its orientation (a ChArUco board, a chessboard with rows + cols odd)"
        )
        what = (
            f"ambiguous orientation: the robot poses cannot tell the symmetric target's "
            f"orientations apart (rotation-angle mismatches {best:.2f} and {second:.2f} deg over "
            f"{n_ref} views, need the second > {2 * self.tol} deg"
        )
        if self.setup is None:
            return f"{what}; the closed-form test needs the setup): {remedy}"
        if n_ref < 2:
            return f"{what}; too few views decided for the closed-form test): {remedy}"
        close = np.sort(
            self.closing_scores(j, np.flatnonzero(self.angle_scores(j) <= 2 * self.tol))
        )
        return (
            f"{what}; the closed form (Shah) closes within {close[0]:.2f} and {close[1]:.2f} deg "
            f"for two of them, so these poses fit both): {remedy}"
        )
