"""Closed-form solvers of AX = XB and AX = YB, the motions they use and their diagnostics.

The letters A, B, X, Y live only here; each solver module's docstring maps them to frames.
"""

from handeye.solvers.batch import BatchSolution, solve_batch
from handeye.solvers.diagnostics import MotionDiagnostics, diagnose_motions, require_solvable
from handeye.solvers.motions import Motions, motions_from_poses, pair_indices
from handeye.solvers.registry import (
    AXXB_METHODS,
    AXYB_METHODS,
    CLOSED_FORMS,
    SOLVERS,
    SolverInfo,
    UnknownMethodError,
    get_solver,
)

__all__ = [
    "AXXB_METHODS",
    "AXYB_METHODS",
    "BatchSolution",
    "CLOSED_FORMS",
    "SOLVERS",
    "MotionDiagnostics",
    "Motions",
    "SolverInfo",
    "UnknownMethodError",
    "diagnose_motions",
    "get_solver",
    "motions_from_poses",
    "pair_indices",
    "require_solvable",
    "solve_batch",
]
