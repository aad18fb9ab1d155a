"""The offset between a robot's clock and a camera's, from their pose streams.

The camera sample stamped ``t`` shows the scene at robot time ``t + offset_s``. Two steps:

1. **Coarse, by the rotation rates.** A hand-eye setup's camera and robot motions are conjugate
   rotations (``A_k X = X B_k``), so between any two times the flange and the board (seen from
   the camera) turn by the same angle, whatever X is. The angular speed of each stream, over the
   same baseline, is a function of time alone, and the offset is the shift that maximises the
   correlation of the two speed signals (Furrer et al., "Evaluation of combined time-offset
   estimation and hand-eye calibration on robotic datasets", FSR 2017), found on a grid of
   :data:`GRID_S` and refined by a parabola through the peak.
2. **Refined, by the hand-eye residual.** Around the coarse value, the offset that minimises the
   closing residual of the views: for an offset, the robot is interpolated at the camera
   stamps plus it, X is solved in closed form (Daniilidis) on a subsample of views, and the
   residuals ``log(Y^-1 F_i X C_i)`` of every view (rotation and translation each divided by
   its RMS at the coarse offset) are summed.

Uncertainty: a delete-one-block jackknife: the record is cut into :data:`N_BLOCKS` blocks of
time, the refinement repeated without each block, and ``sigma = sqrt((K - 1) / K * sum
(d_k - mean)^2)``; blocks keep the samples' correlation in time, which a per-view formula would
ignore.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from handeye.errors import DatasetError
from handeye.geometry.averaging import mean_transform
from handeye.geometry.se3 import invert, log_se3, pose_distance
from handeye.io.pose_stream import interpolate_pose_stream
from handeye.setup import Setup

__all__ = ["GRID_S", "N_BLOCKS", "TimeOffset", "correlate_offset", "estimate_time_offset"]

#: Step of the coarse search, seconds.
GRID_S = 1e-3
#: Blocks of the jackknife.
N_BLOCKS = 6
#: Views the refinement solves X on (evenly spaced in time).
N_SOLVE = 40


@dataclass(frozen=True)
class TimeOffset:
    """An estimated clock offset: camera stamp ``t`` is robot time ``t + offset_s``.

    Attributes
    ----------
    offset_s, sigma_s : float
        The refined offset and its standard error (jackknife), seconds.
    coarse_s : float
        The rotation-rate correlation's offset, seconds.
    correlation : float
        The peak correlation of the two speed signals (1 = identical shapes).
    n_samples : int
        Camera samples used.
    """

    offset_s: float
    sigma_s: float
    coarse_s: float
    correlation: float
    n_samples: int

    def describe(self) -> str:
        """One line for notes and reports."""
        return (
            f"time offset {1e3 * self.offset_s:.1f} +- {1e3 * self.sigma_s:.1f} ms (camera "
            f"stamp + offset = robot time; rotation-rate correlation {1e3 * self.coarse_s:.1f} "
            f"ms, peak {self.correlation:.3f}, refined by the hand-eye residual over "
            f"{self.n_samples} samples)"
        )


def _speed(
    t: NDArray[np.float64], T: NDArray[np.float64], baseline_s: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Angular speed (rad/s) between samples about ``baseline_s`` apart, at their mid-times."""
    period = float(np.median(np.diff(t)))
    k = max(1, round(baseline_s / period))
    ang, _ = pose_distance(T[:-k], T[k:])
    return 0.5 * (t[:-k] + t[k:]), ang / (t[k:] - t[:-k])


def correlate_offset(
    t_robot: NDArray[np.float64],
    T_robot: NDArray[np.float64],
    t_cam: NDArray[np.float64],
    T_cam: NDArray[np.float64],
    max_offset_s: float,
) -> tuple[float, float]:
    """The offset maximising the correlation of the streams' angular speeds, and the peak.

    Parameters
    ----------
    t_robot, T_robot : ndarray, shapes (N,), (N, 4, 4)
        Robot stream: times (s) and flange poses in the base.
    t_cam, T_cam : ndarray, shapes (M,), (M, 4, 4)
        Camera stream: times (s) and board poses in the camera (or their inverses: only
        rotation angles between samples are used).
    max_offset_s : float
        Offsets searched: ``[-max_offset_s, max_offset_s]``.

    Returns
    -------
    offset_s : float
        Camera stamp ``t`` is robot time ``t + offset_s``.
    peak : float
        Pearson correlation at the best grid offset.
    """
    # The camera's own period as the common baseline: its speed noise is the larger one.
    baseline = 3.0 * float(np.median(np.diff(t_cam)))
    tc, wc = _speed(t_cam, T_cam, baseline)
    tr, wr = _speed(t_robot, T_robot, baseline)
    lags = np.arange(-max_offset_s, max_offset_s + 0.5 * GRID_S, GRID_S)
    tq = tc[None, :] + lags[:, None]  # (lags, samples): robot times of the camera samples
    ok = (tq >= tr[0]) & (tq <= tr[-1])
    n = ok.sum(axis=1)
    a = np.where(ok, wc[None, :], 0.0)
    b = np.where(ok, np.interp(tq, tr, wr), 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        ma, mb = a.sum(axis=1) / n, b.sum(axis=1) / n
        cov = (a * b).sum(axis=1) / n - ma * mb
        va = (a * a).sum(axis=1) / n - ma**2
        vb = (b * b).sum(axis=1) / n - mb**2
        score = cov / np.sqrt(va * vb)
    score = np.where((n >= 10) & (va > 0) & (vb > 0) & np.isfinite(score), score, -np.inf)
    j = int(np.argmax(score))
    if not np.isfinite(score[j]):
        raise DatasetError(
            "time offset: the streams do not overlap by 10 samples at any offset within "
            f"+-{max_offset_s} s, or neither moves"
        )
    shift = 0.0
    if 0 < j < len(lags) - 1 and np.all(np.isfinite(score[j - 1 : j + 2])):
        y0, y1, y2 = score[j - 1 : j + 2]
        den = y0 - 2 * y1 + y2
        shift = 0.5 * (y0 - y2) / den if den < 0 else 0.0
    return float(lags[j] + shift * GRID_S), float(score[j])


class _Residual:
    """The hand-eye closing cost of a time offset, for one set of camera samples."""

    def __init__(self, t_robot, T_robot, t_cam, T_cam_target, setup: Setup):
        self.t_robot, self.T_robot = t_robot, T_robot
        self.t_cam, self.C = t_cam, T_cam_target
        self.setup = setup
        self.solve_idx = np.unique(np.linspace(0, len(t_cam) - 1, N_SOLVE).round().astype(int))
        self.scale = np.ones(2)

    def residuals(self, offset_s: float, rows: NDArray[np.int64]) -> NDArray[np.float64]:
        """Per-view closing residuals (K, 6): rotation (rad) and translation (m)."""
        from handeye.solvers.daniilidis import solve_daniilidis
        from handeye.solvers.motions import motions_from_poses

        F = interpolate_pose_stream(self.t_robot, self.T_robot, self.t_cam[rows] + offset_s)
        C = self.C[rows]
        s = np.isin(rows, self.solve_idx)
        X = solve_daniilidis(motions_from_poses(F[s], C[s], self.setup))
        H = self.setup.hand_poses(F)
        Y_i = H @ X @ C  # the constant transform seen from each view
        Y = mean_transform(Y_i)
        return log_se3(invert(Y) @ Y_i)

    def cost(self, offset_s: float, rows: NDArray[np.int64]) -> float:
        r = self.residuals(offset_s, rows)
        return float(
            np.sum(r[:, :3] ** 2) / self.scale[0] ** 2 + np.sum(r[:, 3:] ** 2) / self.scale[1] ** 2
        )


def _refine(res: _Residual, start: float, half_width: float, rows: NDArray[np.int64]) -> float:
    from scipy.optimize import minimize_scalar

    out = minimize_scalar(
        lambda d: res.cost(d, rows),
        bounds=(start - half_width, start + half_width),
        method="bounded",
        options={"xatol": 1e-5},
    )
    return float(out.x)


def estimate_time_offset(
    t_robot: NDArray[np.float64],
    T_base_flange: NDArray[np.float64],
    t_cam: NDArray[np.float64],
    T_cam_target: NDArray[np.float64],
    setup: Setup | str = Setup.EYE_IN_HAND,
    max_offset_s: float = 0.5,
    progress: Callable[[int, int], None] | None = None,
) -> TimeOffset:
    """Estimate the robot-camera clock offset and its uncertainty (see the module docstring).

    Parameters
    ----------
    t_robot : ndarray, shape (N,)
        Robot sample times, seconds, strictly increasing.
    T_base_flange : ndarray, shape (N, 4, 4)
        Flange pose in the base per robot sample, metres.
    t_cam : ndarray, shape (M,)
        Camera sample times, seconds, strictly increasing.
    T_cam_target : ndarray, shape (M, 4, 4)
        Board pose in the camera per camera sample, metres.
    setup : Setup or {"eye_in_hand", "eye_to_hand"}
    max_offset_s : float
        Largest offset searched, seconds.
    progress : callable, optional
        ``progress(i, n)`` over the n steps: the coarse search, the refinement, and each of
        the :data:`N_BLOCKS` jackknife refinements.

    Returns
    -------
    TimeOffset

    Raises
    ------
    DatasetError
        Streams too short, not overlapping, or without motion.
    """
    setup = Setup.parse(setup)
    t_robot, t_cam = np.asarray(t_robot, float), np.asarray(t_cam, float)
    if len(t_robot) < 10 or len(t_cam) < 10:
        raise DatasetError(
            f"time offset: need 10 or more samples per stream, got {len(t_robot)} robot and "
            f"{len(t_cam)} camera samples"
        )
    if not (np.isfinite(max_offset_s) and max_offset_s > 0):
        raise DatasetError(f"max_offset_s: expected seconds > 0, got {max_offset_s!r}")
    steps = N_BLOCKS + 2
    tick = progress if progress is not None else (lambda i, n: None)
    tick(0, steps)
    coarse, peak = correlate_offset(t_robot, T_base_flange, t_cam, T_cam_target, max_offset_s)
    # Camera samples whose robot time stays inside the robot stream over the whole search.
    half = 2.0 * float(np.median(np.diff(t_cam)))
    rows = np.flatnonzero(
        (t_cam + coarse - half >= t_robot[0]) & (t_cam + coarse + half <= t_robot[-1])
    )
    if len(rows) < 10:
        raise DatasetError(
            f"time offset: only {len(rows)} camera samples overlap the robot stream at "
            f"{coarse:.4f} s"
        )
    res = _Residual(t_robot, T_base_flange, t_cam, T_cam_target, setup)
    r0 = res.residuals(coarse, rows)
    res.scale = np.sqrt([np.mean(r0[:, :3] ** 2), np.mean(r0[:, 3:] ** 2)]) + 1e-15
    tick(1, steps)
    best = _refine(res, coarse, half, rows)
    jack_list = []
    for k, b in enumerate(np.array_split(rows, N_BLOCKS)):
        tick(2 + k, steps)
        if len(b):
            jack_list.append(_refine(res, best, half, np.setdiff1d(rows, b)))
    tick(steps, steps)
    jack = np.array(jack_list)
    k = len(jack)
    sigma = float(np.sqrt((k - 1) / k * np.sum((jack - jack.mean()) ** 2)))
    return TimeOffset(best, sigma, coarse, peak, len(rows))
