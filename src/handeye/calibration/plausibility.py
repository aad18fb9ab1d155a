"""Whether a calibration can be its setup's, and which inversion of the inputs would make it so.

The flange-mounted frame (eye-in-hand X = ``T_flange_cam``, eye-to-hand Y = ``T_flange_target``)
rides on a bracket or tool bolted to the flange, so it lies within a mount distance of it
(default :data:`MAX_MOUNT_M`); eye-to-hand, the camera also lies within the robot's reach plus
the mount plus the viewing distance of the base. A wrong convention (an inverted pose table, the
other setup) violates this while the closing spread stays small, so a failed check is tried
against the inverted conventions (:func:`inversion_fits`), and the one that fits is named.
Used by :func:`handeye.calibrate` (a warning) and by the pipeline (an error, with the user's
mount distance).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from handeye.errors import HandEyeError
from handeye.geometry.se3 import invert
from handeye.setup import Setup

__all__ = ["ALTERNATIVES", "MAX_MOUNT_M", "Fit", "implausible", "inversion_fits"]

#: Largest distance (m) of a flange-mounted frame from the flange: the camera (eye-in-hand) or
#: the board (eye-to-hand) rides on a bracket or tool bolted to the flange, whose length is a
#: fraction of the arm's reach (tools of arms up to ~1.5 m reach are a few decimetres long);
#: 0.5 m leaves margin. A wrong convention (an inverted pose table) puts the mounted frame at the
#: distance of the static frame from the base instead, typically 0.5-1.5 m (the tests check both
#: on simulated captures with the true mount drawn within 0.3 m).
MAX_MOUNT_M = 0.5


def implausible(
    F: NDArray[np.float64],
    C: NDArray[np.float64],
    setup: Setup,
    X: NDArray[np.float64],
    Y: NDArray[np.float64],
    max_mount_m: float,
) -> str | None:
    """Why X, Y (metres) cannot be this setup's transforms for the poses F = ``T_base_flange``
    and C = ``T_cam_target`` (N, 4, 4), or None.

    The flange-mounted frame (eye-in-hand X = T_flange_cam, eye-to-hand Y = T_flange_target) is
    within ``max_mount_m`` of the flange. Eye-to-hand, the camera sees the board on the flange,
    so by the triangle inequality |t_base_cam| <= max |t_base_flange| + max_mount_m +
    max |t_cam_target| (the robot's reach as the data show it, plus the mount and the viewing
    distance).
    """
    mounted, what = (X, "camera") if setup is Setup.EYE_IN_HAND else (Y, "board")
    d = float(np.linalg.norm(mounted[:3, 3]))
    if d > max_mount_m:
        return (
            f"the {what} would be {d:.3g} m from the flange, more than the {max_mount_m:g} m a "
            "mount allows"
        )
    if setup is Setup.EYE_TO_HAND:
        reach = float(np.max(np.linalg.norm(F[:, :3, 3], axis=1)))
        view = float(np.max(np.linalg.norm(C[:, :3, 3], axis=1)))
        dc = float(np.linalg.norm(X[:3, 3]))
        if dc > reach + max_mount_m + view:
            return (
                f"the camera would be {dc:.3g} m from the base, farther than the robot's reach "
                f"({reach:.3g} m) plus the mount ({max_mount_m:g} m) plus the viewing distance "
                f"({view:.3g} m) allow"
            )
    return None


#: The alternatives tried when X is implausible: (description, invert robot poses, invert
#: camera poses, use the other setup).
ALTERNATIVES = (
    ("both pose tables look inverted", True, True, False),
    ("the robot pose table looks inverted", True, False, False),
    ("the camera pose table looks inverted", False, True, False),
    ("the setup looks wrong", False, False, True),
)

#: ``solve(T_base_flange, T_cam_target, setup) -> (X, Y, closing spread mm)``, metres.
Solve = Callable[
    [NDArray[np.float64], NDArray[np.float64], Setup],
    tuple[NDArray[np.float64], NDArray[np.float64], float],
]


@dataclass(frozen=True)
class Fit:
    """An alternative reading of the inputs under which the calibration is plausible.

    Attributes
    ----------
    text : str
        What looks wrong, e.g. "both pose tables look inverted".
    invert_robot, invert_camera : bool
        Which inputs the alternative inverts.
    setup : Setup
        The setup it calibrates.
    X, Y : ndarray, shape (4, 4)
        Its transforms, metres.
    spread_mm : float
        Its closing spread, millimetres.
    """

    text: str
    invert_robot: bool
    invert_camera: bool
    setup: Setup
    X: NDArray[np.float64]
    Y: NDArray[np.float64]
    spread_mm: float

    @property
    def mount_m(self) -> float:
        """Distance of the flange-mounted frame from the flange under this fit, metres."""
        mounted = self.X if self.setup is Setup.EYE_IN_HAND else self.Y
        return float(np.linalg.norm(mounted[:3, 3]))


def inversion_fits(
    F: NDArray[np.float64], C: NDArray[np.float64], setup: Setup, max_mount_m: float, solve: Solve
) -> list[Fit]:
    """The alternatives of :data:`ALTERNATIVES` under which ``solve`` gives a plausible
    calibration, lowest closing spread first (F, C as in :func:`implausible`).

    Some alternatives are the same model read another way (eye-in-hand poses equal eye-to-hand
    ones with the camera table inverted), which the data cannot tell apart: all are returned.
    """
    fits = []
    for text, inv_f, inv_c, swap in ALTERNATIVES:
        F2, C2 = (invert(F) if inv_f else F), (invert(C) if inv_c else C)
        setup2 = setup.other if swap else setup
        try:
            X, Y, spread = solve(F2, C2, setup2)
        except HandEyeError:
            continue
        if implausible(F2, C2, setup2, X, Y, max_mount_m) is None:
            if swap:
                text = f"{text}: these poses fit {setup2}"
            fits.append(Fit(text, inv_f, inv_c, setup2, X, Y, spread))
    return sorted(fits, key=lambda f: f.spread_mm)
