"""The least squares of X's translation and one common factor of the camera translations.

Mapping: A_k = hand motion, B_k = camera motion with translation ``t_B`` as given, X = the
hand-eye transform. For a fixed rotation R_X, ``R_A t_X + t_A = R_X (s t_B) + t_X`` is linear
in (t_X, s): ``(R_A - I) t_X - s R_X t_B = -t_A``. Solved from the motions' moments
(:data:`SCALE_MOMENTS`), per motion set, it serves three callers: the unknown-scale solve, the
warning that metric input looks scaled, and the linear closed forms' test of whether a rotation
block off unit scale means scaled input (the joint solve then holds the right answer) or a
scale the motions leave free (then the two-step solve does).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from handeye.solvers.motions import Motions
from handeye.solvers.stacked import (
    TRANSLATION_MOMENTS,
    MomentFunction,
    Moments,
    moments_RA_t_of,
    sum_RA_of,
)

#: Input looks scaled when the best common factor differs from 1 by more than this ...
SCALE_WARN_DEVIATION = 0.05
#: ... and the translation residual with it is below this fraction of the residual without.
SCALE_WARN_GAIN = 0.5
#: The factor counts as determined when the normal matrix's eigenvalues span less than this.
SCALE_CONDITION = 1e-8

#: The moments of the (t_X, s) system: the translation's, and ``ta_tb``, ``tb_tb``, ``ta_ta``
#: (sums of the outer products of the motions' translations).
SCALE_MOMENTS: dict[str, MomentFunction] = {
    **TRANSLATION_MOMENTS,
    "ta_tb": lambda m: np.swapaxes(m.ta, -1, -2) @ m.tb,
    "tb_tb": lambda m: np.swapaxes(m.tb, -1, -2) @ m.tb,
    "ta_ta": lambda m: np.swapaxes(m.ta, -1, -2) @ m.ta,
}


def scale_system(
    m: Motions | Moments, R: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Normal matrices (H, 4, 4), right-hand sides (H, 4) and sums |t_A|^2 (H,) of the (t_X, s)
    system of H motion sets, for rotations R (H, 3, 3) (or (3, 3) for every set).

    ``m``: :class:`Moments` holding :data:`SCALE_MOMENTS` (H sets), or :class:`Motions` (one
    set). Rows ``J_k = [R_A - I, -R t_B]``, right-hand side ``-t_A``: ``J^T J`` and
    ``J^T (-t_A)`` are sums of the moments, so no per-motion work happens here.
    """
    mo = m if isinstance(m, Moments) else Moments.of(m.stacked, SCALE_MOMENTS)
    H = mo.n_sets
    R = np.broadcast_to(R, (H, 3, 3))
    S = sum_RA_of(mo)
    W_ta, W_tb = moments_RA_t_of(mo)
    # sum (R_A - I)^T R t_B = sum_{i,l} R[i, l] W_tb[i, :, l] - R sum t_B.
    cross = np.einsum("hil,hijl->hj", R, W_tb) - np.einsum("hij,hj->hi", R, mo["tb_sum"])
    N = np.empty((H, 4, 4))
    N[:, :3, :3] = 2.0 * mo["count"][:, None, None] * np.eye(3) - S - np.swapaxes(S, -1, -2)
    N[:, :3, 3] = N[:, 3, :3] = -cross
    N[:, 3, 3] = np.einsum("hii->h", mo["tb_tb"])  # |R t_B|^2 = |t_B|^2
    rhs = np.empty((H, 4))
    rhs[:, :3] = mo["ta_sum"] - np.einsum("hiji->hj", W_ta)  # -sum (R_A - I)^T t_A
    rhs[:, 3] = np.einsum("hij,hij->h", R, mo["ta_tb"])  # sum (R t_B) . t_A
    return N, rhs, np.einsum("hii->h", mo["ta_ta"])


def scale_determined(N: NDArray[np.float64], tol: float = SCALE_CONDITION) -> NDArray[np.bool_]:
    """Per set (H,): whether the normal matrices N (H, 4, 4) fix t_X and s together (they do
    not when every camera motion rotates about one common point)."""
    ev = np.linalg.eigvalsh(N)
    out: NDArray[np.bool_] = ev[:, 0] > tol * ev[:, -1]
    return out


def fit_scale(
    m: Motions | Moments, R: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """Best common factor s (H,), the translation residuals' least sums of squares (H, 3), and
    whether the factor is determined (H,), for rotations R_X (H, 3, 3) or (3, 3); s and the
    residuals are NaN where it is not.

    The residuals, each minimised over t_X: with s = 1, with the best s, and with s = 0 (the
    camera translations left out).
    """
    N, rhs, taa = scale_system(m, np.asarray(R, dtype=np.float64))
    H = len(N)
    ok = scale_determined(N)
    s = np.full(H, np.nan)
    res = np.full((H, 3), np.nan)
    if ok.any():
        No, bo, ao = N[ok], rhs[ok], taa[ok]
        Ntt, Nts, bt = No[:, :3, :3], No[:, :3, 3], bo[:, :3]
        x = np.linalg.solve(No, bo[..., None])[..., 0]
        x0 = np.linalg.solve(Ntt, bt[..., None])[..., 0]
        x1 = np.linalg.solve(Ntt, (bt - Nts)[..., None])[..., 0]
        res_one = No[:, 3, 3] - 2.0 * bo[:, 3] + ao - np.sum((bt - Nts) * x1, 1)
        res[ok] = np.maximum(
            np.stack([res_one, ao - np.sum(bo * x, 1), ao - np.sum(bt * x0, 1)], 1), 0.0
        )
        s[ok] = x[:, 3]
    return s, res, ok


def looks_scaled(s: NDArray[np.float64], res: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Per set: whether the camera translations fit the hand motions far better after one
    common factor s, from :func:`fit_scale`'s output: s off 1 by more than
    :data:`SCALE_WARN_DEVIATION` and the residual with it below :data:`SCALE_WARN_GAIN` squared
    times both the residual with s = 1 and the one with s = 0. The last condition keeps motions
    that rotate about one common point out: their camera translations carry no scale (any
    factor fits, and the best is whatever removes most camera noise, near 0), so a factor
    that beats 1 must also beat leaving the camera translations out. False where s is NaN.
    """
    with np.errstate(invalid="ignore"):
        out: NDArray[np.bool_] = (
            (np.abs(s - 1.0) > SCALE_WARN_DEVIATION)
            & (res[:, 1] < SCALE_WARN_GAIN**2 * res[:, 0])
            & (res[:, 1] < SCALE_WARN_GAIN**2 * res[:, 2])
        )
    return out
