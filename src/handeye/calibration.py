"""The frame-explicit calibration interface: poses named by their frames, setup by name.

Eye-in-hand (camera on the flange): pass ``T_base_flange`` (flange pose in the robot base, what
the controller reports) and ``T_cam_target`` (board pose in the camera, from PnP); the result's
X is ``T_flange_cam`` and the constant transform Y is ``T_base_target``.
Eye-to-hand (camera fixed, board on the flange): the same two inputs; X is ``T_base_cam`` and Y
is ``T_flange_target``. The inversion that OpenCV leaves to the user happens here.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import HandEyeError, HandEyeWarning, InvalidArgumentError, ResultCheckWarning
from handeye.geometry.averaging import Spread, pose_spread
from handeye.geometry.checks import check_pose_pairs, check_transforms
from handeye.geometry.se3 import invert, pose_distance
from handeye.plausibility import MAX_MOUNT_M, Fit, implausible, inversion_fits
from handeye.robust_fit import ROBUST_MODES, RobustReport, robust_views
from handeye.setup import Setup
from handeye.solvers.batch import solve_batch
from handeye.solvers.diagnostics import (
    DIAGNOSTIC_MOMENTS,
    MotionDiagnostics,
    diagnose_motions,
    diagnostics_from_sums,
    require_solvable,
)
from handeye.solvers.folds import Folds, leave_one_out
from handeye.solvers.motions import Motions, motions_from_poses
from handeye.solvers.registry import (
    CLOSED_FORMS,
    MOMENT_FORMS,
    MotionSolver,
    PoseSolver,
    get_solver,
)
from handeye.solvers.stacked import Moments, sum_RA_of
from handeye.solvers.streamed import all_pair_moments
from handeye.solvers.unknown_scale import (
    SCALE_MOMENTS,
    check_scale_mode,
    scale_inconsistency,
    solve_with_scale,
)
from handeye.uncertainty import Uncertainty, bootstrap_batch
from handeye.view_noise import flag_deviations


@dataclass(frozen=True, eq=False)
class CalibrationResult:
    """A hand-eye calibration with its residuals and diagnostics.

    Equality is identity: two results are equal only if they are the same object (comparing
    their arrays element by element would be ambiguous).

    Attributes
    ----------
    setup : Setup
        Eye-in-hand or eye-to-hand (a string value is converted).
    method : str
        The solver's registry name.
    X : ndarray, shape (4, 4)
        The hand-eye transform, metres: ``T_flange_cam`` (eye-in-hand) or ``T_base_cam``
        (eye-to-hand). Also available under that name.
    Y : ndarray, shape (4, 4)
        The transform that stays constant across views, metres: ``T_base_target`` (eye-in-hand)
        or ``T_flange_target`` (eye-to-hand), also available under that name. For AX = XB
        methods it is the mean of the per-view estimates ``H_i @ X @ T_cam_target[i]``; AX = YB
        methods solve it directly.
    rot_err_deg, trans_err_mm : ndarray, shape (N,)
        Per view: how far that view's estimate of Y lies from Y (degrees, millimetres).
    spread : Spread
        The per-view estimates of Y about their own mean (the closing-transform spread, the
        same figure as :func:`closing_spread`); for AX = XB methods that mean is Y itself.
    motion_rot_err_deg, motion_trans_err_mm : ndarray, shape (M,)
        Per motion: the AX = XB residual, angle and distance between ``A_k X`` and ``X B_k``
        (empty with ``pairs="all"`` above :data:`STREAM_MOTIONS` motions, whose arrays the
        bounded-memory solve does not form; ``diagnostics`` then holds their sums).
    motions : Motions
        The relative motions the residuals refer to (empty in the same case).
    diagnostics : MotionDiagnostics
        Rotation angles, axis spread and conditioning of the hand motions.
    warnings : tuple of str
        Soft problems found in the input.
    inliers : ndarray of bool, shape (N,)
        The views the calibration used (all of them unless ``robust`` left some out). Per-view
        residuals cover every view; the spread, Y and the motions cover the inliers.
    robust : RobustReport or None
        With ``robust="ransac"`` or ``"lmeds"``: each outlier with its residual, the threshold,
        the noise scales and the flipped board poses.
    scale : float
        The factor the camera translations were multiplied by (1 unless ``scale="estimate"``).
    uncertainty : Uncertainty or None
        X's covariance, sigmas and 95 % bounds by a bootstrap over views (``calibrate(...,
        bootstrap=B, rng=...)``), else None.
    """

    setup: Setup
    method: str
    X: NDArray[np.float64]
    Y: NDArray[np.float64]
    rot_err_deg: NDArray[np.float64]
    trans_err_mm: NDArray[np.float64]
    motion_rot_err_deg: NDArray[np.float64]
    motion_trans_err_mm: NDArray[np.float64]
    motions: Motions
    diagnostics: MotionDiagnostics
    spread: Spread
    warnings: tuple[str, ...] = field(default=())
    inliers: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))
    robust: RobustReport | None = None
    scale: float = 1.0
    uncertainty: Uncertainty | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "setup", Setup.parse(self.setup))
        if len(self.inliers) == 0:
            object.__setattr__(self, "inliers", np.ones(len(self.rot_err_deg), dtype=bool))

    def _named(self, owner: Setup, name: str, value: NDArray[np.float64]) -> NDArray[np.float64]:
        """``value`` if this result's setup is ``owner``, which names it ``name``."""
        if self.setup is not owner:
            raise AttributeError(
                f"{name} is not defined for {self.setup} (it belongs to {owner}): use "
                f"{' / '.join(self.frames)} (or .X / .Y)"
            )
        return value

    @property
    def T_flange_cam(self) -> NDArray[np.float64]:
        """Eye-in-hand X: the camera's pose in the flange, metres (AttributeError otherwise)."""
        return self._named(Setup.EYE_IN_HAND, "T_flange_cam", self.X)

    @property
    def T_base_target(self) -> NDArray[np.float64]:
        """Eye-in-hand Y: the target's pose in the base, metres (AttributeError otherwise)."""
        return self._named(Setup.EYE_IN_HAND, "T_base_target", self.Y)

    @property
    def T_base_cam(self) -> NDArray[np.float64]:
        """Eye-to-hand X: the camera's pose in the base, metres (AttributeError otherwise)."""
        return self._named(Setup.EYE_TO_HAND, "T_base_cam", self.X)

    @property
    def T_flange_target(self) -> NDArray[np.float64]:
        """Eye-to-hand Y: the target's pose in the flange, metres (AttributeError otherwise)."""
        return self._named(Setup.EYE_TO_HAND, "T_flange_target", self.Y)

    @property
    def frames(self) -> tuple[str, str]:
        """The frame names of (X, Y) for this setup."""
        return self.setup.frames

    @property
    def spread_deg(self) -> float:
        """RMS rotation deviation of the per-view Y estimates about their mean, degrees."""
        return self.spread.rot_rms_deg

    @property
    def spread_mm(self) -> float:
        """RMS translation deviation of the per-view Y estimates about their mean, mm."""
        return self.spread.trans_rms_mm


def constant_transform_estimates(
    T_base_flange: NDArray[np.float64],
    T_cam_target: NDArray[np.float64],
    X: NDArray[np.float64],
    setup: Setup | str,
) -> NDArray[np.float64]:
    """Per-view estimates (N, 4, 4) of the constant transform Y = H_i @ X @ T_cam_target[i]."""
    return Setup.parse(setup).hand_poses(T_base_flange) @ X @ T_cam_target


def closing_spread(
    T_base_flange: NDArray[np.float64],
    T_cam_target: NDArray[np.float64],
    X: NDArray[np.float64],
    setup: Setup | str,
) -> Spread:
    """Spread of the constant transform's per-view estimates about their mean (metres, radians).

    Each view closes the chain ``H_i @ X @ T_cam_target[i] == Y`` (``H_i`` the hand poses of
    :meth:`~handeye.setup.Setup.hand_poses`); with a right X and exact data every view gives the
    same Y, so the spread measures how well X fits the data, in the data's own units.

    Parameters
    ----------
    T_base_flange : ndarray, shape (N, 4, 4)
        Pose of the flange in the robot base, one per view (metres).
    T_cam_target : ndarray, shape (N, 4, 4)
        Pose of the target in the camera, one per view (metres).
    X : ndarray, shape (4, 4)
        ``T_flange_cam`` (eye-in-hand) or ``T_base_cam`` (eye-to-hand), metres.
    setup : Setup or {"eye_in_hand", "eye_to_hand"}

    Returns
    -------
    Spread
        The mean Y (``T_base_target`` or ``T_flange_target``) and each view's deviation from it
        (``rot_dev_rad``, ``trans_dev_m``; ``rot_rms_deg``, ``trans_rms_mm``).

    Examples
    --------
    Eye-in-hand, exact data: the true X closes every view on the same Y; an X one millimetre off
    along the camera's x axis does not.

    >>> import numpy as np
    >>> import handeye
    >>> from handeye.geometry import invert, make_transform, matrix_from_rotvec
    >>> rotvecs = [[0, 0, 0], [0.4, 0, 0], [0, 0.5, 0.1], [-0.3, 0.2, 0.6], [0.2, -0.4, -0.3]]
    >>> t = [[0.5, 0.1, 0.4], [0.4, 0.2, 0.5], [0.6, -0.1, 0.4], [0.4, 0, 0.6], [0.5, 0.2, 0.3]]
    >>> T_base_flange = make_transform(matrix_from_rotvec(rotvecs), t)  # 5 views, metres
    >>> T_flange_cam = make_transform(matrix_from_rotvec([0.1, -0.2, 0.3]), [0.05, -0.02, 0.1])
    >>> T_base_target = make_transform(matrix_from_rotvec([0, 0.2, 1.0]), [0.8, 0.1, -0.05])
    >>> T_cam_target = invert(T_flange_cam) @ invert(T_base_flange) @ T_base_target
    >>> s = handeye.closing_spread(T_base_flange, T_cam_target, T_flange_cam, "eye_in_hand")
    >>> print(f"{s.trans_rms_mm:.3f} mm, {s.rot_rms_deg:.3f} deg")
    0.000 mm, 0.000 deg
    >>> off = T_flange_cam @ make_transform(np.eye(3), [0.001, 0, 0])
    >>> s = handeye.closing_spread(T_base_flange, T_cam_target, off, "eye_in_hand")
    >>> print(f"{s.trans_rms_mm:.3f} mm, {s.rot_rms_deg:.3f} deg")
    0.428 mm, 0.000 deg
    """
    return pose_spread(constant_transform_estimates(T_base_flange, T_cam_target, X, setup))


def _solve(
    method: str,
    T_base_flange: NDArray[np.float64],
    T_cam_target: NDArray[np.float64],
    setup: Setup,
    motions: Motions,
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    info = get_solver(method)
    # The registry gives an AX=XB solver a MotionSolver's signature, an AX=YB one a PoseSolver's.
    if info.kind == "AX=XB":
        return cast(MotionSolver, info.func)(motions), None
    # H_i X C_i = Y  <=>  C_i inv(Y) = inv(X) inv(H_i): P = C, Q = inv(H), U = inv(Y), V = inv(X).
    H = setup.hand_poses(T_base_flange)
    U, V = cast(PoseSolver, info.func)(T_cam_target, invert(H))
    return invert(V), invert(U)


def calibrate(
    T_base_flange: ArrayLike,
    T_cam_target: ArrayLike,
    setup: Setup | str = Setup.EYE_IN_HAND,
    method: str = "park",
    pairs: str | ArrayLike = "all",
    normalize: bool = False,
    *,
    robust: str = "none",
    seed: int | np.random.Generator = 0,
    T_cam_target_alt: ArrayLike | None = None,
    cov_cam_target: ArrayLike | None = None,
    scale: str = "known",
    bootstrap: int = 0,
    rng: np.random.Generator | None = None,
) -> CalibrationResult:
    """Hand-eye calibration from per-view robot and camera poses.

    Parameters
    ----------
    T_base_flange : array_like, shape (N, 4, 4)
        Pose of the flange in the robot base, one per view (metres). This is what the robot
        controller reports (OpenCV's ``gripper2base``), in both setups.
    T_cam_target : array_like, shape (N, 4, 4)
        Pose of the calibration target in the camera, one per view (metres); OpenCV's
        ``target2cam``, what ``cv2.solvePnP`` returns.
    setup : Setup or {"eye_in_hand", "eye_to_hand"}
        Camera on the flange, or camera fixed and target on the flange.
    method : str
        A closed form: ``"tsai"``, ``"park"``, ``"horaud"``, ``"andreff"``, ``"daniilidis"``
        (AX = XB) or ``"shah"``, ``"li"`` (AX = YB, solving X and Y together).
    pairs : {"all", "consecutive", "first", "spread"} or array of int, shape (M, 2)
        Which view pairs form the motions of AX = XB solvers. ``"all"`` makes the result
        independent of view order; above :data:`STREAM_MOTIONS` motions its moments are
        accumulated in chunks (memory bounded at any N) and the result's per-motion fields are
        empty. ``"spread"``: about N log2(N) pairs
        (:func:`handeye.solvers.motions.spread_pairs`), also independent of view order, for
        captures of thousands of views (its accuracy against all pairs is measured in
        ``docs/benchmarks.md``). AX = YB solvers use the views directly; the motions then
        serve only for diagnostics and residuals.
    normalize : bool
        Re-orthonormalise slightly non-orthonormal input rotations instead of raising.
    robust : {"none", "ransac", "lmeds"}
        Leave out views that do not fit (a wrong robot pose, a flipped or misdetected board):
        RANSAC with MSAC scoring, or least median of squares, over view triples, the outlier
        test a chi-square quantile of the robustly scaled closing residuals (see
        :mod:`handeye.robust_fit`); ``method`` is then fitted on the inliers only.
    seed : int or numpy.random.Generator
        Seeds the robust subset draw (the same seed gives the same result).
    T_cam_target_alt : array_like, shape (N, 4, 4), optional
        With ``robust``: each view's second planar (IPPE) board pose, NaN where none; a view
        whose other pose agrees with the fit is repaired instead of left out.
    cov_cam_target : array_like, shape (N, 6, 6), optional
        Each board pose's covariance up to a common factor, for a right perturbation
        ``T_cam_target @ exp([omega (rad), v (m)])`` in the target frame: what
        :func:`handeye.vision.pnp.pose_covariance` gives for one pixel of noise. The robust
        test and the suspect-view check then judge each view against its own PnP noise (depth
        and tilt dominated, growing with distance); without it the board's noise is modelled
        by rotation, lateral and depth scales common to all views.
    scale : {"known", "estimate"}
        ``"estimate"``: the camera translations are known only up to one common factor
        (monocular structure from motion, visual odometry); the factor is solved for with X
        (rotation by ``method``, then translation and scale in one linear least squares) and
        returned as ``result.scale``. Supported by tsai, park, horaud and andreff.
    bootstrap : int
        If > 0, that many resamples of the views (with replacement) re-solved by ``method`` give
        X's uncertainty (:func:`handeye.uncertainty.bootstrap_uncertainty`); needs ``rng``.
    rng : numpy.random.Generator, optional
        The bootstrap's random source.

    Returns
    -------
    CalibrationResult
        X (``T_flange_cam`` or ``T_base_cam``), Y, per-view and per-motion residuals in degrees
        and millimetres, diagnostics, and with ``bootstrap`` the uncertainty of X.

    Raises
    ------
    InvalidPoseError
        Malformed poses, mismatched lengths, fewer than 3 views.
    DegenerateMotionError
        Rotations too small or about a single axis: X is not determined.

    Examples
    --------
    Eye-in-hand on exact synthetic data: five flange poses, a known camera mount
    ``T_flange_cam`` and board pose ``T_base_target``, and the board poses the camera would see.

    >>> import numpy as np
    >>> import handeye
    >>> from handeye.geometry import invert, make_transform, matrix_from_rotvec
    >>> rotvecs = [[0, 0, 0], [0.4, 0, 0], [0, 0.5, 0.1], [-0.3, 0.2, 0.6], [0.2, -0.4, -0.3]]
    >>> t = [[0.5, 0.1, 0.4], [0.4, 0.2, 0.5], [0.6, -0.1, 0.4], [0.4, 0, 0.6], [0.5, 0.2, 0.3]]
    >>> T_base_flange = make_transform(matrix_from_rotvec(rotvecs), t)  # 5 views, metres
    >>> T_flange_cam = make_transform(matrix_from_rotvec([0.1, -0.2, 0.3]), [0.05, -0.02, 0.1])
    >>> T_base_target = make_transform(matrix_from_rotvec([0, 0.2, 1.0]), [0.8, 0.1, -0.05])
    >>> T_cam_target = invert(T_flange_cam) @ invert(T_base_flange) @ T_base_target
    >>> res = handeye.calibrate(T_base_flange, T_cam_target, setup="eye_in_hand", method="park")
    >>> np.allclose(res.T_flange_cam, T_flange_cam), np.allclose(res.T_base_target, T_base_target)
    (True, True)
    >>> print(np.round(1e3 * res.T_flange_cam[:3, 3], 3).tolist())  # camera in the flange, mm
    [50.0, -20.0, 100.0]
    >>> print(f"spread {res.spread_mm:.3f} mm, {res.spread_deg:.3f} deg")
    spread 0.000 mm, 0.000 deg
    """
    setup = Setup.parse(setup)
    F = check_transforms(T_base_flange, "T_base_flange", normalize=normalize)
    C = check_transforms(T_cam_target, "T_cam_target", normalize=normalize)
    check_pose_pairs(F, C, "T_base_flange", "T_cam_target")
    info = get_solver(method)
    if robust not in ROBUST_MODES:
        raise InvalidArgumentError(f"robust: expected one of {ROBUST_MODES}, got {robust!r}")
    check_scale_mode(scale, info.name)
    C_alt = None
    if T_cam_target_alt is not None:
        C_alt = np.asarray(T_cam_target_alt, dtype=float)
        if C_alt.shape != C.shape:
            raise InvalidArgumentError(
                f"T_cam_target_alt: expected shape {C.shape}, got {C_alt.shape}"
            )
    shape = _check_cov(cov_cam_target, len(C))
    n = len(F)
    plain = robust == "none" and scale == "known" and not bootstrap
    if plain and isinstance(pairs, str) and pairs == "all" and n * (n - 1) // 2 > STREAM_MOTIONS:
        return _calibrate_streamed(F, C, setup, info.name)
    motions = motions_from_poses(F, C, setup, pairs)
    diag = diagnose_motions(motions, F.shape[0])
    require_solvable(diag)
    for w in diag.warnings:
        warnings.warn(w, HandEyeWarning, stacklevel=2)
    inliers = np.ones(len(F), dtype=bool)
    report = None
    s = 1.0
    if robust != "none":

        def fit(idx: NDArray[np.int64], C_sub: NDArray[np.float64]) -> NDArray[np.float64]:
            m = motions_from_poses(F[idx], C_sub, setup, pairs)
            return _solve(info.name, F[idx], C_sub, setup, m)[0]

        X, report = robust_views(F, C, setup, fit, robust, seed, C_alt, shape)
        inliers = report.inliers
        if report.flipped.any() and C_alt is not None:
            C = np.where(report.flipped[:, None, None], C_alt, C)
        idx = np.flatnonzero(inliers)
        motions = motions_from_poses(F[idx], C[idx], setup, pairs)
        diag = diagnose_motions(motions, len(idx))
        X, Y = _solve(info.name, F[idx], C[idx], setup, motions)
    elif scale == "estimate":
        X, s = solve_with_scale(info.name, motions)
        C = C.copy()
        C[:, :3, 3] *= s
        motions = motions_from_poses(F, C, setup, pairs)
        Y = None
    else:
        X, Y = _solve(info.name, F, C, setup, motions)
        note = scale_inconsistency(motions, X)
        if note:
            warnings.warn(note, HandEyeWarning, stacklevel=2)
            diag = replace(diag, warnings=diag.warnings + (note,))
    Y_views = constant_transform_estimates(F, C, X, setup)
    spread = pose_spread(Y_views[inliers])
    if Y is None:
        Y = spread.mean
    ang, dist = pose_distance(Y, Y_views)
    m_ang, m_dist = pose_distance(motions.A @ X, X @ motions.B)
    notes = diag.warnings + (
        (report.describe(),) if report is not None and (~inliers).any() else ()
    )
    if robust == "none":  # robust estimation names its outliers itself
        notes += result_checks(F, C, setup, X, Y, shape)
    unc = None
    if bootstrap:  # over the views the calibration used
        unc = _bootstrap(F[inliers], C[inliers], setup, info.name, pairs, X, bootstrap, rng)
    return CalibrationResult(
        setup=setup,
        method=info.name,
        X=X,
        Y=Y,
        rot_err_deg=np.degrees(ang),
        trans_err_mm=1e3 * dist,
        motion_rot_err_deg=np.degrees(m_ang),
        motion_trans_err_mm=1e3 * m_dist,
        motions=motions,
        diagnostics=diag,
        spread=spread,
        warnings=notes,
        inliers=inliers,
        robust=report,
        scale=s,
        uncertainty=unc,
    )


#: Above this many all-pairs motions (about 630 views) :func:`calibrate` accumulates the
#: moments in chunks instead of forming every motion: the materialised motions, their matrices
#: and residuals take about 1.3 kB per motion at the peak (660 MB at 1000 views, measured with
#: tracemalloc), which would pass 500 MB a little above this size.
STREAM_MOTIONS = 200_000

#: A fold's outcome in :func:`calibrate_leave_one_out`: (X, Y), or the error calibrate raised.
FoldResult = tuple[NDArray[np.float64], NDArray[np.float64]] | HandEyeError


def calibrate_leave_one_out(
    T_base_flange: ArrayLike,
    T_cam_target: ArrayLike,
    setup: Setup | str = Setup.EYE_IN_HAND,
    method: str = "park",
) -> list[FoldResult]:
    """:func:`calibrate` with ``pairs="all"`` on every leave-one-view-out fold, at O(N) per fold.

    Fold i calibrates on every view but i. Its all-pairs motions are those of the full set that
    do not touch view i, so the AX = XB solvers run from the all-pairs moments minus those of
    view i's N - 1 pairs (:mod:`handeye.solvers.folds`), and the AX = YB solvers on the fold's
    views with the fold's diagnostics formed the same way: O(N) work per fold, O(N^2) for all,
    where re-solving each fold costs O(N^2) each. A fold whose near-pi quaternion signs would
    change is solved alone. Each fold issues the warnings :func:`calibrate` would.

    Parameters
    ----------
    T_base_flange : array_like, shape (N, 4, 4)
        Pose of the flange in the robot base, one per view (metres), N >= 4.
    T_cam_target : array_like, shape (N, 4, 4)
        Pose of the target in the camera, one per view (metres).
    setup : Setup or {"eye_in_hand", "eye_to_hand"}
    method : str
        A closed form of :data:`~handeye.solvers.CLOSED_FORMS`.

    Returns
    -------
    list of (X, Y) or HandEyeError
        Per fold i: X (``T_flange_cam`` or ``T_base_cam``) and Y (``T_base_target`` or
        ``T_flange_target``), metres, equal up to rounding to ``calibrate(T_base_flange[keep],
        T_cam_target[keep], setup, method)`` with ``keep`` every view but i; or the
        :class:`~handeye.errors.HandEyeError` that call raises.
    """
    setup = Setup.parse(setup)
    F = check_transforms(T_base_flange, "T_base_flange")
    C = check_transforms(T_cam_target, "T_cam_target")
    check_pose_pairs(F, C, "T_base_flange", "T_cam_target")
    info = get_solver(method)
    n = len(F)
    if n < 4:
        raise InvalidArgumentError(f"leave-one-out: need at least 4 views, got {n}")
    form = MOMENT_FORMS.get(info.name)
    funcs = {**SCALE_MOMENTS, **DIAGNOSTIC_MOMENTS, **(form.moments if form else {})}
    motions = motions_from_poses(F, C, setup, "all")
    folds = leave_one_out(motions.stacked, n, funcs, form is not None and form.signs)
    out: list[FoldResult] = []
    for i in range(n):
        keep = np.arange(n) != i
        try:
            if folds.exact[i]:
                out.append(_fold(F[keep], C[keep], setup, info.name, folds, i))
            else:
                r = calibrate(F[keep], C[keep], setup, info.name, "all")
                out.append((r.X, r.Y))
        except HandEyeError as exc:
            out.append(exc)
    return out


def _fold(
    F: NDArray[np.float64],
    C: NDArray[np.float64],
    setup: Setup,
    method: str,
    folds: Folds,
    i: int,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(X, Y) of fold i from its moments, with calibrate's checks and warnings in its order."""
    mo = folds.moments.take(np.array([i]))
    lo, hi = folds.extremes[i]
    X, Y, _, _ = _from_moments(F, C, setup, method, mo, (float(lo), float(hi)))
    return X, Y


def _from_moments(
    F: NDArray[np.float64],
    C: NDArray[np.float64],
    setup: Setup,
    method: str,
    mo: Moments,
    extremes: tuple[float, float],
) -> tuple[NDArray[np.float64], NDArray[np.float64], MotionDiagnostics, tuple[str, ...]]:
    """calibrate's steps (pairs="all") from the all-pairs moments ``mo`` (one set) of the views
    F, C: X, Y (metres), the diagnostics and the notes, every warning issued in calibrate's
    order."""
    diag = diagnostics_from_sums(
        len(F),
        int(round(mo["count"][0])),
        np.empty(0),
        mo["axis_scatter"][0],
        int(round(mo["axis_count"][0])),
        sum_RA_of(mo)[0],
        extremes,
    )
    require_solvable(diag)
    for w in diag.warnings:
        warnings.warn(w, HandEyeWarning, stacklevel=4)
    form = MOMENT_FORMS.get(method)
    if form is not None:
        X: NDArray[np.float64] = form.solve(mo)[0]
        Y = None
    else:  # AX = YB: a solve over the views, O(N); the motions serve no purpose there
        H = setup.hand_poses(F)
        U, V = cast(PoseSolver, get_solver(method).func)(C, invert(H))
        X, Y = invert(V), invert(U)
    note = scale_inconsistency(mo, X)
    if note:
        warnings.warn(note, HandEyeWarning, stacklevel=4)
        diag = replace(diag, warnings=diag.warnings + (note,))
    Y_views = constant_transform_estimates(F, C, X, setup)
    if Y is None:
        Y = pose_spread(Y_views).mean
    notes = diag.warnings + result_checks(F, C, setup, X, Y)
    return X, Y, diag, notes


def _calibrate_streamed(
    F: NDArray[np.float64], C: NDArray[np.float64], setup: Setup, method: str
) -> CalibrationResult:
    """calibrate with pairs="all" over more than :data:`STREAM_MOTIONS` motions: the moments
    accumulated in bounded memory (:mod:`handeye.solvers.streamed`); no per-motion fields."""
    form = MOMENT_FORMS.get(method)
    funcs = {**SCALE_MOMENTS, **DIAGNOSTIC_MOMENTS, **(form.moments if form else {})}
    mo, extremes = all_pair_moments(F, C, setup, funcs)
    X, Y, diag, notes = _from_moments(F, C, setup, method, mo, extremes)
    Y_views = constant_transform_estimates(F, C, X, setup)
    ang, dist = pose_distance(Y, Y_views)
    none = np.zeros(0)
    return CalibrationResult(
        setup=setup,
        method=method,
        X=X,
        Y=Y,
        rot_err_deg=np.degrees(ang),
        trans_err_mm=1e3 * dist,
        motion_rot_err_deg=none,
        motion_trans_err_mm=none,
        motions=Motions(
            np.zeros((0, 4)),
            np.zeros((0, 3)),
            np.zeros((0, 4)),
            np.zeros((0, 3)),
            np.zeros((0, 2), dtype=np.int64),
            setup,
        ),
        diagnostics=diag,
        spread=pose_spread(Y_views),
        warnings=notes,
    )


def result_checks(
    F: NDArray[np.float64],
    C: NDArray[np.float64],
    setup: Setup,
    X: NDArray[np.float64],
    Y: NDArray[np.float64],
    cam_shape: NDArray[np.float64] | None = None,
) -> tuple[str, ...]:
    """The checks of a calibration's own result, each issued as a :class:`ResultCheckWarning`
    and returned: views whose closing deviations stand out from their own noise
    (:func:`handeye.view_noise.flag_deviations`, with the board poses' covariance shapes
    ``cam_shape`` (N, 6, 6) when given), and an X that cannot be the setup's
    (:mod:`handeye.plausibility`, default mount distance) with the inversion of the inputs that
    fits instead. F, C, X, Y in metres."""
    notes = []
    flagged = flag_deviations(setup.hand_poses(F), X, C, setup, cam_shape).reasons()
    if flagged:
        views = "; ".join(f"view {i}: {', '.join(r)}" for i, r in flagged.items())
        notes.append(
            f"suspect views (kept): {views}; check these views' robot and target poses, or "
            "pass robust='ransac' to leave such views out"
        )
    why = implausible(F, C, setup, X, Y, MAX_MOUNT_M)
    if why is not None:
        fits = inversion_fits(F, C, setup, MAX_MOUNT_M, _park_fit)
        found = "; ".join(
            f"{f.text}: then the mounted frame is {f.mount_m:.3g} m from the flange and Park's "
            f"closing spread {f.spread_mm:.3g} mm{_pass_hint(f, setup)}"
            for f in fits
        )
        notes.append(
            f"implausible X for {setup}: {why}; "
            + (found or "no inversion of the inputs fits either: check setup, units, conventions")
        )
    for n in notes:
        warnings.warn(n, ResultCheckWarning, stacklevel=3)
    return tuple(notes)


def _check_cov(cov: ArrayLike | None, n: int) -> NDArray[np.float64] | None:
    """``cov_cam_target`` as an (N, 6, 6) array of symmetric positive-definite matrices."""
    if cov is None:
        return None
    S = np.asarray(cov, dtype=float)
    if S.shape != (n, 6, 6):
        raise InvalidArgumentError(f"cov_cam_target: expected shape ({n}, 6, 6), got {S.shape}")
    sym = np.allclose(S, np.swapaxes(S, 1, 2), rtol=1e-8, atol=0.0)
    if not (np.isfinite(S).all() and sym and (np.linalg.eigvalsh(S)[:, 0] > 0).all()):
        bad = (
            int(np.flatnonzero(~np.isfinite(S).all(axis=(1, 2)))[0])
            if not np.isfinite(S).all()
            else None
        )
        where = f" (view {bad} is not finite)" if bad is not None else ""
        raise InvalidArgumentError(
            "cov_cam_target: expected finite, symmetric, positive-definite 6x6 matrices" + where
        )
    return S


def _pass_hint(f: Fit, setup: Setup) -> str:
    """What to pass instead, for an alternative that fits."""
    if f.setup is not setup:
        return f" (pass setup={f.setup.value!r})"
    args = [
        "invert(T_base_flange)" if f.invert_robot else "T_base_flange",
        "invert(T_cam_target)" if f.invert_camera else "T_cam_target",
    ]
    return f" (pass {', '.join(args)})"


def _park_fit(
    F: NDArray[np.float64], C: NDArray[np.float64], setup: Setup
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """Park's X, Y (metres) and closing spread (mm) on validated poses, without checks."""
    motions = motions_from_poses(F, C, setup, "all")
    require_solvable(diagnose_motions(motions, len(F)))
    X, _ = _solve("park", F, C, setup, motions)
    spread = pose_spread(constant_transform_estimates(F, C, X, setup))
    return X, spread.mean, spread.trans_rms_mm


def _bootstrap(
    F: NDArray[np.float64],
    C: NDArray[np.float64],
    setup: Setup,
    method: str,
    pairs: str | ArrayLike,
    X: NDArray[np.float64],
    n_samples: int,
    rng: np.random.Generator | None,
) -> Uncertainty:
    """X's uncertainty by re-solving ``method`` on ``n_samples`` resamples of the views."""
    from handeye.errors import InvalidArgumentError

    if rng is None:
        raise InvalidArgumentError("bootstrap: needs rng (a numpy.random.Generator)")
    if not isinstance(pairs, str):
        raise InvalidArgumentError("bootstrap: needs pairs given by name ('all', ...)")

    def solve_many(idx: NDArray[np.int64]) -> NDArray[np.float64]:
        # The batch equals calibrate() on each resample bit for bit (repeats included).
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", HandEyeWarning)  # the input's, already issued
            return solve_batch(method, F, C, idx, setup, pairs, distinct=False).X

    return bootstrap_batch(solve_many, X, len(F), rng, n_samples)


def calibrate_all(
    T_base_flange: ArrayLike,
    T_cam_target: ArrayLike,
    setup: Setup | str = Setup.EYE_IN_HAND,
    methods: Sequence[str] | None = None,
    pairs: str | ArrayLike = "all",
    normalize: bool = False,
) -> dict[str, CalibrationResult]:
    """:func:`calibrate` with several methods (default :data:`~handeye.solvers.CLOSED_FORMS`).

    The arguments are those of :func:`calibrate`, with ``methods`` (a tuple of closed-form names)
    in place of ``method``. The input's soft warnings (few views, narrow rotation axes) are
    issued once, not once per method.

    Returns
    -------
    dict of str to CalibrationResult
        One result per method, in the order of ``methods``.

    Examples
    --------
    Eye-to-hand on exact synthetic data: the camera is fixed in the base (``T_base_cam``) and
    the board rides on the flange (``T_flange_target``); the inputs are the same two stacks.

    >>> import numpy as np
    >>> import handeye
    >>> from handeye.geometry import invert, make_transform, matrix_from_rotvec
    >>> rotvecs = [[0, 0, 0], [0.4, 0, 0], [0, 0.5, 0.1], [-0.3, 0.2, 0.6], [0.2, -0.4, -0.3]]
    >>> t = [[0.5, 0.1, 0.4], [0.4, 0.2, 0.5], [0.6, -0.1, 0.4], [0.4, 0, 0.6], [0.5, 0.2, 0.3]]
    >>> T_base_flange = make_transform(matrix_from_rotvec(rotvecs), t)  # 5 views, metres
    >>> T_base_cam = make_transform(matrix_from_rotvec([2.0, 0.3, -0.4]), [1.2, 0.3, 0.6])
    >>> T_flange_target = make_transform(matrix_from_rotvec([0, 0.3, 0]), [0.02, 0.01, 0.12])
    >>> T_cam_target = invert(T_base_cam) @ T_base_flange @ T_flange_target
    >>> results = handeye.calibrate_all(T_base_flange, T_cam_target, setup="eye_to_hand")
    >>> list(results)
    ['tsai', 'park', 'horaud', 'andreff', 'daniilidis', 'shah', 'li']
    >>> all(np.allclose(r.T_base_cam, T_base_cam) for r in results.values())
    True
    >>> all(np.allclose(r.T_flange_target, T_flange_target) for r in results.values())
    True
    """
    names = tuple(methods) if methods is not None else CLOSED_FORMS
    if isinstance(methods, str) or not names:
        raise InvalidArgumentError(
            f"methods: expected a non-empty sequence of closed-form names (e.g. "
            f"{CLOSED_FORMS[:2]}), got {methods!r}"
        )
    with warnings.catch_warnings():
        # Warn once for the input, not once per method.
        first = calibrate(T_base_flange, T_cam_target, setup, names[0], pairs, normalize)
        warnings.simplefilter("ignore", HandEyeWarning)
        out = {names[0]: first}
        for n in names[1:]:
            out[n] = calibrate(T_base_flange, T_cam_target, setup, n, pairs, normalize)
    return out
