"""Synthetic hand-eye problems with exact ground truth, independent of handeye.simulation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation


def rigid(R, t):
    """Poses (..., 4, 4) from rotations (..., 3, 3) and translations (..., 3)."""
    T = np.zeros(np.shape(R)[:-2] + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = t
    T[..., 3, 3] = 1.0
    return T


def inv(T):
    """Inverse of each pose, by numpy (independent of handeye.geometry)."""
    return np.linalg.inv(T)


@dataclass
class Case:
    """A capture (the solver's input) and the X, Y that generated it."""

    setup: str
    T_base_flange: np.ndarray
    T_cam_target: np.ndarray
    X: np.ndarray
    Y: np.ndarray


def make_case(
    seed: int,
    setup: str = "eye_in_hand",
    n: int = 10,
    max_rot_deg: float = 90.0,
    trans_scale: float = 0.2,
    cam_noise: tuple[float, float] = (0.0, 0.0),
) -> Case:
    """Random X, Y and hand poses; T_cam_target from the closed chain, optionally noisy.

    cam_noise = (rotation std in radians, translation std in metres), per axis, applied to
    T_cam_target in its own frame.
    """
    rng = np.random.default_rng(seed)
    X = rigid(Rotation.random(random_state=rng).as_matrix(), rng.normal(scale=0.1, size=3))
    Y = rigid(Rotation.random(random_state=rng).as_matrix(), rng.normal(scale=0.5, size=3))
    base = Rotation.random(random_state=rng)
    rv = rng.normal(size=(n, 3))
    rv *= (np.radians(max_rot_deg) * rng.uniform(0.2, 1.0, n) / np.linalg.norm(rv, axis=1))[
        :, None
    ]
    H = rigid(
        (base * Rotation.from_rotvec(rv)).as_matrix(),
        rng.normal(scale=trans_scale, size=(n, 3)) + [0.4, 0.0, 0.3],
    )
    # Chain H_i X C_i = Y with H = T_base_flange (eye-in-hand) or T_flange_base (eye-to-hand).
    C = inv(X) @ inv(H) @ Y
    F = H if setup == "eye_in_hand" else inv(H)
    if cam_noise != (0.0, 0.0):
        dR = Rotation.from_rotvec(rng.normal(scale=cam_noise[0], size=(n, 3))).as_matrix()
        C = C @ rigid(dR, rng.normal(scale=cam_noise[1], size=(n, 3)))
    return Case(setup, F, C, X, Y)


def pose_error(T_est, T_true):
    """(rotation angle in radians, translation distance in metres) between two poses."""
    dR = T_est[:3, :3].T @ T_true[:3, :3]
    # scipy's magnitude stays accurate near zero, where arccos((trace - 1) / 2) does not.
    ang = Rotation.from_matrix(dR).magnitude()
    return ang, np.linalg.norm(T_est[:3, 3] - T_true[:3, 3])


def kronecker_gap(case: Case) -> float:
    """How far the hand motions are from all turning about one axis: the relative gap
    ``1 - s2 / s1`` between the two largest singular values of ``sum_i kron(R_i, R_i)`` over
    the hand rotations R_i (T_base_flange, inverted for eye-to-hand).

    0 when every motion turns about one common axis, small when they nearly do, weighted by
    their angles (the axis scatter of the solvers' diagnostics is not). X's rotation about such
    an axis is weakly determined, and rounding on exact data moves X by about eps / gap. For
    Shah's method the bound is Wedin's: its rotations are the top singular vectors of
    ``sum_i kron(R_Q_i, R_P_i)``, which on exact data has these singular values.
    """
    R = case.T_base_flange[:, :3, :3]
    if case.setup == "eye_to_hand":
        R = np.swapaxes(R, -1, -2)
    s = np.linalg.svd(sum(np.kron(Ri, Ri) for Ri in R), compute_uv=False)
    return float(1.0 - s[1] / s[0])
