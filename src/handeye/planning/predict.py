"""Predicting a capture plan's calibration error before the robot moves.

Three views of the same question, all from the planned camera poses ``T_target_cam`` (board
frame, metres) and a rough hand-eye transform X:

* :func:`tsai_bound`: Tsai & Lenz's error analysis for three stations, eq. (5)-(6) of the paper
  (Tsai & Lenz 1989, section V), evaluated on every consecutive triple of views;
* :func:`predict_monte_carlo`: simulate the plan many times with
  :func:`handeye.simulation.simulate_capture` (the project's one simulator and its noise model),
  solve, and report the median and 95th percentile of the error against the truth;
* :func:`describe_motions`: what a user can read off the motions, built on
  :func:`handeye.solvers.diagnostics.diagnose_motions`.

The hand motions of a plan do not depend on the board pose Y: in both setups
``A_k = X @ inv(T_target_cam[i]) @ T_target_cam[j] @ inv(X)`` with X = ``T_flange_cam``
(eye-in-hand) or ``T_base_cam`` (eye-to-hand), so only X is needed here.

Tsai's bound, as printed in the paper (eq. 5, RMS lines), for stations 1, 2, 3::

    sigma_Rm = sqrt(4/3 (s_Rg12^2 + s_Rc12^2)) / (sin(angle(k_g12, k_g23)) |theta_g12|)
    sigma_Pm <= 1 / (2 sin(theta_g12 / 2)) * [ 16/9 (s_Rg12^2 + s_Rc12^2) |Pc1|^2 / sin^2(angle)
                 + cond(A) (2/3 s_Rc^2 |Pc1|^2 + 4 s_Pc^2) + 4/3 s_Rg^2 |Pg1 - Pg2|^2
                 + 4 s_Pg^2 ]^(1/2)

with ``k_g12``, ``theta_g12`` the axis and angle of the hand motion 1 -> 2, ``|Pc1|`` the
camera-to-board distance at station 1, ``|Pg1 - Pg2|`` the distance between the flange positions
(the translation of the hand motion), and eq. (6) ``A = [R_g12 - I; R_g23 - I]`` (6 x 3), the
matrix of Tsai's translation equations ``(R_g - I) t_X = ...``; ``cond(A) = ||A|| ||A^+||``
(2-norm). The paper prints ``[R_g12 -I; R_g23 -I]``; read as a 6 x 6 block matrix it would not
be the matrix of any of the paper's equations, so the minus is read as a subtraction.

Decisions (Tsai defines sigma_R as the RMS error of a rotation's axis vector and leaves the
mapping to a noise model open):

* noise levels are those of :class:`handeye.simulation.NoiseModel`, standard deviations per axis
  of each measured pose (rotation in radians, translation in metres). A relative motion combines
  two independent poses, so ``s_Rg12 = sqrt(2) s_Rg`` and ``s_Rc12 = sqrt(2) s_Rc``;
* the bound is for three stations. For N views it is evaluated on each of the N - 2 consecutive
  triples; the per-triple values are reported, and the plan-level figure is their RMS divided by
  ``sqrt(floor((N - 1) / 2))``, the number of disjoint motion pairs, as if those were independent
  measurements. This scaling is a modelling choice; ``docs/planning.md`` checks it against the
  Monte Carlo prediction;
* the max-error lines of eq. (5) (``Err(R_m)``, ``Err(P_m)``) are not implemented: they need
  maximum error magnitudes, which a Gaussian noise model does not have, and the printed
  ``Err(P_m)`` takes a square root of a sum of lengths, which is dimensionally inconsistent.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.calibration import calibrate
from handeye.errors import DegenerateMotionError, HandEyeWarning, InvalidArgumentError
from handeye.geometry.checks import check_transform, check_transforms
from handeye.geometry.se3 import invert, pose_distance
from handeye.geometry.so3 import rotvec_from_matrix
from handeye.setup import Setup
from handeye.simulation import NoiseModel, default_ground_truth, simulate_capture
from handeye.solvers.diagnostics import MIN_ROTATION_RAD, MotionDiagnostics, diagnose_motions
from handeye.solvers.motions import pair_indices

__all__ = [
    "MonteCarloPrediction",
    "MotionDescriptors",
    "TsaiBound",
    "describe_motions",
    "hand_motions",
    "predict_monte_carlo",
    "tsai_bound",
]

#: Below this sine of the angle between two motions' axes, they count as parallel.
_MIN_SIN_AXES = 1e-9


def _plan(T_target_cam: ArrayLike, X: ArrayLike | None) -> tuple[NDArray, NDArray]:
    T = check_transforms(T_target_cam, "T_target_cam", min_count=3)
    X = default_ground_truth("eye_in_hand")[0] if X is None else check_transform(X, "X")
    return T, X


def hand_motions(
    T_target_cam: ArrayLike, X: ArrayLike | None = None, pairs: str | ArrayLike = "consecutive"
) -> NDArray[np.float64]:
    """Hand motions A_k (M, 4, 4) of a plan, ``X @ inv(T_target_cam[i]) @ T_target_cam[j] @
    inv(X)`` for the view pairs (i, j) (metres); valid for both setups (module docstring).

    ``X`` defaults to the simulator's eye-in-hand ground truth; ``pairs`` as in
    :func:`handeye.solvers.motions.pair_indices`.
    """
    T, X = _plan(T_target_cam, X)
    p = pair_indices(T.shape[0], pairs)
    return X @ invert(T[p[:, 0]]) @ T[p[:, 1]] @ invert(X)


@dataclass(frozen=True)
class TsaiBound:
    """Tsai's eq. (5)-(6) prediction for a plan (radians, metres).

    Attributes
    ----------
    rot_sigma_rad, trans_sigma_m : float
        Plan-level predicted RMS error of the hand-eye rotation (radians) and translation
        (metres): RMS over the triples divided by sqrt(number of disjoint motion pairs).
    triple_rot_sigma_rad, triple_trans_sigma_m : ndarray, shape (N - 2,)
        Eq. (5) for the stations (i, i+1, i+2).
    cond_A : ndarray, shape (N - 2,)
        cond(A) of eq. (6) per triple (inf when the two motions cannot fix the translation).
    axis_angle_rad : ndarray, shape (N - 2,)
        Angle between the rotation axes of the triple's two motions.
    noise : NoiseModel
        The noise levels used.
    """

    rot_sigma_rad: float
    trans_sigma_m: float
    triple_rot_sigma_rad: NDArray[np.float64]
    triple_trans_sigma_m: NDArray[np.float64]
    cond_A: NDArray[np.float64]
    axis_angle_rad: NDArray[np.float64]
    noise: NoiseModel


def _cond(M: NDArray) -> NDArray:
    sv = np.linalg.svd(M, compute_uv=False)
    with np.errstate(divide="ignore"):
        return np.where(sv[..., -1] > 1e-300, sv[..., 0] / sv[..., -1], np.inf)


def tsai_bound(
    T_target_cam: ArrayLike, noise: NoiseModel | None = None, X: ArrayLike | None = None
) -> TsaiBound:
    """Tsai's predicted hand-eye errors of a plan, eq. (5)-(6) (see the module docstring).

    Parameters
    ----------
    T_target_cam : array_like, shape (N, 4, 4)
        Planned camera poses in the board frame, metres, in visiting order; N >= 3.
    noise : NoiseModel, optional
        Per-axis standard deviations of the camera (PnP) and robot pose errors. Default
        ``NoiseModel()`` (camera 0.05 deg / 0.5 mm, robot 0.01 deg / 0.1 mm).
    X : array_like, shape (4, 4), optional
        Rough hand-eye transform (``T_flange_cam`` or ``T_base_cam``), metres; it sets the
        flange displacements |Pg1 - Pg2|. Default: the simulator's eye-in-hand ground truth.

    Returns
    -------
    TsaiBound
        Per-triple and plan-level predictions. A triple whose motions rotate about parallel
        axes, or not at all, predicts an infinite error.
    """
    noise = noise or NoiseModel()
    T, X = _plan(T_target_cam, X)
    A = hand_motions(T, X, "consecutive")
    w = rotvec_from_matrix(A[:, :3, :3])
    theta = np.linalg.norm(w, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        k = w / theta[:, None]
    k1, k2 = k[:-1], k[1:]
    sin_axes = np.linalg.norm(np.cross(k1, k2), axis=-1)
    axis_angle = np.arctan2(sin_axes, np.einsum("ij,ij->i", k1, k2))
    th12 = theta[:-1]
    # |Pc1|: camera-to-board distance at the triple's first station.
    pc1 = np.linalg.norm(T[:-2, :3, 3], axis=-1)
    # |Pg1 - Pg2|: the flange displacement, i.e. the translation of the hand motion.
    pg12 = np.linalg.norm(A[:-1, :3, 3], axis=-1)
    eye = np.eye(3)
    M = np.concatenate([A[:-1, :3, :3] - eye, A[1:, :3, :3] - eye], axis=1)
    cond = _cond(M)
    s_rg, s_pg = np.radians(noise.robot_rot_deg), 1e-3 * noise.robot_trans_mm
    s_rc, s_pc = np.radians(noise.cam_rot_deg), 1e-3 * noise.cam_trans_mm
    s_rel2 = 2.0 * s_rg**2 + 2.0 * s_rc**2  # s_Rg12^2 + s_Rc12^2
    with np.errstate(invalid="ignore", divide="ignore"):
        rot = np.sqrt(4.0 / 3.0 * s_rel2) / (sin_axes * th12)
        inner = (
            16.0 / 9.0 * s_rel2 * pc1**2 / sin_axes**2
            + cond * (2.0 / 3.0 * s_rc**2 * pc1**2 + 4.0 * s_pc**2)
            + 4.0 / 3.0 * s_rg**2 * pg12**2
            + 4.0 * s_pg**2
        )
        trans = np.sqrt(inner) / (2.0 * np.sin(th12 / 2.0))
    # Parallel axes or no rotation: the triple does not determine X (Tsai's bound diverges).
    bad = ~np.isfinite(rot) | (th12 < MIN_ROTATION_RAD) | (sin_axes < _MIN_SIN_AXES)
    rot = np.where(bad, np.inf, rot)
    trans = np.where(bad | ~np.isfinite(trans), np.inf, trans)
    n_pairs = (T.shape[0] - 1) // 2
    with np.errstate(over="ignore"):
        rot_plan = float(np.sqrt(np.mean(rot**2)) / np.sqrt(n_pairs))
        trans_plan = float(np.sqrt(np.mean(trans**2)) / np.sqrt(n_pairs))
    return TsaiBound(
        rot_sigma_rad=rot_plan,
        trans_sigma_m=trans_plan,
        triple_rot_sigma_rad=rot,
        triple_trans_sigma_m=trans,
        cond_A=cond,
        axis_angle_rad=axis_angle,
        noise=noise,
    )


@dataclass(frozen=True)
class MonteCarloPrediction:
    """Simulated hand-eye errors of a plan against the ground truth.

    Attributes
    ----------
    rot_err_rad, trans_err_m : ndarray, shape (K,)
        Error of the estimated X per successful trial: rotation angle (radians) and translation
        distance (metres) between the estimate and the truth.
    n_trials : int
        Trials run; ``n_trials - K`` failed (counted in ``n_failed``): their motions raised
        :class:`DegenerateMotionError`, or fewer than 3 views survived the measurement model's
        visibility checks.
    n_failed : int
    method, pairs : str
    setup : Setup
    noise : NoiseModel
    """

    rot_err_rad: NDArray[np.float64]
    trans_err_m: NDArray[np.float64]
    n_trials: int
    n_failed: int
    method: str
    setup: Setup
    pairs: str
    noise: NoiseModel

    def _q(self, a: NDArray, q: float) -> float:
        return float(np.quantile(a, q)) if a.size else float("nan")

    @property
    def rot_median_rad(self) -> float:
        """Median rotation error, radians."""
        return self._q(self.rot_err_rad, 0.5)

    @property
    def rot_p95_rad(self) -> float:
        """95th percentile of the rotation error, radians."""
        return self._q(self.rot_err_rad, 0.95)

    @property
    def trans_median_m(self) -> float:
        """Median translation error, metres."""
        return self._q(self.trans_err_m, 0.5)

    @property
    def trans_p95_m(self) -> float:
        """95th percentile of the translation error, metres."""
        return self._q(self.trans_err_m, 0.95)

    def describe(self) -> str:
        """One line in degrees and millimetres."""
        return (
            f"{self.method}, {len(self.rot_err_rad)} trials: rotation median "
            f"{np.degrees(self.rot_median_rad):.4f} deg (95% {np.degrees(self.rot_p95_rad):.4f}),"
            f" translation median {1e3 * self.trans_median_m:.3f} mm "
            f"(95% {1e3 * self.trans_p95_m:.3f})"
        )


def predict_monte_carlo(
    T_target_cam: ArrayLike,
    rng: np.random.Generator,
    n_trials: int = 200,
    *,
    setup: Setup | str = Setup.EYE_IN_HAND,
    noise: NoiseModel | None = None,
    method: str = "tsai",
    pairs: str = "all",
    X: ArrayLike | None = None,
    Y: ArrayLike | None = None,
) -> MonteCarloPrediction:
    """Monte-Carlo prediction of a plan's hand-eye error.

    Each trial simulates the plan with :func:`handeye.simulation.simulate_capture` (noise on the
    measured camera and robot poses, per the simulator's noise model), calibrates with
    :func:`handeye.calibrate` and records the error of X against the truth.

    Parameters
    ----------
    T_target_cam : array_like, shape (N, 4, 4)
        Planned camera poses in the board frame, metres.
    rng : numpy.random.Generator
        Source of the noise.
    n_trials : int
        Number of simulated captures, >= 1.
    setup : Setup or {"eye_in_hand", "eye_to_hand"}
    noise : NoiseModel, optional
        Default ``NoiseModel()``.
    method : str
        Solver name for :func:`handeye.calibrate` (default ``"tsai"``, the paper's).
    pairs : {"all", "consecutive", "first"}
        View pairing of the solver (default ``"all"``, the library default).
    X, Y : array_like, shape (4, 4), optional
        Ground truth of the simulation (default :func:`handeye.simulation.default_ground_truth`).

    Returns
    -------
    MonteCarloPrediction
        Errors per trial with median and 95th percentile.
    """
    setup = Setup.parse(setup)
    if isinstance(n_trials, bool) or not isinstance(n_trials, int | np.integer) or n_trials < 1:
        raise InvalidArgumentError(f"n_trials: expected a positive integer, got {n_trials!r}")
    noise = noise or NoiseModel()
    T = check_transforms(T_target_cam, "T_target_cam", min_count=3)
    X = None if X is None else check_transform(X, "X")
    Y = None if Y is None else check_transform(Y, "Y")
    rot, trans = [], []
    failed = 0
    with warnings.catch_warnings():
        # Small-rotation and few-view warnings are the point of the prediction, not news.
        warnings.simplefilter("ignore", HandEyeWarning)
        for _ in range(int(n_trials)):
            cap = simulate_capture(T, rng, setup, noise, X, Y)
            if cap.T_base_flange.shape[0] < 3:
                # A measurement model that rejects views (board out of the image) can leave too
                # few to calibrate: a failed trial, like a degenerate one.
                failed += 1
                continue
            try:
                res = calibrate(cap.T_base_flange, cap.T_cam_target, setup, method, pairs)
            except DegenerateMotionError:
                failed += 1
                continue
            ang, dist = pose_distance(res.X, cap.X_true)
            rot.append(float(ang))
            trans.append(float(dist))
    return MonteCarloPrediction(
        rot_err_rad=np.array(rot),
        trans_err_m=np.array(trans),
        n_trials=int(n_trials),
        n_failed=failed,
        method=method,
        setup=setup,
        pairs=pairs,
        noise=noise,
    )


@dataclass(frozen=True)
class MotionDescriptors:
    """Readable figures of a plan's hand motions (radians, metres).

    Attributes
    ----------
    rotation_angles_rad : ndarray, shape (M,)
        Rotation angle of each hand motion of the chosen pairing.
    axis_angles_rad : ndarray, shape (M - 1,)
        Angle between the rotation axes of successive motions, in [0, pi] (Tsai's
        angle(k_g12, k_g23); only meaningful for ``pairs="consecutive"``).
    flange_steps_m : ndarray, shape (M,)
        Translation of each hand motion (|Pg1 - Pg2| for eye-in-hand).
    view_distances_m : ndarray, shape (N,)
        Camera-to-board-centre distance |Pc| of each view.
    diagnostics : MotionDiagnostics
        Axis scatter eigenvalues, condition number and warnings from
        :func:`handeye.solvers.diagnostics.diagnose_motions` over the same motions.
    """

    rotation_angles_rad: NDArray[np.float64]
    axis_angles_rad: NDArray[np.float64]
    flange_steps_m: NDArray[np.float64]
    view_distances_m: NDArray[np.float64]
    diagnostics: MotionDiagnostics

    @property
    def axis_scatter_eigenvalues(self) -> NDArray[np.float64]:
        """Eigenvalues of the rotation-axis scatter matrix, descending (sum 1)."""
        return self.diagnostics.axis_scatter_eigenvalues

    @property
    def condition_number(self) -> float:
        """Condition number of the translation normal matrix."""
        return self.diagnostics.condition_number

    def describe(self) -> str:
        """A few lines in degrees and millimetres."""
        r = np.degrees(self.rotation_angles_rad)
        a = np.degrees(self.axis_angles_rad)
        lines = [
            f"hand rotations {r.min():.2f}..{r.max():.2f} deg (median {np.median(r):.2f})",
            (
                f"angles between successive axes {a.min():.1f}..{a.max():.1f} deg"
                if a.size
                else "one motion: no axis angle"
            ),
            f"flange steps {1e3 * self.flange_steps_m.min():.1f}.."
            f"{1e3 * self.flange_steps_m.max():.1f} mm; camera distance "
            f"{1e3 * self.view_distances_m.min():.1f}..{1e3 * self.view_distances_m.max():.1f} mm",
            self.diagnostics.describe(),
        ]
        return "\n".join(lines)


def describe_motions(
    T_target_cam: ArrayLike, X: ArrayLike | None = None, pairs: str | ArrayLike = "consecutive"
) -> MotionDescriptors:
    """Motion descriptors of a plan (see :class:`MotionDescriptors`).

    Parameters
    ----------
    T_target_cam : array_like, shape (N, 4, 4)
        Planned camera poses in the board frame, metres.
    X : array_like, shape (4, 4), optional
        Rough hand-eye transform; rotation angles and axis angles do not depend on it, the
        flange steps do. Default: the simulator's eye-in-hand ground truth.
    pairs : {"consecutive", "all", "first"} or array of int, shape (M, 2)
        Which motions to describe (default consecutive, as the robot visits the views).
    """
    T, X = _plan(T_target_cam, X)
    A = hand_motions(T, X, pairs)
    diag = diagnose_motions(A, T.shape[0])
    w = rotvec_from_matrix(A[:, :3, :3])
    theta = np.linalg.norm(w, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        k = w / theta[:, None]
    cross = np.linalg.norm(np.cross(k[:-1], k[1:]), axis=-1)
    axis_angles = np.arctan2(cross, np.einsum("ij,ij->i", k[:-1], k[1:]))
    return MotionDescriptors(
        rotation_angles_rad=theta,
        axis_angles_rad=axis_angles,
        flange_steps_m=np.linalg.norm(A[:, :3, 3], axis=-1),
        view_distances_m=np.linalg.norm(T[:, :3, 3], axis=-1),
        diagnostics=diag,
    )
