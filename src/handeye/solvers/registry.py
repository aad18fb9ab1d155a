"""The closed-form solvers by name.

Two kinds: ``"AX=XB"`` solvers take a :class:`~handeye.solvers.motions.Motions` and return X;
``"AX=YB"`` solvers take absolute per-view poses (P, Q) of ``P_i U = V Q_i`` and return (U, V).
OpenCV's integer constants map onto the same names (``cv2.CALIB_HAND_EYE_TSAI`` = 0 ...
``DANIILIDIS`` = 4; ``cv2.CALIB_ROBOT_WORLD_HAND_EYE_SHAH`` = 0, ``LI`` = 1).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from handeye.errors import HandEyeError
from handeye.solvers.andreff import ANDREFF_MOMENTS, solve_andreff, solve_andreff_moments
from handeye.solvers.daniilidis import (
    DANIILIDIS_MOMENTS,
    solve_daniilidis,
    solve_daniilidis_moments,
)
from handeye.solvers.horaud import HORAUD_MOMENTS, solve_horaud, solve_horaud_moments
from handeye.solvers.motions import Motions
from handeye.solvers.park import PARK_MOMENTS, solve_park, solve_park_moments
from handeye.solvers.robot_world import solve_li, solve_shah
from handeye.solvers.stacked import MomentFunction, Moments
from handeye.solvers.tsai import TSAI_MOMENTS, solve_tsai, solve_tsai_moments

#: An ``"AX=XB"`` solver: X (4, 4) from the motions.
MotionSolver = Callable[[Motions], NDArray[np.float64]]
#: An ``"AX=YB"`` solver: (U, V), each (4, 4), from the per-view poses (P, Q).
PoseSolver = Callable[
    [NDArray[np.float64], NDArray[np.float64]], tuple[NDArray[np.float64], NDArray[np.float64]]
]


class UnknownMethodError(HandEyeError, ValueError):
    """A solver name or OpenCV constant that the registry does not know."""


@dataclass(frozen=True)
class SolverInfo:
    """A registered closed form: its name, kind, function, reference and OpenCV constant."""

    name: str
    kind: str
    func: MotionSolver | PoseSolver
    reference: str
    opencv_constant: int


SOLVERS: dict[str, SolverInfo] = {
    s.name: s
    for s in [
        SolverInfo("tsai", "AX=XB", solve_tsai, "Tsai & Lenz 1989", 0),
        SolverInfo("park", "AX=XB", solve_park, "Park & Martin 1994", 1),
        SolverInfo("horaud", "AX=XB", solve_horaud, "Horaud & Dornaika 1995", 2),
        SolverInfo("andreff", "AX=XB", solve_andreff, "Andreff, Horaud & Espiau 1999", 3),
        SolverInfo("daniilidis", "AX=XB", solve_daniilidis, "Daniilidis 1999", 4),
        SolverInfo("shah", "AX=YB", solve_shah, "Shah 2013", 0),
        SolverInfo("li", "AX=YB", solve_li, "Li, Wang & Wu 2010", 1),
    ]
}


@dataclass(frozen=True)
class MomentForm:
    """An AX = XB closed form as it runs: the moments it reads, its solve from them (X (H, 4, 4)
    from the moments of H motion sets), and whether those moments use the sign-consistent
    quaternions."""

    moments: Mapping[str, MomentFunction]
    solve: Callable[[Moments], NDArray[np.float64]]
    signs: bool


#: Every AX = XB closed form from its moments (its stacked and single solves run the same).
MOMENT_FORMS: dict[str, MomentForm] = {
    "tsai": MomentForm(TSAI_MOMENTS, solve_tsai_moments, True),
    "park": MomentForm(PARK_MOMENTS, solve_park_moments, False),
    "horaud": MomentForm(HORAUD_MOMENTS, solve_horaud_moments, True),
    "andreff": MomentForm(ANDREFF_MOMENTS, solve_andreff_moments, False),
    "daniilidis": MomentForm(DANIILIDIS_MOMENTS, solve_daniilidis_moments, True),
}

AXXB_METHODS = tuple(n for n, s in SOLVERS.items() if s.kind == "AX=XB")
AXYB_METHODS = tuple(n for n, s in SOLVERS.items() if s.kind == "AX=YB")
#: Every closed form, AX = XB first: the methods :func:`handeye.calibrate_all` runs by default.
CLOSED_FORMS = AXXB_METHODS + AXYB_METHODS


def get_solver(method: str | int, kind: str | None = None) -> SolverInfo:
    """The solver registered under ``method`` (a name, case-insensitive, or an OpenCV constant
    of the given ``kind``). Raises :class:`UnknownMethodError` listing the known names."""
    names = (
        AXXB_METHODS if kind == "AX=XB" else AXYB_METHODS if kind == "AX=YB" else tuple(SOLVERS)
    )
    if isinstance(method, bool):
        method = int(method)
    if isinstance(method, int) or (hasattr(method, "__index__") and not isinstance(method, str)):
        code = int(method)
        for n in names:
            if SOLVERS[n].opencv_constant == code:
                return SOLVERS[n]
        raise UnknownMethodError(
            f"method: no {kind or 'solver'} with OpenCV constant {code}; known: "
            + ", ".join(f"{n}={SOLVERS[n].opencv_constant}" for n in names)
        )
    key = str(method).lower().replace("_", "-")
    if key not in names:
        raise UnknownMethodError(f"method: unknown {method!r}; choose one of {', '.join(names)}")
    return SOLVERS[key]
