"""The eigenvector of the smallest eigenvalue of many symmetric 4x4 matrices, without LAPACK.

The quaternion closed forms (Park's rotation through Horn's matrix, Horaud's eq. 47) need one
extreme eigenvector of a symmetric 4x4 matrix per motion set. ``numpy.linalg.eigh`` pays a
LAPACK call per matrix, which dominates a batch of a thousand small sets; here every matrix is
handled by the same elementwise arithmetic on stacked arrays (a few dozen numpy operations for
the whole stack), and a matrix's result depends on that matrix alone, so a batch and a single
solve agree bit for bit.

Method: the smallest root of the characteristic polynomial (coefficients from the principal
minors) by Newton's iteration from a start certified below every root (Ferrari's closed form less
a margin, else the Laguerre-Samuelson bound; monotone for a real-rooted polynomial), the
eigenvector as the largest column of the adjugate of the shifted matrix (rank one at a simple
eigenvalue), then one Rayleigh-quotient step (the adjugate at the Rayleigh quotient of that
vector), which squares the error the polynomial's conditioning leaves in the eigenvalue: the
vector's error is then of order eps times the spread of the eigenvalues over the gap to the next
one, as ``eigh``'s. A matrix whose three gaps from the smallest eigenvalue have a small product
(:data:`MIN_GAP_PRODUCT`; a multiple eigenvalue has no unique eigenvector, and near one the
adjugate loses digits) goes to ``eigh``, on its own.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

#: Newton steps at most (each matrix stops when a step no longer increases its estimate).
MAX_NEWTON_STEPS = 100
#: Below this largest diagonal entry of the adjugate (about the product of the three gaps from
#: the smallest eigenvalue, with the matrix scaled to entries of at most 1), ``eigh`` solves the
#: matrix. Park's Horn matrices of 15,000 simulated 3- to 5-view subsets: none below it, 0.05 %
#: below 1e-3.
MIN_GAP_PRODUCT = 1e-4

#: The closed-form estimate of the smallest eigenvalue less this margin (eigenvalues scaled to at
#: most about 2) starts Newton's iteration, when certified below every eigenvalue.
START_MARGIN = 1e-6
#: Newton steps shorter than this (eigenvalues scaled to at most about 2) end the iteration:
#: the Rayleigh-quotient step that follows squares the remaining error.
NEWTON_TOLERANCE = 1e-13

# The matrices are held entry-major, (16, H): row 4 i + j holds entry (i, j) of every matrix,
# so that each formula below is a few elementwise operations on contiguous rows.
# 2x2 minors of rows (0, 1) (s0..s5) and rows (2, 3) (c0..c5) over the column pairs (0, 1),
# (0, 2), (0, 3), (1, 2), (1, 3), (2, 3): m[k] = a[P[k]] a[Q[k]] - a[R[k]] a[T[k]], k < 12.
_I = np.array([0, 0, 0, 1, 1, 2])
_J = np.array([1, 2, 3, 2, 3, 3])
_MP, _MQ = np.concatenate([_I, 8 + _I]), np.concatenate([4 + _J, 12 + _J])
_MR, _MT = np.concatenate([4 + _I, 12 + _I]), np.concatenate([_J, 8 + _J])
# The 10 distinct adjugate entries of a symmetric matrix, (0, 0), (1, 1), (2, 2), (3, 3), (0, 1),
# (0, 2), (0, 3), (1, 2), (1, 3), (2, 3), each the sum of three terms sign * a[entry] * m[minor]
# (the Laplace expansion on rows (0, 1) and (2, 3)), added left to right.
_S, _C = 0, 6
_ADJ_TERMS = np.array(
    [
        [(5, _C + 5, 1), (6, _C + 4, -1), (7, _C + 3, 1)],
        [(0, _C + 5, 1), (2, _C + 2, -1), (3, _C + 1, 1)],
        [(12, _S + 4, 1), (13, _S + 2, -1), (15, _S + 0, 1)],
        [(8, _S + 3, 1), (9, _S + 1, -1), (10, _S + 0, 1)],
        [(2, _C + 4, 1), (3, _C + 3, -1), (1, _C + 5, -1)],
        [(13, _S + 5, 1), (14, _S + 4, -1), (15, _S + 3, 1)],
        [(10, _S + 4, 1), (9, _S + 5, -1), (11, _S + 3, -1)],
        [(14, _S + 2, 1), (12, _S + 5, -1), (15, _S + 1, -1)],
        [(8, _S + 5, 1), (10, _S + 2, -1), (11, _S + 1, 1)],
        [(9, _S + 2, 1), (8, _S + 4, -1), (11, _S + 0, -1)],
    ]
)
_AE, _AM = _ADJ_TERMS[..., 0], _ADJ_TERMS[..., 1]
_AS = _ADJ_TERMS[..., 2].astype(float)[..., None]
# Column k of the adjugate as indices into the 10 entries.
_COLUMNS = np.array([[0, 4, 5, 6], [4, 1, 7, 8], [5, 7, 2, 9], [6, 8, 9, 3]])
# Principal 2x2 minors other than s0 (rows 0, 1) and c5 (rows 2, 3): diagonal entries, then
# the off-diagonal one.
_CROSS_D1, _CROSS_D2 = np.array([0, 0, 5, 5]), np.array([10, 15, 10, 15])
_CROSS_OFF = np.array([2, 3, 6, 7])
_DIAG = np.array([0, 5, 10, 15])


def _minors(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """The twelve 2x2 minors (12, H) s0..s5, c0..c5 of matrices held entry-major (16, H)."""
    m: NDArray[np.float64] = a[_MP] * a[_MQ] - a[_MR] * a[_MT]
    return m


def _adjugate(a: NDArray[np.float64], m: NDArray[np.float64]) -> NDArray[np.float64]:
    """The 10 distinct adjugate entries (10, H) of symmetric matrices (entry-major (16, H),
    2x2 minors m (12, H))."""
    t = a[_AE] * m[_AM] * _AS  # (10, 3, H); the signs are exact
    out: NDArray[np.float64] = (t[:, 0] + t[:, 1]) + t[:, 2]
    return out


def _shifted(a: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
    """The matrices (entry-major) minus x I."""
    b: NDArray[np.float64] = a.copy()
    b[_DIAG] = a[_DIAG] - x
    return b


def _adjugate_vector(a: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per matrix: the largest column of its adjugate, normalised (H, 4), and that column's
    diagonal entry (H,). The matrices (entry-major) have a simple eigenvalue near 0: the
    adjugate is then nearly ``c v v^T`` with v that eigenvalue's eigenvector."""
    adj = _adjugate(a, _minors(a))
    best = np.argmax(np.abs(adj[:4]), axis=0)
    cols = np.arange(adj.shape[1])
    v = adj[_COLUMNS[best], cols[:, None]]  # (H, 4)
    sq = v * v
    norm = np.sqrt(((sq[:, 0] + sq[:, 1]) + sq[:, 2]) + sq[:, 3])
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = v / norm[:, None]
    top: NDArray[np.float64] = np.abs(adj[best, cols])
    return unit, top


def _char_poly(a: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
    """(e1, e2, e3, e4) (each (H,)) of det(x I - B) = x^4 - e1 x^3 + e2 x^2 - e3 x + e4 for
    symmetric B (entry-major (16, H)): the sums of the principal minors of orders 1 to 4."""
    d = a[_DIAG]
    e1 = ((d[0] + d[1]) + d[2]) + d[3]
    m = _minors(a)
    cross = a[_CROSS_D1] * a[_CROSS_D2] - a[_CROSS_OFF] * a[_CROSS_OFF]
    e2 = ((((m[0] + m[11]) + cross[0]) + cross[1]) + cross[2]) + cross[3]
    adj = _adjugate(a, m)
    e3 = ((adj[0] + adj[1]) + adj[2]) + adj[3]
    # det = s0 c5 - s1 c4 + s2 c3 + s3 c2 - s4 c1 + s5 c0.
    e4 = ((((m[0] * m[11] - m[1] * m[10]) + m[2] * m[9]) + m[3] * m[8]) - m[4] * m[7]) + m[5] * m[
        6
    ]
    return e1, e2, e3, e4


def _resolvent_estimate(coef: tuple[NDArray[np.float64], ...]) -> NDArray[np.float64]:
    """An estimate (H,) of the smallest root of x^4 - e1 x^3 + e2 x^2 - e3 x + e4 (all roots
    real) in closed form: Ferrari's resolvent cubic, solved by the trigonometric formula (its
    error can reach about sqrt(eps) where roots cluster; Newton's iteration polishes it)."""
    e1, e2, e3, e4 = coef
    m = 0.25 * e1
    # x = y + m: y^4 + P y^2 + Q y + R, roots y1 <= ... <= y4 summing to 0.
    P = e2 - 6.0 * m * m
    Q = (2.0 * e2 - 8.0 * m * m) * m - e3
    R = ((e2 - 3.0 * m * m) * m - e3) * m + e4
    # Resolvent z^3 + 2P z^2 + (P^2 - 4R) z - Q^2, roots (y1 + y2)^2 >= (y1 + y3)^2 >=
    # (y1 + y4)^2; with z = t - 2P/3: t^3 + p t + q.
    p = -P * P / 3.0 - 4.0 * R
    q = (16.0 / 27.0) * P * P * P - (2.0 / 3.0) * P * (P * P - 4.0 * R) - Q * Q
    neg = np.minimum(p, 0.0)
    amp = 2.0 * np.sqrt(-neg / 3.0)
    safe = np.where(neg < 0, neg, -1.0)
    arg = np.where(neg < 0, 1.5 * q / safe * np.sqrt(-3.0 / safe), 1.0)
    phi = np.arccos(np.clip(arg, -1.0, 1.0)) / 3.0
    shift = 2.0 * P / 3.0
    r0 = np.sqrt(np.maximum(amp * np.cos(phi) - shift, 0.0))
    r1 = np.sqrt(np.maximum(amp * np.cos(phi - 2.0 * np.pi / 3.0) - shift, 0.0))
    r2 = np.sqrt(np.maximum(amp * np.cos(phi + 2.0 * np.pi / 3.0) - shift, 0.0))
    # y1 = ((y1 + y2) + (y1 + y3) + (y1 + y4)) / 2, the first two <= 0, and
    # (y1 + y2)(y1 + y3)(y1 + y4) = -Q.
    y1 = -0.5 * ((r0 + r1) + np.where(Q > 0, r2, -r2))
    out: NDArray[np.float64] = m + y1
    return out


def _below_all_roots(
    x: NDArray[np.float64], coef: tuple[NDArray[np.float64], ...]
) -> NDArray[np.bool_]:
    """Whether x (H,) lies below every root of the real-rooted quartic: its value and first
    three derivatives there alternate in sign, starting positive (Budan-Fourier, exact for a
    polynomial with real roots)."""
    e1, e2, e3, e4 = coef
    p = (((x - e1) * x + e2) * x - e3) * x + e4
    d1 = ((4.0 * x - 3.0 * e1) * x + 2.0 * e2) * x - e3
    d2 = (12.0 * x - 6.0 * e1) * x + 2.0 * e2
    d3 = 24.0 * x - 6.0 * e1
    out: NDArray[np.bool_] = (p > 0) & (d1 < 0) & (d2 > 0) & (d3 < 0)
    return out


def _smallest_root(coef: tuple[NDArray[np.float64], ...]) -> NDArray[np.float64]:
    """The smallest root (H,) of x^4 - e1 x^3 + e2 x^2 - e3 x + e4, all roots real, by Newton's
    iteration from below (monotone; each polynomial stops on its own, when a step no longer
    rises by :data:`NEWTON_TOLERANCE`).

    The start is the closed-form estimate less :data:`START_MARGIN` where that is certified
    below every root (:func:`_below_all_roots`), else the Laguerre-Samuelson bound: no root
    lies below m - sqrt(3/4 * sum of squared deviations from the mean m = e1 / 4).
    """
    e1, e2, e3, e4 = coef
    m = 0.25 * e1
    dev = np.maximum(e1 * e1 - 2.0 * e2 - 4.0 * m * m, 0.0)
    bound = m - np.sqrt(0.75 * dev) * (1.0 + 1e-8) - 1e-300
    guess = _resolvent_estimate(coef) - START_MARGIN
    x = np.where(_below_all_roots(guess, coef) & (guess > bound), guess, bound)
    act = np.ones(len(x), dtype=bool)
    for _ in range(MAX_NEWTON_STEPS):
        p = (((x - e1) * x + e2) * x - e3) * x + e4
        dp = ((4.0 * x - 3.0 * e1) * x + 2.0 * e2) * x - e3
        with np.errstate(invalid="ignore", divide="ignore"):
            new = x - p / dp
        rise = act & (new > x)  # False for NaN: no progress
        act = rise & (new - x > NEWTON_TOLERANCE)
        x = np.where(rise, new, x)
        if not act.any():
            break
    return x


def smallest_eigenvectors(S: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit eigenvector (H, 4) of the smallest eigenvalue of each symmetric S (H, 4, 4).

    The sign is fixed by a non-negative first component. A matrix whose smallest eigenvalue is
    close to multiple (the product of its three gaps below :data:`MIN_GAP_PRODUCT`, with the
    matrix scaled to entries of at most 1) is solved by ``numpy.linalg.eigh``, on its own.
    """
    S = np.asarray(S, dtype=np.float64)
    H = len(S)
    if H == 0:
        return np.zeros((0, 4))
    raw = S.reshape(H, 16).T.copy()  # entry-major (16, H), C-contiguous
    mu = 0.25 * (((raw[0] + raw[5]) + raw[10]) + raw[15])
    raw[_DIAG] = raw[_DIAG] - mu
    scale = np.abs(raw).max(axis=0)
    a = raw / np.where(scale > 0, scale, 1.0)
    x = _smallest_root(_char_poly(a))
    v, _ = _adjugate_vector(_shifted(a, x))
    # One Rayleigh-quotient step: the adjugate at v^T B v.
    vt = np.ascontiguousarray(v.T)
    t = a.reshape(4, 4, H) * vt[None]  # t[i, j] = B_ij v_j
    Bv = ((t[:, 0] + t[:, 1]) + t[:, 2]) + t[:, 3]
    u = vt * Bv
    rq = ((u[0] + u[1]) + u[2]) + u[3]
    v2, top = _adjugate_vector(_shifted(a, np.where(np.isfinite(rq), rq, x)))
    out = np.where(v2[:, :1] < 0, -v2, v2)
    bad = ~(np.isfinite(out).all(axis=1) & (top >= MIN_GAP_PRODUCT))
    if bad.any():
        _, vecs = np.linalg.eigh(S[bad])
        out[bad] = vecs[..., 0]
    return out
