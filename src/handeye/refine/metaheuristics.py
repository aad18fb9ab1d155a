"""Refinement of X alone by a metaheuristic or by Levenberg-Marquardt (the paper's section 4).

Eye-in-hand: X = ``T_flange_cam``; eye-to-hand: X = ``T_base_cam``. The motions are those of
:func:`handeye.solvers.motions_from_poses` (``A_k @ X == X @ B_k``); the paper pairs consecutive
views, the default here.

The metaheuristics search x = ``[q0 qx qy qz Px Py Pz]`` (paper eq. 9) in a box centred on the
start X0: ``+- box[0]`` on each quaternion component and ``+- box[1]`` metres on each
translation component (default 0.01 and 0.01 m; the paper does not state its box). The start
(and with ``seed_closed_forms=True`` every AX = XB closed form's solution, clipped into the box)
replaces wolves of the initial population. The quaternion is normalised and sign-fixed inside
the fitness.

``optimizer="lm"`` runs ``scipy.optimize.least_squares(method="lm")`` from X0 on the residual
vector of the same objective (its squared sum is ``e1^2 + e2^2`` for the paper's objective),
parametrised by a local perturbation ``R = R0 exp([omega]), t = t0 + v``; it therefore minimises
the sum of squares of the terms, not ``e1 + e2`` itself, and the reported ``fun`` is the objective.
Its finite-difference Jacobian evaluations count towards the budget.
"""

from __future__ import annotations

import inspect
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.calibration import calibrate, constant_transform_estimates
from handeye.errors import DegenerateMotionError, HandEyeWarning, InvalidArgumentError
from handeye.geometry.averaging import mean_transform
from handeye.geometry.checks import check_pose_pairs, check_transform, check_transforms
from handeye.geometry.so3 import matrix_from_rotvec
from handeye.optimizers import OPTIMIZERS, OptimizeResult
from handeye.optimizers.base import check_f_cr
from handeye.refine.objectives import (
    OBJECTIVES,
    GeodesicObjective,
    PaperObjective,
    make_objective,
    transform_from_vector,
    vector_from_transform,
)
from handeye.refine.result import RefineResult
from handeye.setup import Setup
from handeye.solvers.motions import Motions, motions_from_poses
from handeye.solvers.registry import AXXB_METHODS, UnknownMethodError

__all__ = ["REFINE_OPTIMIZERS", "refine_x"]

REFINE_OPTIMIZERS = (*OPTIMIZERS, "lm")


class _BudgetSpent(Exception):
    pass


def _check_options(optimizer: str, options: dict | None) -> dict:
    """Validate the metaheuristic's extra keywords here, so a bad one names ``options``."""
    opts = dict(options or {})
    if optimizer == "lm":
        if opts:
            raise InvalidArgumentError(
                f"options: optimizer 'lm' takes no options, got {sorted(opts)}"
            )
        return opts
    sig = inspect.signature(OPTIMIZERS[optimizer])
    accepted = sorted(
        name for name, p in sig.parameters.items() if p.kind is inspect.Parameter.KEYWORD_ONLY
    )
    unknown = sorted(set(opts) - set(accepted))
    if unknown:
        raise InvalidArgumentError(
            f"options: optimizer {optimizer!r} accepts {accepted}, got unknown {unknown}"
        )
    for key in ("F", "CR"):
        if key in opts:
            v = opts[key]
            if isinstance(v, bool) or not isinstance(v, int | float | np.number):
                raise InvalidArgumentError(f"options[{key!r}]: expected a number, got {v!r}")
    check_f_cr(opts.get("F", 0.5), opts.get("CR", 0.9))
    return opts


@dataclass
class _LMTrace:
    """What Levenberg-Marquardt's residual calls record: evaluations, the best so far."""

    best_X: NDArray
    nfe: int = 0
    best_f: float = np.inf
    h_nfe: list[int] = field(default_factory=list)
    h_f: list[float] = field(default_factory=list)


def _run_lm(obj: PaperObjective | GeodesicObjective, X0: NDArray, budget: int) -> OptimizeResult:
    """Levenberg-Marquardt on the objective's residuals from X0, counting every evaluation."""
    from scipy.optimize import least_squares

    t0 = time.perf_counter()
    R0, p0 = X0[:3, :3], X0[:3, 3]
    state = _LMTrace(X0.copy())

    def transform(d: NDArray) -> NDArray:
        T = np.eye(4)
        T[:3, :3] = R0 @ matrix_from_rotvec(d[:3])
        T[:3, 3] = p0 + d[3:]
        return T

    def residuals(d: NDArray) -> NDArray:
        if state.nfe >= budget:
            raise _BudgetSpent
        T = transform(d)
        state.nfe += 1
        f = float(obj(T[None])[0])
        if f < state.best_f:
            state.best_f, state.best_X = f, T
        state.h_nfe.append(state.nfe)
        state.h_f.append(state.best_f)
        return obj.residuals(T)

    try:
        least_squares(residuals, np.zeros(6), method="lm", max_nfev=budget, x_scale=1.0)
    except _BudgetSpent:
        pass
    return OptimizeResult(
        x=vector_from_transform(state.best_X),
        fun=state.best_f,
        nfe=state.nfe,
        nit=0,
        history_nfe=np.asarray(state.h_nfe, dtype=np.int64),
        history_fun=np.asarray(state.h_f, dtype=float),
        time_s=time.perf_counter() - t0,
        optimizer="lm",
    )


def _rotation_misfit_rad(motions: Motions, R: NDArray[np.float64]) -> float:
    """Median over the motions of the angle between ``R_A R`` and ``R R_B`` (radians)."""
    M = np.swapaxes(motions.RA @ R, -1, -2) @ (R @ motions.RB)
    cos = (np.trace(M, axis1=-2, axis2=-1) - 1.0) / 2.0
    return float(np.median(np.arccos(np.clip(cos, -1.0, 1.0))))


def _check_start(
    motions: Motions,
    X0: NDArray[np.float64],
    F: NDArray[np.float64],
    C: NDArray[np.float64],
    setup: Setup,
    pairs: str | ArrayLike,
    box_q: float,
) -> None:
    """Refuse a start the refinement cannot recover from.

    Within the box a quaternion component moves by at most ``box_q``, so X's rotation moves by
    at most about ``4 box_q`` radians (|dq| <= 2 box_q, angle = 2 |dq|), and the misfit
    angle(R_A R, R R_B) of each motion by at most twice that. A start whose median misfit exceeds
    Park's closed form's by more than ``8 box_q`` therefore cannot reach the data's solution:
    it is an X of the other setup, of inverted conventions, or of another rig. Levenberg-Marquardt
    has no box; it is held to the default box's bound (``box_q`` = 0.01, 4.6 deg).
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HandEyeWarning)
        try:
            park = calibrate(F, C, setup, method="park", pairs=pairs).X
        except DegenerateMotionError:
            return  # nothing to compare against; the optimizer's own checks apply
    gap = _rotation_misfit_rad(motions, X0[:3, :3]) - _rotation_misfit_rad(motions, park[:3, :3])
    if gap > 8 * box_q:
        raise InvalidArgumentError(
            f"X0: its rotation misfits the {setup} motions by "
            f"{np.degrees(_rotation_misfit_rad(motions, X0[:3, :3])):.3g} deg (median), "
            f"{np.degrees(gap):.3g} deg more than Park's closed form, beyond the "
            f"{np.degrees(8 * box_q):.3g} deg the search box (+-{box_q:g} per quaternion "
            "component) can remove: is X0 from the other setup or another convention? Start "
            "from handeye.calibrate(...).X"
        )


def refine_x(
    T_base_flange: ArrayLike,
    T_cam_target: ArrayLike,
    X0: ArrayLike,
    setup: Setup | str = Setup.EYE_IN_HAND,
    optimizer: str = "dlh-gwo-de",
    objective: str = "paper",
    budget: int = 60000,
    pop: int = 30,
    seed: int | None = 0,
    pairs: str | ArrayLike = "consecutive",
    *,
    box: tuple[float, float] = (0.01, 0.01),
    seed_closed_forms: bool = False,
    options: dict | None = None,
) -> RefineResult:
    """Refine a hand-eye transform X0 by minimising a consistency objective over the motions.

    Parameters
    ----------
    T_base_flange : array_like, shape (N, 4, 4)
        Pose of the flange in the robot base, one per view (metres).
    T_cam_target : array_like, shape (N, 4, 4)
        Pose of the target in the camera, one per view (metres; OpenCV's ``target2cam``).
    X0 : array_like, shape (4, 4)
        Start: ``T_flange_cam`` (eye-in-hand) or ``T_base_cam`` (eye-to-hand), e.g. a closed form.
    setup : Setup or {"eye_in_hand", "eye_to_hand"}
    optimizer : {"gwo", "igwo", "de", "dlh-gwo-de", "lm"}
    objective : {"paper", "paper-elementwise", "geodesic"}
        See :mod:`handeye.refine.objectives`; the geodesic weight is re-estimated from X0's
        residuals.
    budget : int
        Maximum objective evaluations (initial population included; LM's Jacobian too).
    pop : int
        Population size of the metaheuristics.
    seed : int or None
        Seed of the run (the metaheuristics are deterministic per seed; LM is deterministic).
    pairs : {"consecutive", "all", "first"} or array of int, shape (M, 2)
        View pairs forming the motions.
    box : (float, float)
        Half-widths of the search box: per quaternion component, per translation component (m).
    seed_closed_forms : bool
        Also seed the population with every AX = XB closed form's solution (clipped to the box).
    options : dict, optional
        Extra keywords for the metaheuristic (e.g. ``F``, ``CR``, ``greedy``, ``repair``,
        ``scale``).

    Returns
    -------
    RefineResult
        X, and Y as the mean of the per-view estimates ``H_i @ X @ T_cam_target[i]``; ``nfev``
        and ``history`` count objective evaluations.

    Raises
    ------
    InvalidPoseError
        Malformed poses or X0, mismatched lengths, fewer than 3 views.
    UnknownMethodError
        Unknown optimizer or objective name.
    InvalidArgumentError
        A malformed ``box`` or ``options`` (unknown keyword, ``F`` or ``CR`` outside [0, 1]), a
        negative ``seed``; an ``X0`` whose rotation misfits the motions by more than the box can
        remove (see :func:`_check_start`: an X0 of the other setup or another convention).

    Examples
    --------
    Eye-to-hand on exact synthetic data (camera ``T_base_cam`` fixed, board ``T_flange_target``
    on the flange), from a start about 2.4 mm and 0.13 deg off the true X:

    >>> import numpy as np
    >>> import handeye
    >>> from handeye.geometry import invert, make_transform, matrix_from_rotvec
    >>> rotvecs = [[0, 0, 0], [0.4, 0, 0], [0, 0.5, 0.1], [-0.3, 0.2, 0.6], [0.2, -0.4, -0.3]]
    >>> t = [[0.5, 0.1, 0.4], [0.4, 0.2, 0.5], [0.6, -0.1, 0.4], [0.4, 0, 0.6], [0.5, 0.2, 0.3]]
    >>> T_base_flange = make_transform(matrix_from_rotvec(rotvecs), t)  # 5 views, metres
    >>> T_base_cam = make_transform(matrix_from_rotvec([2.0, 0.3, -0.4]), [1.2, 0.3, 0.6])
    >>> T_flange_target = make_transform(matrix_from_rotvec([0, 0.3, 0]), [0.02, 0.01, 0.12])
    >>> T_cam_target = invert(T_base_cam) @ T_base_flange @ T_flange_target
    >>> nudge = make_transform(matrix_from_rotvec([0.002, 0, -0.001]), [0.002, -0.001, 0.001])
    >>> X0 = T_base_cam @ nudge
    >>> ref = handeye.refine_x(T_base_flange, T_cam_target, X0, setup="eye_to_hand", budget=3000)
    >>> ref.optimizer, ref.nfev <= 3000, ref.fun < ref.fun0
    ('dlh-gwo-de', True, True)

    Levenberg-Marquardt on the same objective reaches the exact X:

    >>> from handeye.geometry import pose_distance
    >>> lm = handeye.refine_x(T_base_flange, T_cam_target, X0, setup="eye_to_hand", optimizer="lm")
    >>> angle, dist = pose_distance(lm.X, T_base_cam)
    >>> print(f"{1e3 * dist:.3f} mm, {np.degrees(angle):.3f} deg from the true T_base_cam")
    0.000 mm, 0.000 deg from the true T_base_cam
    """
    setup = Setup.parse(setup)
    F = check_transforms(T_base_flange, "T_base_flange")
    C = check_transforms(T_cam_target, "T_cam_target")
    check_pose_pairs(F, C, "T_base_flange", "T_cam_target")
    X0 = check_transform(X0, "X0")
    _check_names(optimizer, objective)
    opts = _check_options(optimizer, options)
    if seed is not None and (
        isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0
    ):
        raise InvalidArgumentError(f"seed: expected None or an integer >= 0, got {seed!r}")
    half = None if optimizer == "lm" else _check_box(box)
    motions = motions_from_poses(F, C, setup, pairs)
    _check_start(motions, X0, F, C, setup, pairs, float(box[0]) if optimizer != "lm" else 0.01)
    obj = make_objective(objective, motions, X_ref=X0)
    if half is None:
        lb = ub = np.empty(0)
        res = _run_lm(obj, X0, int(budget))
    else:
        x0 = vector_from_transform(X0)
        lb, ub = x0 - half, x0 + half
        starts = _initial_wolves(F, C, setup, pairs, x0, lb, ub, seed_closed_forms)
        res = OPTIMIZERS[optimizer](
            obj, lb, ub, x0=starts, budget=budget, pop=pop, seed=seed, **opts
        )
    return _assemble_result(F, C, X0, setup, optimizer, objective, motions, obj, res, (lb, ub))


def _check_names(optimizer: str, objective: str) -> None:
    """Reject an unknown optimizer or objective name, listing the known ones."""
    if optimizer not in REFINE_OPTIMIZERS:
        raise UnknownMethodError(
            f"optimizer: unknown {optimizer!r}; choose one of {', '.join(REFINE_OPTIMIZERS)}"
        )
    if objective not in OBJECTIVES:
        raise UnknownMethodError(
            f"objective: unknown {objective!r}; choose one of {', '.join(OBJECTIVES)}"
        )


def _check_box(box: tuple[float, float]) -> NDArray:
    """The search box's half-widths per component of ``[q0 qx qy qz Px Py Pz]``, shape (7,)."""
    try:
        b_q, b_t = (float(v) for v in box)
    except (TypeError, ValueError):
        raise InvalidArgumentError(
            f"box: expected two half-widths (quaternion, metres), got {box!r}"
        ) from None
    half = np.array([b_q] * 4 + [b_t] * 3)
    if not np.all(np.isfinite(half) & (half > 0)):
        raise InvalidArgumentError(f"box: half-widths must be positive and finite, got {box!r}")
    return half


def _initial_wolves(
    F: NDArray,
    C: NDArray,
    setup: Setup,
    pairs: str | ArrayLike,
    x0: NDArray,
    lb: NDArray,
    ub: NDArray,
    seed_closed_forms: bool,
) -> NDArray:
    """The vectors that replace wolves of the initial population: x0, then the closed forms."""
    starts = [x0]
    if seed_closed_forms:
        for name in AXXB_METHODS:
            Xc = calibrate(F, C, setup, method=name, pairs=pairs).X
            xc = vector_from_transform(Xc)
            # Pick the quaternion sign nearest the box centre before clipping.
            if np.dot(xc[:4], x0[:4]) < 0:
                xc[:4] = -xc[:4]
            starts.append(np.clip(xc, lb, ub))
    return np.array(starts)


def _assemble_result(
    F: NDArray,
    C: NDArray,
    X0: NDArray,
    setup: Setup,
    optimizer: str,
    objective: str,
    motions: Motions,
    obj: PaperObjective | GeodesicObjective,
    res: OptimizeResult,
    bounds: tuple[NDArray, NDArray],
) -> RefineResult:
    """X from the best vector, Y as the mean per-view estimate, the paper's terms at X and X0."""
    paper = (
        obj
        if objective == "paper" and isinstance(obj, PaperObjective)
        else PaperObjective(motions)
    )
    X = transform_from_vector(res.x)
    e1, e2 = (float(v[0]) for v in paper.terms(X[None]))
    e1_0, e2_0 = (float(v[0]) for v in paper.terms(X0[None]))
    return RefineResult(
        X=X,
        Y=mean_transform(constant_transform_estimates(F, C, X, setup)),
        fun=float(res.fun),
        fun0=float(obj(X0[None])[0]),
        nfev=res.nfe,
        history=np.column_stack([res.history_nfe.astype(float), res.history_fun]),
        time_s=res.time_s,
        X0=X0,
        setup=setup,
        optimizer=optimizer,
        objective=objective,
        e1=e1,
        e2=e2,
        e1_0=e1_0,
        e2_0=e2_0,
        lb=bounds[0],
        ub=bounds[1],
        motions=motions,
        weight=obj.weight if isinstance(obj, GeodesicObjective) else None,
    )
