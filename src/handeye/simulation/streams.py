"""Continuous robot motion sampled in time: what a bag or a pose-stream recording holds.

:func:`stop_and_go` moves the flange through a list of poses, still for ``dwell_s`` at each
and moving between them by a minimum-jerk profile (``s = 10 u^3 - 15 u^4 + 6 u^5`` of the
decoupled interpolation: slerp and linear). :func:`wobble` is a smooth, ever-moving motion
(sums of sinusoids of the rotation vector and the position about a centre pose) for the
clock-offset estimator, which needs motion. Both are exact functions of time: ``pose_at(t)``
gives the true pose at any time, so a test knows the truth between samples. Seconds, metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from handeye.errors import InvalidArgumentError
from handeye.geometry.se3 import interpolate, make_transform
from handeye.geometry.so3 import matrix_from_rotvec

__all__ = ["StopAndGo", "Wobble", "stop_and_go", "wobble"]


@dataclass(frozen=True)
class StopAndGo:
    """Still at ``stops[i]`` during ``[i * (dwell + move), i * (dwell + move) + dwell]``, then
    moving to ``stops[i + 1]`` for ``move_s``."""

    stops: NDArray[np.float64]
    dwell_s: float
    move_s: float

    @property
    def duration_s(self) -> float:
        """Time from the first stop's start to the last stop's end, seconds."""
        n = len(self.stops)
        return n * self.dwell_s + (n - 1) * self.move_s

    def pose_at(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """The flange pose (M, 4, 4) at times ``t`` (M,), clipped to ``[0, duration_s]``."""
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self.duration_s)
        cycle = self.dwell_s + self.move_s
        i = np.minimum((t // cycle).astype(int), len(self.stops) - 1)
        u = np.clip((t - i * cycle - self.dwell_s) / self.move_s, 0.0, 1.0)
        s = u**3 * (10 - 15 * u + 6 * u**2)
        j = np.minimum(i + 1, len(self.stops) - 1)
        return interpolate(self.stops[i], self.stops[j], s)

    def is_still(self, t: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Whether the robot is at a stop at times ``t``."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        cycle = self.dwell_s + self.move_s
        return (t % cycle <= self.dwell_s) | (t >= self.duration_s - self.dwell_s)


def stop_and_go(
    stops: NDArray[np.float64], dwell_s: float = 1.0, move_s: float = 1.5
) -> StopAndGo:
    """A stop-and-go motion through ``stops`` (N, 4, 4), ``dwell_s`` still at each, ``move_s``
    between neighbours (seconds, both > 0)."""
    if not (dwell_s > 0 and move_s > 0):
        raise InvalidArgumentError(f"dwell_s, move_s: expected > 0, got {dwell_s}, {move_s}")
    stops = np.asarray(stops, dtype=float)
    if stops.ndim != 3 or stops.shape[1:] != (4, 4) or len(stops) < 1:
        raise InvalidArgumentError(f"stops: expected shape (N, 4, 4), got {stops.shape}")
    return StopAndGo(stops, float(dwell_s), float(move_s))


@dataclass(frozen=True)
class Wobble:
    """``centre @ T(t)`` with rotation vector and position sums of three sinusoids each."""

    centre: NDArray[np.float64]
    amp: NDArray[np.float64]  # (2, 3, 3): [rot/trans, axis, component], rad and m
    freq: NDArray[np.float64]  # (2, 3, 3), Hz
    phase: NDArray[np.float64]  # (2, 3, 3), rad

    def pose_at(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """The pose (M, 4, 4) at times ``t`` (M,)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        arg = 2 * np.pi * self.freq[None] * t[:, None, None, None] + self.phase[None]
        v = np.sum(self.amp[None] * np.sin(arg), axis=-1)  # (M, 2, 3)
        return self.centre @ make_transform(matrix_from_rotvec(v[:, 0]), v[:, 1])


def wobble(
    centre: NDArray[np.float64],
    rng: np.random.Generator,
    rot_rad: float = 0.3,
    trans_m: float = 0.08,
    max_hz: float = 0.4,
) -> Wobble:
    """A random smooth motion about ``centre`` (4, 4): per axis, three sinusoids of total
    amplitude about ``rot_rad`` (rotation vector) and ``trans_m``, frequencies up to ``max_hz``."""
    amp = rng.uniform(0.2, 1.0, (2, 3, 3))
    amp /= amp.sum(axis=-1, keepdims=True)
    amp *= np.array([rot_rad, trans_m])[:, None, None]
    freq = rng.uniform(0.1, max_hz, (2, 3, 3))
    phase = rng.uniform(0, 2 * np.pi, (2, 3, 3))
    return Wobble(np.asarray(centre, dtype=float), amp, freq, phase)
