"""Tsai-Lenz closed form for AX = XB.

R. Y. Tsai and R. K. Lenz, "A new technique for fully autonomous and efficient 3D robotics
hand/eye calibration", IEEE Trans. Robotics and Automation 5(3):345-358, 1989.

Mapping: A_k = hand motion, B_k = camera motion, X = the hand-eye transform (``T_flange_cam``
eye-in-hand, ``T_base_cam`` eye-to-hand); see :mod:`handeye.solvers.motions`.

Rotation: with P = 2 sin(theta/2) n the modified Rodrigues vector of a motion (the vector part of
its quaternion, times 2), eq. (12) ``skew(P_A + P_B) P'_X = P_B - P_A`` is solved for
P'_X = tan(theta_X/2) n_X in least squares, then eq. (14) P_X = 2 P'_X / sqrt(1 + |P'_X|^2).
Translation: eq. (15) ``(R_A - I) t_X = R_X t_B - t_A``. Same equations as OpenCV's
``CALIB_HAND_EYE_TSAI``, with consistent quaternion signs (OpenCV's branch-dependent signs break
motions above 120 deg). The parametrisation cannot express a hand-eye rotation of exactly pi.

Since 4.10 (PR 24897) OpenCV's Tsai discards every motion with |P| = 2 sin(theta/2) outside
[0.3, 1.7], i.e. rotations below 17.3 deg or above 116.4 deg; ``OPENCV_P_WINDOW`` reproduces
that for the OpenCV drop-in. The default here keeps every motion: with consistent signs no motion
is harmful, small rotations weigh little by construction (both sides of eq. 12 scale with
sin(theta/2)), and the paper's star scheme moves by about 15 deg between views, which the window
would discard entirely.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from handeye.errors import DegenerateMotionError
from handeye.geometry.se3 import make_transform
from handeye.geometry.so3 import matrix_from_quat_wxyz
from handeye.solvers.motions import Motions
from handeye.solvers.stacked import (
    TRANSLATION_MOMENTS,
    MomentFunction,
    Moments,
    StackedMotions,
    translation_lstsq_moments,
)

#: OpenCV's window on |P| = 2 sin(theta/2) (rotations of 17.3 to 116.4 deg).
OPENCV_P_WINDOW = (0.3, 1.7)


def _tsai_sums(
    qa: NDArray[np.float64], qb: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """SS = sum s s^T and G = sum d s^T (H, 3, 3), s = P_A + P_B, d = P_B - P_A, from
    sign-consistent quaternions (H, M, 4)."""
    pa, pb = 2.0 * qa[..., 1:], 2.0 * qb[..., 1:]
    s = pa + pb
    d = pb - pa
    return np.swapaxes(s, -1, -2) @ s, np.swapaxes(d, -1, -2) @ s


def _sums_of(m: StackedMotions) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`_tsai_sums` of m's sign-consistent quaternions, formed once per motion stack."""
    sums = m.__dict__.get("_tsai_sums")
    if sums is None:
        # The stack's instance dict (as its cached properties use; a frozen dataclass allows it).
        sums = m.__dict__["_tsai_sums"] = _tsai_sums(*m.quats)
    return sums


#: The moments Tsai's solve reads: the translation's, ``tsai_SS`` and ``tsai_G`` (see
#: :func:`_tsai_sums`) of the sign-consistent quaternions.
TSAI_MOMENTS: dict[str, MomentFunction] = {
    **TRANSLATION_MOMENTS,
    "tsai_SS": lambda m: _sums_of(m)[0],
    "tsai_G": lambda m: _sums_of(m)[1],
}


def solve_tsai_moments(mo: Moments) -> NDArray[np.float64]:
    """X (H, 4, 4), metres, from the :data:`TSAI_MOMENTS` of H motion sets."""
    # sum hat(s)^T hat(s) = sum (|s|^2 I - s s^T) and sum hat(s)^T d = sum d x s, the
    # latter read off the skew part of G = sum d s^T.
    SS, G = mo["tsai_SS"], mo["tsai_G"]
    N = np.trace(SS, axis1=-2, axis2=-1)[:, None, None] * np.eye(3) - SS
    rhs = np.stack([G[:, 1, 2] - G[:, 2, 1], G[:, 2, 0] - G[:, 0, 2], G[:, 0, 1] - G[:, 1, 0]], 1)
    x = np.linalg.solve(N, rhs[..., None])[..., 0]
    q = np.concatenate([np.ones((len(x), 1)), x], axis=1)
    q = q / np.sqrt(1.0 + np.einsum("hi,hi->h", x, x))[:, None]
    R = matrix_from_quat_wxyz(q)
    return make_transform(R, translation_lstsq_moments(mo, R))


def _tsai_x(
    m: StackedMotions, qa: NDArray[np.float64], qb: NDArray[np.float64]
) -> NDArray[np.float64]:
    """X (H, 4, 4) from the motion sets m and their sign-consistent quaternions (H, M, 4)."""
    SS, G = _tsai_sums(qa, qb)
    mo = Moments.of(m, TRANSLATION_MOMENTS)
    return solve_tsai_moments(Moments({**mo.sums, "tsai_SS": SS, "tsai_G": G}))


def solve_tsai_stacked(m: StackedMotions) -> NDArray[np.float64]:
    """X (H, 4, 4), metres, one per motion set of m (every motion kept)."""
    return solve_tsai_moments(Moments.of(m, TSAI_MOMENTS))


def solve_tsai(m: Motions, p_window: tuple[float, float] | None = None) -> NDArray[np.float64]:
    """X (4, 4), metres, from the motions m with A[k] @ X ~= X @ B[k].

    ``p_window = (lo, hi)`` keeps only motions with lo <= |P_A|, |P_B| <= hi, as OpenCV
    does with :data:`OPENCV_P_WINDOW`; None keeps every motion.
    """
    if p_window is None:
        X: NDArray[np.float64] = solve_tsai_stacked(m.stacked)[0]
        return X
    qa, qb = m.quats
    lo, hi = p_window
    na = 2.0 * np.sqrt(np.einsum("ij,ij->i", qa[:, 1:], qa[:, 1:]))
    nb = 2.0 * np.sqrt(np.einsum("ij,ij->i", qb[:, 1:], qb[:, 1:]))
    keep = (na >= lo) & (nb >= lo) & (na <= hi) & (nb <= hi)
    if keep.sum() < 2:
        raise DegenerateMotionError(
            f"Tsai with OpenCV's motion window keeps {int(keep.sum())} of {len(m)} motions "
            f"(it discards rotations below {np.degrees(2 * np.arcsin(lo / 2)):.1f} deg and "
            f"above {np.degrees(2 * np.arcsin(hi / 2)):.1f} deg) and needs 2; OpenCV "
            "returns the identity here without an error. Include larger rotations"
        )
    kept = m.subset(keep)
    Xw: NDArray[np.float64] = _tsai_x(kept.stacked, qa[keep][None], qb[keep][None])[0]
    return Xw
