"""Every refiner by name, behind one calling convention.

``run_refiner(name, T_base_flange, T_cam_target, X0, Y0, setup, context)`` starts from a
closed form's (X0, Y0) and returns a :class:`~handeye.refine.result.RefineResult`. The
:class:`RefineContext` carries what some refiners use besides the poses: image points and
intrinsics, and the seed of the stochastic ones. Built in:

``"lsq-pose"``, ``"lsq-reproj"``
    The joint least squares of X and Y (:func:`~handeye.refine.bundle.refine_xy`) on the pose
    cost or on the reprojection cost (which needs image points: :class:`NotApplicable`
    without them).
``"ml"``
    Maximum likelihood with robot and camera noise (:func:`~handeye.refine.ml.refine_ml`): X,
    Y and the true flange poses, image points through the chain with images, the measured
    board poses without; the noise scales estimated (or fixed by the context's ``noise``).
``"lsq"``
    The reprojection cost when the context has image points, else the pose cost.
``"gwo"``, ``"igwo"``, ``"de"``, ``"dlh-gwo-de"``, ``"lm"``
    X alone by :func:`~handeye.refine.metaheuristics.refine` on the paper's objective with its
    defaults (consecutive view pairs, 60,000 evaluations), seeded by the context; Y is the
    mean of the per-view estimates.

The context's ``loss`` (``"linear"``, ``"huber"``, ``"cauchy"``; :mod:`handeye.refine.robust_loss`)
applies to the least-squares refiners (``"lsq*"``, ``"ml"``); the metaheuristics minimise the
paper's objective, which is not a sum of squares, and ignore it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import partial

import numpy as np
from numpy.typing import NDArray

from handeye.errors import HandEyeError
from handeye.refine.bundle import refine_xy
from handeye.refine.metaheuristics import REFINE_OPTIMIZERS, refine_x
from handeye.refine.ml import refine_ml
from handeye.refine.result import RefineResult
from handeye.setup import Setup
from handeye.solvers.registry import UnknownMethodError

__all__ = ["REFINERS", "NotApplicable", "RefineContext", "Refiner", "get_refiner", "run_refiner"]


class NotApplicable(HandEyeError):
    """A refiner that does not apply to this data (e.g. a pixel cost without images)."""


@dataclass(frozen=True)
class RefineContext:
    """What a refiner may use besides the poses.

    Attributes
    ----------
    object_points : list of ndarray, shape (M_i, 3), or None
        Per view: the target's model points in the target frame, metres.
    uv : list of ndarray, shape (M_i, 2), or None
        Per view: their detected image points, pixels.
    K : ndarray, shape (3, 3), or None
        Camera matrix, pixels.
    dist : ndarray or None
        Distortion coefficients (OpenCV order).
    seed : int
        Seed of the stochastic refiners.
    noise : dict of str to float or None
        Noise scales the ``"ml"`` refiner holds fixed (see :func:`~handeye.refine.ml.refine_ml`).
    loss : {"linear", "huber", "cauchy"}
        The least-squares refiners' loss: least squares, or an M-estimator whose scale is
        estimated from the residuals (:mod:`handeye.refine.robust_loss`).
    """

    object_points: Sequence[NDArray] | None = None
    uv: Sequence[NDArray] | None = None
    K: NDArray | None = None
    dist: NDArray | None = None
    seed: int = 0
    noise: Mapping[str, float] | None = None
    loss: str = "linear"

    @property
    def has_images(self) -> bool:
        """Whether image points are given."""
        return self.uv is not None

    def subset(self, keep: NDArray) -> RefineContext:
        """The context restricted to the views ``keep`` (bool mask or indices)."""
        if self.uv is None or self.object_points is None:  # both or neither
            return self
        idx = np.arange(len(self.uv))[keep]
        return RefineContext(
            [self.object_points[i] for i in idx],
            [self.uv[i] for i in idx],
            self.K,
            self.dist,
            self.seed,
            self.noise,
            self.loss,
        )


#: ``func(T_base_flange, T_cam_target, X0, Y0, setup, context) -> RefineResult``.
RefinerFunc = Callable[[NDArray, NDArray, NDArray, NDArray, Setup, RefineContext], RefineResult]


@dataclass(frozen=True)
class Refiner:
    """A registered refiner: its name, what it does, whether it needs images, its function,
    and whether it is ``local``: a descent to the optimum of its cost nearest its start (the
    least-squares and ML refiners), which then does not depend on where near it it starts; a
    population search (the metaheuristics) is not local."""

    name: str
    description: str
    needs_images: bool
    func: RefinerFunc
    local: bool = True


def _lsq(F, C, X0, Y0, setup: Setup, ctx: RefineContext, cost: str | None) -> RefineResult:
    """The bundle on ``cost`` (None: chosen by whether the context has images)."""
    cost = cost or ("reprojection" if ctx.has_images else "pose")
    if cost == "reprojection" and not ctx.has_images:
        raise NotApplicable("the reprojection cost needs image points")
    return refine_xy(
        F,
        C,
        X0,
        Y0,
        setup,
        cost,
        object_points=ctx.object_points,
        uv=ctx.uv,
        K=ctx.K,
        dist=ctx.dist,
        loss=ctx.loss,
    )


def _ml(F, C, X0, Y0, setup: Setup, ctx: RefineContext) -> RefineResult:
    """:func:`refine_ml`: image points when the context has them, else the measured poses."""
    return refine_ml(
        F,
        C,
        X0,
        Y0,
        setup,
        object_points=ctx.object_points,
        uv=ctx.uv,
        K=ctx.K,
        dist=ctx.dist,
        fixed=ctx.noise,
        loss=ctx.loss,
    )


def _metaheuristic(F, C, X0, Y0, setup: Setup, ctx: RefineContext, optimizer: str):
    """:func:`refine` of X alone with its defaults and the context's seed; Y0 is not used."""
    return refine_x(F, C, X0, setup=setup, optimizer=optimizer, seed=ctx.seed)


REFINERS: dict[str, Refiner] = {
    r.name: r
    for r in [
        Refiner(
            "lsq",
            "joint least squares of X and Y: reprojection cost with images, else pose cost",
            False,
            partial(_lsq, cost=None),
        ),
        Refiner(
            "lsq-pose",
            "joint least squares of X and Y: pose consistency (rotations, then translations)",
            False,
            partial(_lsq, cost="pose"),
        ),
        Refiner(
            "ml",
            "maximum likelihood of X, Y and the true flange poses: robot and camera noise, "
            "scales estimated",
            False,
            _ml,
        ),
        Refiner(
            "lsq-reproj",
            "joint least squares of X and Y: reprojection error of the target's points",
            True,
            partial(_lsq, cost="reprojection"),
        ),
        *(
            Refiner(
                name,
                f"X alone by {name} on the paper's objective e1 + e2; Y the mean over views",
                False,
                partial(_metaheuristic, optimizer=name),
                local=False,
            )
            for name in REFINE_OPTIMIZERS
        ),
    ]
}


def get_refiner(name: str) -> Refiner:
    """The refiner registered under ``name``; :class:`UnknownMethodError` lists the names."""
    try:
        return REFINERS[name]
    except (KeyError, TypeError):
        raise UnknownMethodError(
            f"refiner: unknown {name!r}; choose one of {', '.join(REFINERS)}"
        ) from None


def run_refiner(
    name: str,
    T_base_flange: NDArray,
    T_cam_target: NDArray,
    X0: NDArray,
    Y0: NDArray,
    setup: Setup | str,
    context: RefineContext | None = None,
) -> RefineResult:
    """Refine a closed form's (X0, Y0) with the refiner registered under ``name``.

    Parameters
    ----------
    name : str
        A key of :data:`REFINERS`.
    T_base_flange : ndarray, shape (N, 4, 4)
        Pose of the flange in the robot base, one per view (metres).
    T_cam_target : ndarray, shape (N, 4, 4)
        Pose of the target in the camera, one per view (metres).
    X0, Y0 : ndarray, shape (4, 4)
        Start: ``T_flange_cam`` and ``T_base_target`` (eye-in-hand) or ``T_base_cam`` and
        ``T_flange_target`` (eye-to-hand); the refiners of X alone ignore Y0.
    setup : Setup or {"eye_in_hand", "eye_to_hand"}
    context : RefineContext, optional
        Image points, intrinsics and seed (default: none of them, seed 0).

    Returns
    -------
    RefineResult

    Raises
    ------
    UnknownMethodError
        ``name`` is not registered.
    NotApplicable
        The refiner needs image points and the context has none.

    Examples
    --------
    Eye-in-hand on exact synthetic data: the joint least squares of X and Y on the pose cost,
    from a start a few millimetres off, recovers both; the pixel cost needs image points.

    >>> import numpy as np
    >>> import handeye
    >>> from handeye.geometry import invert, make_transform, matrix_from_rotvec
    >>> rotvecs = [[0, 0, 0], [0.4, 0, 0], [0, 0.5, 0.1], [-0.3, 0.2, 0.6], [0.2, -0.4, -0.3]]
    >>> t = [[0.5, 0.1, 0.4], [0.4, 0.2, 0.5], [0.6, -0.1, 0.4], [0.4, 0, 0.6], [0.5, 0.2, 0.3]]
    >>> T_base_flange = make_transform(matrix_from_rotvec(rotvecs), t)  # 5 views, metres
    >>> T_flange_cam = make_transform(matrix_from_rotvec([0.1, -0.2, 0.3]), [0.05, -0.02, 0.1])
    >>> T_base_target = make_transform(matrix_from_rotvec([0, 0.2, 1.0]), [0.8, 0.1, -0.05])
    >>> T_cam_target = invert(T_flange_cam) @ invert(T_base_flange) @ T_base_target
    >>> from handeye.refine import REFINERS, run_refiner
    >>> list(REFINERS)
    ['lsq', 'lsq-pose', 'ml', 'lsq-reproj', 'gwo', 'igwo', 'de', 'dlh-gwo-de', 'lm']
    >>> X0 = T_flange_cam @ make_transform(matrix_from_rotvec([0.002, 0, 0]), [0.003, 0, 0])
    >>> Y0 = T_base_target @ make_transform(np.eye(3), [0, 0.002, 0])
    >>> res = run_refiner("lsq-pose", T_base_flange, T_cam_target, X0, Y0, "eye_in_hand")
    >>> res.optimizer, res.objective
    ('trf', 'pose')
    >>> np.allclose(res.X, T_flange_cam), np.allclose(res.Y, T_base_target)
    (True, True)
    >>> run_refiner("lsq-reproj", T_base_flange, T_cam_target, X0, Y0, "eye_in_hand")
    Traceback (most recent call last):
        ...
    handeye.refine.registry.NotApplicable: the reprojection cost needs image points
    """
    refiner = get_refiner(name)
    setup = Setup.parse(setup)
    ctx = context if context is not None else RefineContext()
    return refiner.func(T_base_flange, T_cam_target, X0, Y0, setup, ctx)
