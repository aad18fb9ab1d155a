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
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.calibration.bootstrap import bootstrap_closed_form
from handeye.calibration.checks import result_checks
from handeye.calibration.moments import calibrate_streamed, streams
from handeye.calibration.result import CalibrationResult
from handeye.calibration.robust_fit import (
    ROBUST_MODES,
    RobustReport,
    check_cam_shapes,
    solve_robust,
)
from handeye.calibration.solve import constant_transform_estimates, solve_closed_form
from handeye.calibration.uncertainty import Uncertainty
from handeye.errors import HandEyeWarning, InvalidArgumentError
from handeye.geometry.averaging import pose_spread
from handeye.geometry.checks import check_pose_pairs, check_transforms
from handeye.geometry.se3 import pose_distance
from handeye.limits import check_view_count
from handeye.setup import Setup
from handeye.solvers.diagnostics import MotionDiagnostics, diagnose_motions, require_solvable
from handeye.solvers.motions import Motions, motions_from_poses
from handeye.solvers.registry import CLOSED_FORMS, get_solver
from handeye.solvers.unknown_scale import check_scale_mode, solve_with_scale

__all__ = ["calibrate", "calibrate_all"]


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
        :mod:`handeye.calibration.robust_fit`); ``method`` is then fitted on the inliers only.
    seed : int or numpy.random.Generator
        Seeds the robust subset draw and the bootstrap's resamples (the same seed gives the
        same result).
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
        X's uncertainty (:func:`handeye.calibration.bootstrap.bootstrap_closed_form`).
    rng : numpy.random.Generator, optional
        Deprecated (give ``seed``): the bootstrap's random source, as before 0.2.

    Returns
    -------
    CalibrationResult
        X (``T_flange_cam`` or ``T_base_cam``), Y, per-view and per-motion residuals in degrees
        and millimetres, diagnostics, and with ``bootstrap`` the uncertainty of X.

    Raises
    ------
    InvalidPoseError
        Malformed poses, mismatched lengths, fewer than 3 views.
    ResourceLimitError
        More views than :func:`handeye.limits.max_views` (:data:`handeye.limits.MAX_VIEWS`,
        raised by ``with handeye.limits.raised_limits(views=N):``), before any solve.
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
    check_view_count(len(F), "T_base_flange")
    method = get_solver(method).name
    if robust not in ROBUST_MODES:
        raise InvalidArgumentError(f"robust: expected one of {ROBUST_MODES}, got {robust!r}")
    check_scale_mode(scale, method)
    C_alt = _check_alt(T_cam_target_alt, C.shape)
    shape = check_cam_shapes(cov_cam_target, len(C))
    n = len(F)
    if robust == "none" and scale == "known" and not bootstrap and streams(n, pairs):
        return calibrate_streamed(F, C, setup, method)
    if robust != "none":
        fit = _robust_fit(F, C, setup, method, pairs, robust, seed, C_alt, shape, scale)
    elif scale == "estimate":
        fit = _scaled_fit(F, C, setup, method, pairs)
    else:
        sol = solve_closed_form(F, C, setup, method, pairs, stacklevel=3)
        fit = _Fit(sol.X, sol.Y, C, sol.motions, sol.diagnostics, np.ones(n, dtype=bool))
    notes = fit.diagnostics.warnings
    if fit.report is not None and (~fit.inliers).any():
        notes += (fit.report.describe(),)
    # Robust estimation names its outliers itself; the plausibility of X is checked either way.
    notes += result_checks(F, fit.C, setup, fit.X, fit.Y, shape, suspects=robust == "none")
    unc = None
    if bootstrap:  # over the views the calibration used
        if not isinstance(pairs, str):
            raise InvalidArgumentError("bootstrap: needs pairs given by name ('all', ...)")
        gen = _bootstrap_generator(seed, rng)
        keep = fit.inliers
        unc = bootstrap_closed_form(
            method, F[keep], fit.C[keep], setup, fit.X, gen, bootstrap, pairs
        )
    return _result(F, setup, method, fit, notes, unc)


@dataclass(frozen=True, eq=False)
class _Fit:
    """What one of calibrate's branches found: X, Y, the board poses used (flips repaired), the
    motions, their diagnostics, the inliers."""

    X: NDArray[np.float64]
    Y: NDArray[np.float64]
    C: NDArray[np.float64]
    motions: Motions
    diagnostics: MotionDiagnostics
    inliers: NDArray[np.bool_]
    report: RobustReport | None = None
    scale: float = 1.0


def _check_alt(alt: ArrayLike | None, shape: tuple[int, ...]) -> NDArray[np.float64] | None:
    """``T_cam_target_alt`` as an array of the board poses' shape (NaN allowed), or None."""
    if alt is None:
        return None
    try:
        raw = np.asarray(alt)
    except ValueError as exc:  # ragged nesting
        raise InvalidArgumentError(f"T_cam_target_alt: not an array ({exc})") from None
    if raw.dtype.kind not in "fiu":  # a cast to float would drop an imaginary part, read text
        raise InvalidArgumentError(
            f"T_cam_target_alt: expected real numbers (NaN where none), got an array of "
            f"{raw.dtype}"
        )
    out = raw.astype(float)
    if out.shape != shape:
        raise InvalidArgumentError(f"T_cam_target_alt: expected shape {shape}, got {out.shape}")
    return out


def _robust_fit(
    F: NDArray[np.float64],
    C: NDArray[np.float64],
    setup: Setup,
    method: str,
    pairs: str | ArrayLike,
    mode: str,
    seed: int | np.random.Generator,
    C_alt: NDArray[np.float64] | None,
    shape: NDArray[np.float64] | None,
    scale: str = "known",
) -> _Fit:
    """The robust branch: outliers left out, flips repaired, ``method`` on the inliers. With
    ``scale="estimate"`` the camera translations are scaled by the factor of all views first
    (so that the outlier test compares metres with metres), and by the inliers' factor for the
    final solve."""
    s = 1.0
    if scale == "estimate":
        s = _scale_of(F, C, setup, method, pairs)
        C, C_alt = _scaled(C, s), None if C_alt is None else _scaled(C_alt, s)
    sol = solve_robust(F, C, setup, method, pairs, mode, seed, C_alt, shape, stacklevel=4)
    rep, C = sol.report, sol.T_cam_target
    X, motions, diag = sol.X, sol.motions, sol.diagnostics
    Y = sol.Y
    if scale == "estimate":  # X and the factor again from the inliers alone
        idx = np.flatnonzero(rep.inliers)
        X, s_in = solve_with_scale(method, motions_from_poses(F[idx], C[idx], setup, pairs))
        C, s, Y = _scaled(C, s_in), s * s_in, None
        motions = motions_from_poses(F[idx], C[idx], setup, pairs)
    Y = _mean_estimate(F, C, X, setup, rep.inliers) if Y is None else Y
    return _Fit(X, Y, C, motions, diag, rep.inliers, rep, scale=s)


def _scale_of(
    F: NDArray[np.float64],
    C: NDArray[np.float64],
    setup: Setup,
    method: str,
    pairs: str | ArrayLike,
) -> float:
    """The common factor of the camera translations (:func:`solve_with_scale`)."""
    return float(solve_with_scale(method, motions_from_poses(F, C, setup, pairs))[1])


def _scaled(C: NDArray[np.float64], s: float) -> NDArray[np.float64]:
    """Board poses with their translations multiplied by ``s`` (NaN rows stay NaN)."""
    out: NDArray[np.float64] = C.copy()
    out[:, :3, 3] *= s
    return out


def _mean_estimate(
    F: NDArray[np.float64],
    C: NDArray[np.float64],
    X: NDArray[np.float64],
    setup: Setup,
    keep: NDArray[np.bool_],
) -> NDArray[np.float64]:
    """Y as the chordal mean of the views ``keep``'s estimates ``H_i X C_i``."""
    return pose_spread(constant_transform_estimates(F, C, X, setup)[keep]).mean


def _scaled_fit(
    F: NDArray[np.float64],
    C: NDArray[np.float64],
    setup: Setup,
    method: str,
    pairs: str | ArrayLike,
) -> _Fit:
    """The unknown-scale branch: X and the camera translations' factor, then the scaled poses'
    motions."""
    motions = motions_from_poses(F, C, setup, pairs)
    diag = diagnose_motions(motions, F.shape[0])
    require_solvable(diag)
    for w in diag.warnings:
        warnings.warn(w, HandEyeWarning, stacklevel=4)
    X, s = solve_with_scale(method, motions)
    C = _scaled(C, s)
    motions = motions_from_poses(F, C, setup, pairs)
    keep = np.ones(len(F), dtype=bool)
    return _Fit(X, _mean_estimate(F, C, X, setup, keep), C, motions, diag, keep, scale=s)


def _bootstrap_generator(
    seed: int | np.random.Generator, rng: np.random.Generator | None
) -> np.random.Generator:
    """The bootstrap's random source: ``rng`` (deprecated) or the one ``seed`` gives."""
    if rng is not None:
        warnings.warn(
            "calibrate(rng=...) is deprecated: give seed= (an int or a Generator), which now "
            "seeds the bootstrap too; rng goes in 0.3",
            DeprecationWarning,
            stacklevel=3,
        )
        return rng
    return seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)


def _result(
    F: NDArray[np.float64],
    setup: Setup,
    method: str,
    fit: _Fit,
    notes: tuple[str, ...],
    unc: Uncertainty | None,
) -> CalibrationResult:
    """The :class:`CalibrationResult` of a branch's fit: per-view and per-motion residuals."""
    X = fit.X
    Y_views = constant_transform_estimates(F, fit.C, X, setup)
    spread = pose_spread(Y_views[fit.inliers])
    Y = fit.Y
    ang, dist = pose_distance(Y, Y_views)
    m_ang, m_dist = pose_distance(fit.motions.A @ X, X @ fit.motions.B)
    return CalibrationResult(
        setup=setup,
        method=method,
        X=X,
        Y=Y,
        rot_err_deg=np.degrees(ang),
        trans_err_mm=1e3 * dist,
        motion_rot_err_deg=np.degrees(m_ang),
        motion_trans_err_mm=1e3 * m_dist,
        motions=fit.motions,
        diagnostics=fit.diagnostics,
        spread=spread,
        warnings=notes,
        inliers=fit.inliers,
        robust=fit.report,
        scale=fit.scale,
        uncertainty=unc,
    )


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
