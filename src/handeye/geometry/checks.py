"""Validation of poses at public entry points, with errors that name the argument and the index.

``check_transform`` / ``check_transforms`` return the converted float64 array so that callers can
write ``T = check_transforms(T, "T_base_flange")``. Nothing is normalised silently: a rotation that
is not orthonormal raises unless the caller passes ``normalize=True``.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import TYPE_CHECKING, TypedDict

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import HandEyeWarning, InvalidPoseError
from handeye.geometry.so3 import project_to_so3

if TYPE_CHECKING:
    # typing.Unpack is Python 3.11+; typing_extensions (a dependency of mypy) has it for 3.10.
    from typing_extensions import Unpack

#: Default tolerance on max |R^T R - I| for a rotation to count as orthonormal.
ORTHONORMAL_ATOL = 1e-6
#: Beyond this deviation ``normalize=True`` refuses: the matrix is no rotation at all.
_NORMALIZE_LIMIT = 0.1
_LAST_ROW = np.array([0.0, 0.0, 0.0, 1.0])
#: Translations above this (metres) look like millimetres given as metres.
MM_SUSPECT_M = 10.0


def _label(name: str, single: bool) -> Callable[[int], str]:
    """``name[i]`` for a view of a stack, ``name`` for a lone pose."""
    return (lambda i: name) if single else (lambda i: f"{name}[{i}]")


def check_rotations(
    R: ArrayLike, name: str, *, normalize: bool = False, atol: float = ORTHONORMAL_ATOL
) -> NDArray[np.float64]:
    """Check a stack of rotation matrices (N, 3, 3); return it as float64 (re-orthonormalised
    when ``normalize`` is true). Raises :class:`InvalidPoseError` naming ``name[i]``."""
    try:
        R = np.asarray(R, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidPoseError(f"{name}: cannot be read as a numeric array ({exc})") from None
    if R.ndim != 3 or R.shape[1:] != (3, 3):
        raise InvalidPoseError(f"{name}: expected shape (N, 3, 3), got {R.shape}")
    _check_finite(R, name)
    return _check_orthonormal(R, name, normalize=normalize, atol=atol)


def _check_finite(a: NDArray[np.float64], name: str, single: bool = False) -> None:
    if np.isfinite(a).all():
        return
    bad = ~np.isfinite(a.reshape(a.shape[0], -1)).all(axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        raise InvalidPoseError(
            f"{_label(name, single)(i)}: contains non-finite values (NaN or inf); "
            f"{int(bad.sum())} of {a.shape[0]} poses are affected"
        )


def _check_orthonormal(
    R: NDArray[np.float64],
    name: str,
    *,
    normalize: bool,
    atol: float,
    single: bool = False,
    rounding: float = 0.0,
) -> NDArray[np.float64]:
    lab = _label(name, single)
    dev = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(axis=(-2, -1))
    if rounding:
        R, dev = _unrounded(R, dev, name, lab, atol, rounding)
    # det of an orthonormal matrix is +-1; only the sign needs checking when dev is small.
    det = np.linalg.det(R)
    neg = det < 0
    if neg.any():
        i = int(np.argmax(neg))
        raise InvalidPoseError(
            f"{lab(i)}: rotation has det = {det[i]:.3f} < 0 (a reflection, not a rotation); "
            "check the handedness of the frames or a sign flip in one axis"
        )
    worst = int(np.argmax(dev))
    if dev[worst] > atol:
        if not normalize:
            raise InvalidPoseError(
                f"{lab(worst)}: rotation is not orthonormal (max |R^T R - I| = "
                f"{dev[worst]:.1e} > {atol:.0e}); check for a transposed or scaled matrix, or "
                "pass normalize=True to re-orthonormalise rounded rotations"
            )
        if dev[worst] > _NORMALIZE_LIMIT:
            raise InvalidPoseError(
                f"{lab(worst)}: rotation is too far from orthonormal to re-orthonormalise "
                f"(max |R^T R - I| = {dev[worst]:.2e} > {_NORMALIZE_LIMIT}); it is not a "
                "rounded rotation: check the input"
            )
        R = project_to_so3(R)
    return R


def _unrounded(
    R: NDArray[np.float64],
    dev: NDArray[np.float64],
    name: str,
    lab: Callable[[int], str],
    atol: float,
    rounding: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Rotations off orthonormal by more than ``atol`` but at most ``rounding`` (printed
    values' rounding) projected onto SO(3), with one warning, and their deviation set to 0; one
    off by more, yet not wildly (those the general check names), refused as not rounded."""
    bad = (dev > rounding) & (dev <= _NORMALIZE_LIMIT)
    if bad.any():
        i = int(np.argmax(bad))
        raise InvalidPoseError(
            f"{lab(i)}: rotation is not orthonormal (max |R^T R - I| = {dev[i]:.1e}, more "
            f"than a printed matrix's rounding, {rounding:g}); check for a transposed or scaled "
            "matrix"
        )
    fix = (dev > atol) & (dev <= rounding)
    if not fix.any():
        return R, dev
    warnings.warn(
        f"{name}: {int(fix.sum())} rotation(s) re-orthonormalised (max |R^T R - I| = "
        f"{float(dev[fix].max()):.1e}, the rounding of a printed matrix)",
        HandEyeWarning,
        stacklevel=5,
    )
    return np.where(fix[:, None, None], project_to_so3(R), R), np.where(fix, 0.0, dev)


def _real_array(T: ArrayLike, name: str) -> NDArray[np.generic]:
    """``T`` as an array of real numbers (integer or float), or an InvalidPoseError naming
    ``name``: ragged nesting, complex numbers (whose imaginary part a cast to float drops),
    booleans, strings (``"0.5_0"`` would read as 0.5) and objects are refused."""
    try:
        arr = np.asarray(T)
    except (TypeError, ValueError) as exc:
        raise InvalidPoseError(f"{name}: cannot be read as a numeric array ({exc})") from None
    if arr.dtype.kind not in "fiu":
        raise InvalidPoseError(
            f"{name}: cannot be read as a numeric array: expected real numbers (float or "
            f"integer), got an array of {arr.dtype}"
        )
    return arr


def check_transforms(
    T: ArrayLike,
    name: str,
    *,
    normalize: bool = False,
    atol: float = ORTHONORMAL_ATOL,
    min_count: int = 1,
    warn_units: bool = True,
    rounding: float = 0.0,
    _single: bool = False,
) -> NDArray[np.float64]:
    """Check a stack of rigid transforms (N, 4, 4) and return it as float64.

    Parameters
    ----------
    T : array_like, shape (N, 4, 4)
        Homogeneous transforms, translations in metres.
    name : str
        Argument name used in messages, e.g. ``"T_base_flange"``.
    normalize : bool
        Re-orthonormalise rotations that are off by more than ``atol`` (but below 0.1).
    atol : float
        Tolerance on max |R^T R - I|.
    min_count : int
        Minimum number of poses.
    warn_units : bool
        Warn (:class:`HandEyeWarning`) when translations exceed 10 m, which suggests millimetres.
    rounding : float
        For values read from a file: rotations off by more than ``atol`` but at most this are
        the rounding of printed values, re-orthonormalised with one :class:`HandEyeWarning`;
        one off by more (below 0.1) is refused as not rounded. 0: no such allowance.

    Raises
    ------
    InvalidPoseError
        Not real numbers (complex, boolean, string, object, ragged), wrong shape, non-finite
        entries, last row not [0, 0, 0, 1], det < 0, not orthonormal.
    """
    T = np.array(_real_array(T, name), dtype=float)
    if T.ndim != 3 or T.shape[1:] != (4, 4):
        raise InvalidPoseError(f"{name}: expected shape (N, 4, 4), got {T.shape}")
    if T.shape[0] < min_count:
        raise InvalidPoseError(f"{name}: need at least {min_count} poses, got {T.shape[0]}")
    if T.shape[0] == 0:
        return T
    _check_finite(T, name, _single)
    last = np.abs(T[:, 3, :] - _LAST_ROW).max(axis=1)
    if last.max() > 1e-12:
        i = int(np.argmax(last > 1e-12))
        raise InvalidPoseError(
            f"{_label(name, _single)(i)}: last row of the transformation matrix must be "
            f"[0, 0, 0, 1], got {np.array2string(T[i, 3], precision=4)}"
        )
    T[:, :3, :3] = _check_orthonormal(
        T[:, :3, :3], name, normalize=normalize, atol=atol, single=_single, rounding=rounding
    )
    if warn_units:
        warn_if_millimetres(T[:, :3, 3], name)
    return T


class _CheckOptions(TypedDict, total=False):
    """The keywords :func:`check_transform` passes on to :func:`check_transforms`."""

    normalize: bool
    atol: float
    min_count: int
    warn_units: bool


def check_transform(
    T: ArrayLike, name: str, **kwargs: Unpack[_CheckOptions]
) -> NDArray[np.float64]:
    """Check one rigid transform (4, 4); the keywords are those of :func:`check_transforms`."""
    arr = _real_array(T, name)
    if arr.shape != (4, 4):
        raise InvalidPoseError(f"{name}: expected shape (4, 4), got {arr.shape}")
    checked: NDArray[np.float64] = check_transforms(arr[None], name, _single=True, **kwargs)[0]
    return checked


def warn_if_millimetres(t: NDArray[np.float64], name: str) -> None:
    """Warn when translations (N, 3) look like millimetres passed where metres are expected."""
    if not t.size or np.abs(t).max() <= MM_SUSPECT_M / np.sqrt(3):
        return
    norms = np.linalg.norm(t, axis=-1)
    if norms.max() > MM_SUSPECT_M:
        warnings.warn(
            f"{name}: translations up to {norms.max():.1f} (median {np.median(norms):.1f}) "
            "look like millimetres; handeye works in metres: divide them by 1000",
            HandEyeWarning,
            stacklevel=3,
        )


def check_pose_pairs(
    T_a: NDArray[np.float64],
    T_b: NDArray[np.float64],
    name_a: str,
    name_b: str,
    *,
    min_views: int = 3,
) -> None:
    """Check that two validated stacks pair one to one and hold at least ``min_views`` views."""
    if T_a.shape[0] != T_b.shape[0]:
        raise InvalidPoseError(
            f"{name_a} and {name_b} must pair one to one (view i in both), got "
            f"{T_a.shape[0]} and {T_b.shape[0]} poses"
        )
    if T_a.shape[0] < min_views:
        raise InvalidPoseError(
            f"{name_a}: need at least {min_views} views for hand-eye calibration, got "
            f"{T_a.shape[0]}; capture more robot poses"
        )


def check_refine_inputs(
    T_base_flange: ArrayLike, T_cam_target: ArrayLike, X0: ArrayLike, Y0: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The inputs of a refiner checked and as float64: two stacks of N rigid transforms and the
    start X0, Y0 (4, 4), translations in metres; rotations that are not orthonormal raise
    :class:`~handeye.errors.InvalidPoseError` naming the argument and view, translations that
    look like millimetres warn (:class:`~handeye.errors.HandEyeWarning`)."""
    F = check_transforms(T_base_flange, "T_base_flange")
    C = check_transforms(T_cam_target, "T_cam_target")
    check_pose_pairs(F, C, "T_base_flange", "T_cam_target")
    return F, C, check_transform(X0, "X0"), check_transform(Y0, "Y0")
