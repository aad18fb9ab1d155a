"""Relative motions (A_k, B_k) of AX = XB from absolute poses, for both setups.

Eye-in-hand: the camera rides on the flange. With hand poses ``H_i = T_base_flange[i]`` and
``C_i = T_cam_target[i]``, the board is fixed in the base, ``H_i @ X @ C_i = T_base_target`` for
every view, and X = ``T_flange_cam``.

Eye-to-hand: the camera is fixed, the board rides on the flange. With ``H_i = T_flange_base[i] =
inv(T_base_flange[i])``, ``H_i @ X @ C_i = T_flange_target`` and X = ``T_base_cam``.

For a pair (i, j), eliminating the constant right-hand side gives ``A_k @ X == X @ B_k`` with
``A_k = inv(H_i) @ H_j`` and ``B_k = C_i @ inv(C_j)``. The paper (NOTES.md section 2) prints
B with the indices swapped; the form here is the one that holds exactly on noise-free data.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import InvalidPoseError
from handeye.geometry.se3 import invert

Setup = Literal["eye_in_hand", "eye_to_hand"]
SETUPS = ("eye_in_hand", "eye_to_hand")
PAIRINGS = ("all", "consecutive", "first")


@dataclass(frozen=True)
class Motions:
    """Relative motions of one data set.

    Attributes
    ----------
    A : ndarray, shape (M, 4, 4)
        Hand motions ``inv(H_i) @ H_j`` (metres).
    B : ndarray, shape (M, 4, 4)
        Camera motions ``C_i @ inv(C_j)`` (metres), so that ``A[k] @ X == X @ B[k]``.
    pairs : ndarray of int, shape (M, 2)
        The view indices (i, j) of each motion.
    setup : str
        ``"eye_in_hand"`` or ``"eye_to_hand"``.
    """

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    pairs: NDArray[np.int64]
    setup: str

    def __len__(self) -> int:
        return int(self.A.shape[0])


def check_setup(setup: str) -> str:
    """Return ``setup`` if it names a known setup, else raise a ValueError-compatible error."""
    if setup not in SETUPS:
        raise InvalidPoseError(f"setup: expected one of {SETUPS}, got {setup!r}")
    return setup


def pair_indices(n: int, pairs: str | ArrayLike = "all") -> NDArray[np.int64]:
    """View index pairs (M, 2) for ``n`` views.

    ``"all"``: every pair once (n(n-1)/2 motions); :func:`motions_from_poses` orients them by a
    canonical order of the views, so the result does not depend on the order they are given in;
    ``"consecutive"``: (i, i+1), the paper's choice; ``"first"``: (0, j). An explicit integer
    array of shape (M, 2) is checked and returned.
    """
    if isinstance(pairs, str):
        if pairs == "all":
            i, j = np.triu_indices(n, k=1)
            return np.stack([i, j], axis=1).astype(np.int64)
        if pairs == "consecutive":
            i = np.arange(n - 1)
            return np.stack([i, i + 1], axis=1).astype(np.int64)
        if pairs == "first":
            j = np.arange(1, n)
            return np.stack([np.zeros_like(j), j], axis=1).astype(np.int64)
        raise InvalidPoseError(
            f"pairs: expected one of {PAIRINGS} or an (M, 2) index array, got {pairs!r}"
        )
    p = np.asarray(pairs)
    if p.ndim != 2 or p.shape[1] != 2 or not np.issubdtype(p.dtype, np.integer):
        raise InvalidPoseError(f"pairs: expected an integer array of shape (M, 2), got {p.shape}")
    if p.size and (p.min() < 0 or p.max() >= n):
        raise InvalidPoseError(
            f"pairs: indices must lie in [0, {n - 1}], got {p.min()}..{p.max()}"
        )
    if np.any(p[:, 0] == p[:, 1]):
        k = int(np.argmax(p[:, 0] == p[:, 1]))
        raise InvalidPoseError(f"pairs[{k}]: pairs a view with itself ({p[k, 0]}, {p[k, 1]})")
    return p.astype(np.int64)


def _canonical_orientation(p: NDArray, F: NDArray, C: NDArray) -> NDArray[np.int64]:
    """Orient each pair from the canonically earlier view to the later one.

    The rotation equations of every solver are unchanged when a motion is reversed, but under
    noise their translation equations are not: OpenCV's i < j orientation makes the result
    depend on the order of the views. Ranking the views by their poses (lexicographically on
    the entries of T_base_flange, then T_cam_target) makes "all" depend on the set of views only.
    """
    keys = np.concatenate([F.reshape(len(F), -1), C.reshape(len(C), -1)], axis=1)
    rank = np.empty(len(F), dtype=np.int64)
    rank[np.lexsort(keys.T[::-1])] = np.arange(len(F))
    swap = rank[p[:, 0]] > rank[p[:, 1]]
    return np.where(swap[:, None], p[:, ::-1], p)


def hand_poses(T_base_flange: NDArray, setup: str) -> NDArray[np.float64]:
    """The hand poses H_i of the chain ``H_i @ X @ C_i = const`` for the given setup."""
    return T_base_flange if setup == "eye_in_hand" else invert(T_base_flange)


def motions_from_poses(
    T_base_flange: NDArray,
    T_cam_target: NDArray,
    setup: str = "eye_in_hand",
    pairs: str | ArrayLike = "all",
) -> Motions:
    """Relative motions from validated absolute poses (see the module docstring for the frames).

    Parameters
    ----------
    T_base_flange : ndarray, shape (N, 4, 4)
        Flange pose in the robot base, one per view (metres).
    T_cam_target : ndarray, shape (N, 4, 4)
        Target (board) pose in the camera, one per view (metres).
    setup : {"eye_in_hand", "eye_to_hand"}
    pairs : {"all", "consecutive", "first"} or ndarray of int, shape (M, 2)
    """
    check_setup(setup)
    H = hand_poses(T_base_flange, setup)
    p = pair_indices(H.shape[0], pairs)
    if isinstance(pairs, str) and pairs == "all":
        p = _canonical_orientation(p, T_base_flange, T_cam_target)
    A = invert(H[p[:, 0]]) @ H[p[:, 1]]
    B = T_cam_target[p[:, 0]] @ invert(T_cam_target[p[:, 1]])
    return Motions(A=A, B=B, pairs=p, setup=setup)
