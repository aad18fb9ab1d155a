"""Outlier views and heavy-tailed noise for robust-estimation studies, and unknown-scale input.

Three kinds of bad view, each replacing the measurement of chosen views:

``"random"``
    the robot pose of another moment: the flange pose replaced by a random pose (uniform
    rotation, position within 0.3 m of the true one);
``"flip"``
    the planar-PnP ambiguity: the board pose replaced by its mirror solution, whose board normal
    is reflected about the camera's line of sight to the board origin (same position);
``"gross"``
    gross Gaussian errors on the board pose: 5 deg and 50 mm standard deviation per axis.

The good views get Student-t noise (heavy tails) on both poses, scaled so that each component has
the stated standard deviation. For every view the second planar solution is returned too (the
flip of the measured board pose; for a flipped view, the unflipped one), as IPPE would give it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from handeye.errors import InvalidArgumentError
from handeye.geometry.se3 import make_transform
from handeye.geometry.so3 import matrix_from_rotvec

OUTLIER_KINDS = ("random", "flip", "gross")
#: Gross errors of the "gross" kind: per-axis standard deviations.
GROSS_ROT_DEG = 5.0
GROSS_TRANS_MM = 50.0


def planar_flip(T_cam_target: NDArray[np.float64]) -> NDArray[np.float64]:
    """The mirror solution (N, 4, 4) of planar PnP: the board normal reflected about the line
    of sight to the board origin, the position kept (metres)."""
    T = np.asarray(T_cam_target, dtype=float)
    n = T[:, :3, 2]
    d = T[:, :3, 3] / np.linalg.norm(T[:, :3, 3], axis=1, keepdims=True)
    n2 = 2.0 * np.sum(n * d, axis=1, keepdims=True) * d - n
    axis = np.cross(n, n2)
    s = np.linalg.norm(axis, axis=1, keepdims=True)
    ang = np.arctan2(s[:, 0], np.sum(n * n2, axis=1))
    rv = axis / np.maximum(s, 1e-300) * ang[:, None]
    return make_transform(matrix_from_rotvec(rv) @ T[:, :3, :3], T[:, :3, 3])


def student_t_perturb(
    T: NDArray[np.float64],
    rng: np.random.Generator,
    rot_deg: float,
    trans_mm: float,
    dof: float = 3.0,
) -> NDArray[np.float64]:
    """Poses (N, 4, 4) times a random right-hand perturbation whose rotation-vector and
    translation components are Student-t with ``dof`` degrees of freedom, scaled to standard
    deviations ``rot_deg`` and ``trans_mm`` (dof > 2)."""
    n = len(T)
    k = np.sqrt((dof - 2.0) / dof)  # a t variate has variance dof / (dof - 2)
    rv = np.radians(rot_deg) * k * rng.standard_t(dof, (n, 3))
    tr = 1e-3 * trans_mm * k * rng.standard_t(dof, (n, 3))
    return T @ make_transform(matrix_from_rotvec(rv), tr)


def corrupt_views(
    T_base_flange: NDArray[np.float64],
    T_cam_target: NDArray[np.float64],
    bad: NDArray[np.int64],
    kind: str,
    rng: np.random.Generator,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(T_base_flange, T_cam_target, T_cam_target_alt) with the views ``bad`` corrupted.

    ``T_cam_target_alt`` holds each view's second planar solution (see the module docstring).
    """
    if kind not in OUTLIER_KINDS:
        raise InvalidArgumentError(f"kind: expected one of {OUTLIER_KINDS}, got {kind!r}")
    F = np.array(T_base_flange, dtype=float)
    C = np.array(T_cam_target, dtype=float)
    alt = planar_flip(C)
    if kind == "random":
        q = rng.normal(size=(len(bad), 4))
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        rv = (
            2.0
            * np.arctan2(np.linalg.norm(q[:, 1:], axis=1), q[:, 0])[:, None]
            * (q[:, 1:] / np.linalg.norm(q[:, 1:], axis=1, keepdims=True))
        )
        F[bad] = make_transform(
            matrix_from_rotvec(rv), F[bad, :3, 3] + rng.uniform(-0.3, 0.3, (len(bad), 3))
        )
    elif kind == "flip":
        alt[bad] = C[bad]
        C[bad] = planar_flip(C[bad])
    else:
        rv = np.radians(GROSS_ROT_DEG) * rng.normal(size=(len(bad), 3))
        tr = 1e-3 * GROSS_TRANS_MM * rng.normal(size=(len(bad), 3))
        C[bad] = C[bad] @ make_transform(matrix_from_rotvec(rv), tr)
        alt[bad] = planar_flip(C[bad])
    return F, C, alt
