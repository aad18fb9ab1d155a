"""Sub-pixel chessboard corners by fitting a blurred X-junction to the image around each corner.

Model of the grey levels near a corner ``c`` (pixels, x right, y down, origin at the centre of
the top-left pixel): two straight edges through ``c`` with unit normals ``n1, n2`` (angles
``theta1, theta2``), blurred by a Gaussian of standard deviation ``s`` (optics and pixel
together), with contrast ``a`` and level ``b``::

    I(p) = a * erf(n1 . (p - c) / (sqrt(2) s)) * erf(n2 . (p - c) / (sqrt(2) s)) + b

For perpendicular edges and a Gaussian blur the product of the two erf terms is the blurred
junction exactly; for the sheared junctions of a tilted board it is a close approximation, and
its error is even about ``c`` (the junction is symmetric under a half turn), so it does not move
the fitted centre. A linear illumination term (two more parameters) was tried and left out: on
the real image sets it made the intrinsics RMS 0-10% worse (it trades against the position).
All seven parameters are fitted by damped Gauss-Newton to the image sampled
(bilinearly) on a disc around the corner, weighted by a Gaussian of 0.6 times the disc's radius;
every corner of an image is fitted at once, as arrays.

Why a model fit rather than ``cv2.cornerSubPix``: cornerSubPix takes every gradient in its
window to point at the corner, so an illumination gradient, vignetting, a sharpening halo or the
neighbouring edges in a large window pull it (measured on real images: its intrinsics RMS is up
to 45% above findChessboardCornersSB's with ``CALIB_CB_ACCURACY`` on one set, and below it on
others); the fit models the blur and the contrast and sees every pixel's grey level, not only
its gradient. ``docs/detection.md`` gives the measurements.
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy.special import erf

__all__ = ["fit_corners"]

#: Gauss-Newton iterations (the start is the detector's corner, within about a pixel; on five
#: real image sets a third, fourth or sixth changed the intrinsics RMS by under 3%, mostly up).
FIT_ITERATIONS = 2
#: Samples on the disc are this far apart at most, in units of the disc's radius / 14: a large
#: disc is sampled more coarsely, which keeps a corner's cost near 600 samples.
_MAX_SAMPLES_ACROSS = 28
#: Least contrast ``|a|`` (grey levels, half the step between the squares) of a fitted
#: junction: below it there is no corner to fit (8-bit noise alone is about 1 grey level).
MIN_CONTRAST = 3.0
#: Levenberg damping, relative to the diagonal of the normal matrix.
_DAMPING = 1e-3
_SQRT2 = np.sqrt(2.0)
_TWO_OVER_SQRT_PI = 2.0 / np.sqrt(np.pi)


def _disc(radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Sample offsets (M,) x and y on a disc of ``radius`` px, at most ~28 across."""
    step = max(1.0, 2.0 * radius / _MAX_SAMPLES_ACROSS)
    k = np.arange(-np.floor(radius / step), np.floor(radius / step) + 1) * step
    xx, yy = np.meshgrid(k, k)
    inside = xx**2 + yy**2 <= radius**2
    return xx[inside], yy[inside]


def _model(dx, dy, theta, s):
    """The junction ``f`` (N, M) and its derivatives (N, 5, M) by cx, cy, theta1, theta2, s
    (parameters before samples: the normal equations' products then run as contiguous BLAS)."""
    c1, s1 = np.cos(theta[:, :1]), np.sin(theta[:, :1])
    c2, s2 = np.cos(theta[:, 1:]), np.sin(theta[:, 1:])
    u1, u2 = dx * c1 + dy * s1, dx * c2 + dy * s2
    k = 1.0 / (_SQRT2 * s[:, None])
    e1, e2 = erf(u1 * k), erf(u2 * k)
    g1 = _TWO_OVER_SQRT_PI * k * np.exp(-((u1 * k) ** 2))
    g2 = _TWO_OVER_SQRT_PI * k * np.exp(-((u2 * k) ** 2))
    a1, a2 = g1 * e2, e1 * g2  # d f / d u1, d f / d u2
    jac = np.stack(
        [
            -(a1 * c1 + a2 * c2),
            -(a1 * s1 + a2 * s2),
            a1 * (-dx * s1 + dy * c1),
            a2 * (-dx * s2 + dy * c2),
            -(a1 * u1 + a2 * u2) / s[:, None],
        ],
        axis=1,
    )
    return e1 * e2, jac


def fit_corners(
    gray: np.ndarray,
    uv: np.ndarray,
    theta: np.ndarray,
    spread: float,
    radius: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Fit the module's junction model at every corner.

    Parameters
    ----------
    gray : ndarray, shape (H, W), uint8 or float32
        The image.
    uv : ndarray, shape (N, 2)
        Start positions, pixels (within about a pixel of the corner).
    theta : ndarray, shape (N, 2)
        Start angles of the two edges' normals, radians (from the grid's row and column
        directions).
    spread : float
        Start blur ``s``, pixels (the fit refines it; 1 px is a fair start).
    radius : ndarray, shape (N,)
        Radius of each corner's disc, pixels; it should stay clear of the edges that do not pass
        through the corner. Corners are fitted in groups of equal (rounded) radius.

    Returns
    -------
    uv : ndarray, shape (N, 2)
        Fitted corners, pixels; the start where the fit failed.
    ok : ndarray, shape (N,), bool
        False where the fit diverged (moved farther than half its radius, a blur outside
        (0.2 px, radius)) or found no junction (contrast below ``MIN_CONTRAST``).
    """
    img = np.ascontiguousarray(gray, dtype=np.float32)
    start = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    radius = np.maximum(3.0, np.round(np.asarray(radius, dtype=np.float64).reshape(-1)))
    out, ok = start.copy(), np.zeros(len(start), bool)
    for r in np.unique(radius):
        sel = radius == r
        out[sel], ok[sel] = _fit_group(img, start[sel], np.asarray(theta)[sel], spread, float(r))
    return out, ok


def _fit_group(img, start, theta, spread, radius):
    """:func:`fit_corners` for corners sharing one disc radius."""
    ox, oy = _disc(radius)
    px = (start[:, :1] + ox[None]).astype(np.float32)
    py = (start[:, 1:] + oy[None]).astype(np.float32)
    grey = cv2.remap(img, px, py, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    # The samples and the model in float32 (grey levels carry 8 bits; the steps are solved in
    # float64): it halves the cost of erf and exp, the fit's bulk.
    w = np.exp(-(ox**2 + oy**2) / (2.0 * (0.6 * radius) ** 2)).astype(np.float32)[None]
    ox, oy = ox.astype(np.float32), oy.astype(np.float32)
    # Parameters: cx, cy, theta1, theta2, s (the model's shape), a, b (its contrast and level).
    p = np.column_stack([start, theta, np.full(len(start), max(float(spread), 0.3))])
    lin = None
    for _ in range(FIT_ITERATIONS):
        dx = ox[None] + (start[:, :1] - p[:, :1]).astype(np.float32)
        dy = oy[None] + (start[:, 1:2] - p[:, 1:2]).astype(np.float32)
        f, jac = _model(dx, dy, p[:, 2:4].astype(np.float32), p[:, 4].astype(np.float32))
        if lin is None:  # the first pass: contrast and level for the start's shape
            lin = _contrast(grey, w, f)
        step = _gauss_newton_step(grey, w, f, jac, lin)
        p += step[:, :5]
        lin += step[:, 5:]
    c, s = p[:, :2], p[:, 4]
    ok = (np.linalg.norm(c - start, axis=1) <= 0.5 * radius) & (s > 0.2) & (s < radius)
    ok &= (np.abs(lin[:, 0]) >= MIN_CONTRAST) & np.all(np.isfinite(c), axis=1)
    return np.where(ok[:, None], c, start), ok


def _gauss_newton_step(grey, w, f, jac, lin):
    """One damped Gauss-Newton step (N, 7) of all seven parameters, from the model ``f`` and its
    shape derivatives ``jac`` at the current parameters and contrast/level ``lin`` (N, 2)."""
    res = grey - (lin[:, :1] * f + lin[:, 1:]).astype(np.float32)
    a = lin[:, :1, None].astype(np.float32)
    full = np.concatenate([a * jac, f[:, None], np.ones_like(f)[:, None]], axis=1)  # (N, 7, M)
    wj = full * w[:, None]
    normal = np.matmul(wj, full.transpose(0, 2, 1)).astype(np.float64)
    grad = np.matmul(wj, res[..., None])[..., 0].astype(np.float64)
    diag = np.maximum(np.einsum("nii->ni", normal), 1e-12)
    normal = normal + _DAMPING * np.eye(7)[None] * diag[:, None, :]
    step = np.linalg.solve(normal, grad[..., None])[..., 0]
    step[~np.all(np.isfinite(step), axis=1)] = 0.0
    return step


def _contrast(grey, w, f):
    """Contrast ``a`` and level ``b`` (N, 2) of the model shape ``f`` (N, M) in the samples,
    by weighted least squares."""
    sw, swf, swff = w.sum(axis=1), (w * f).sum(axis=1), (w * f * f).sum(axis=1)
    swg, swfg = (w * grey).sum(axis=1), (w * f * grey).sum(axis=1)
    det = np.maximum(swff * sw - swf**2, 1e-12)
    a = (swfg * sw - swf * swg) / det
    b = (swg - a * swf) / sw
    return np.column_stack([a, b]).astype(np.float64)
