"""A tf tree recorded in a bag: chains of transforms looked up and interpolated at any time.

ROS publishes each link of a robot as a transform ``T_parent_child`` on ``/tf`` (sampled, time
stamped) or ``/tf_static`` (constant). :class:`TfTree` holds every link it was given and answers
``T_a_b`` at query times for any two connected frames: the chain from ``a`` up to the frames'
common ancestor and down to ``b`` is composed, each sampled link interpolated at the query time
(slerp of the rotation, linear translation, as :func:`handeye.io.ethz.interpolate_pose_stream`)
and never extrapolated. Frame names are compared without a leading ``/`` (ROS 1's ``/base_link``
is ``base_link``). Times are seconds; translations metres.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import DatasetError, listing
from handeye.geometry.se3 import invert, pose_distance
from handeye.io.pose_stream import interpolate_pose_stream

__all__ = ["TfLink", "TfTree", "frame_name"]


def frame_name(name: str) -> str:
    """A tf frame name as compared here: without ROS 1's leading ``/``."""
    return name.lstrip("/")


@dataclass(frozen=True)
class TfLink:
    """One link of the tree: ``T_parent_child`` constant (``t`` is None) or sampled.

    Attributes
    ----------
    parent, child : str
        Frame names (no leading ``/``).
    t : ndarray, shape (N,) or None
        Sample times, seconds, strictly increasing; None for a static link.
    T : ndarray, shape (N, 4, 4) or (4, 4)
        ``T_parent_child`` per sample (or the constant one), metres.
    """

    parent: str
    child: str
    t: NDArray[np.float64] | None
    T: NDArray[np.float64]

    def at(self, tq: NDArray[np.float64]) -> NDArray[np.float64]:
        """``T_parent_child`` at the query times (M,), shape (M, 4, 4)."""
        if self.t is None:
            return np.broadcast_to(self.T, (len(tq), 4, 4)).copy()
        try:
            return interpolate_pose_stream(self.t, self.T, tq)
        except DatasetError as exc:
            raise DatasetError(f"tf {self.parent} -> {self.child}: {exc}") from None

    @property
    def span(self) -> tuple[float, float]:
        """Times over which the link is known, seconds (infinite for a static link)."""
        if self.t is None:
            return (-np.inf, np.inf)
        return (float(self.t[0]), float(self.t[-1]))


class TfTree:
    """The links of a tf tree, each child with one parent.

    Parameters
    ----------
    samples : iterable of (float, str, str, ndarray (4, 4), bool)
        ``(time_s, parent, child, T_parent_child, static)`` per transform message entry, in any
        order. Repeated samples of a link at one time keep the last one; a static link keeps its
        last value.

    Raises
    ------
    DatasetError
        A frame with two parents (tf forbids it), or a link that is both static and sampled.
    """

    def __init__(self, samples: Iterable[tuple[float, str, str, NDArray[np.float64], bool]]):
        static: dict[tuple[str, str], NDArray[np.float64]] = {}
        sampled: dict[tuple[str, str], dict[float, NDArray[np.float64]]] = {}
        for t, parent, child, T, is_static in samples:
            key = (frame_name(parent), frame_name(child))
            if is_static:
                static[key] = np.asarray(T, dtype=float)
            else:
                sampled.setdefault(key, {})[float(t)] = np.asarray(T, dtype=float)
        self.links: dict[str, TfLink] = {}
        for (parent, child), T in static.items():
            self._add(TfLink(parent, child, None, T), "/tf_static")
        for (parent, child), by_t in sampled.items():
            if (parent, child) in static:
                raise DatasetError(
                    f"tf: {parent} -> {child} is on /tf_static and also sampled on /tf"
                )
            ts = np.array(sorted(by_t))
            self._add(TfLink(parent, child, ts, np.stack([by_t[x] for x in ts])), "/tf")

    def _add(self, link: TfLink, topic: str) -> None:
        old = self.links.get(link.child)
        if old is not None:
            raise DatasetError(
                f"tf: frame {link.child} has two parents, {old.parent} and {link.parent} "
                f"({topic}); a tf tree gives each frame one parent"
            )
        self.links[link.child] = link

    @property
    def frames(self) -> list[str]:
        """Every frame named in the tree, sorted."""
        return sorted({f for k in self.links.values() for f in (k.parent, k.child)})

    def ancestors(self, frame: str) -> list[str]:
        """``frame``, its parent, ..., the root (``frame`` alone when the tree lacks it)."""
        frame = frame_name(frame)
        out = [frame]
        while out[-1] in self.links:
            out.append(self.links[out[-1]].parent)
            if len(out) > len(self.links) + 1:
                raise DatasetError(f"tf: the parents of {frame} form a loop: {' -> '.join(out)}")
        return out

    def chain(self, a: str, b: str) -> tuple[list[TfLink], list[TfLink]]:
        """The links from the common ancestor down to ``a`` and down to ``b``.

        Raises
        ------
        DatasetError
            An unknown frame (the known ones listed) or frames in different trees.
        """
        a, b = frame_name(a), frame_name(b)
        known = self.frames
        for name in (a, b):
            if name not in known:
                shown = listing(known, 30)
                raise DatasetError(f"tf: no frame {name!r}; frames in the bag: {shown or 'none'}")
        up_a, up_b = self.ancestors(a), self.ancestors(b)
        common = next((f for f in up_a if f in up_b), None)
        if common is None:
            raise DatasetError(
                f"tf: {a} and {b} are not connected (roots {up_a[-1]} and {up_b[-1]})"
            )
        down_a = [self.links[f] for f in up_a[: up_a.index(common)]]
        down_b = [self.links[f] for f in up_b[: up_b.index(common)]]
        return down_a[::-1], down_b[::-1]

    def span(self, a: str, b: str) -> tuple[float, float]:
        """Times at which ``T_a_b`` can be looked up without extrapolating, seconds."""
        links = [k for side in self.chain(a, b) for k in side]
        lo = max((k.span[0] for k in links), default=-np.inf)
        hi = min((k.span[1] for k in links), default=np.inf)
        return (lo, hi)

    def lookup(self, a: str, b: str, t: ArrayLike) -> NDArray[np.float64]:
        """``T_a_b`` (pose of frame ``b`` in frame ``a``) at times ``t``.

        Parameters
        ----------
        a, b : str
            Frame names (a leading ``/`` is ignored).
        t : array_like, shape (M,)
            Query times, seconds, inside :meth:`span`.

        Returns
        -------
        ndarray, shape (M, 4, 4)
            Metres.

        Raises
        ------
        DatasetError
            Unknown or unconnected frames, or a time outside a sampled link's span.
        """
        tq = np.atleast_1d(np.asarray(t, dtype=float))
        to_a, to_b = self.chain(a, b)
        return invert(_compose(to_a, tq)) @ _compose(to_b, tq)

    def sampled(self, a: str, b: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``T_a_b`` (M, 4, 4) at every stamp of the chain's sampled links inside :meth:`span`,
        and those stamps (M,), seconds: the chain as a pose stream.

        Raises
        ------
        DatasetError
            A chain without a sampled link (the frames never move relative to each other).
        """
        links = [k for side in self.chain(a, b) for k in side if k.t is not None]
        if not links:
            raise DatasetError(f"tf: {a} -> {b} is static (no sampled link): it never moves")
        lo, hi = self.span(a, b)
        t = np.unique(np.concatenate([k.t for k in links if k.t is not None]))
        t = t[(t >= lo) & (t <= hi)]
        return t, self.lookup(a, b, t)

    def speeds(
        self, a: str, b: str, t: ArrayLike, half_window_s: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Angular (rad/s) and linear (m/s) speed of frame ``b`` in frame ``a`` about each
        query time: the larger of the mean speeds over ``[t - half_window_s, t]`` and over
        ``[t, t + half_window_s]`` (each clipped to :meth:`span`).

        Mean speed over a half window = rotation angle (distance of b's origin) between its
        ends over its length; so for a pose stamped ``t`` whose true time is anywhere in the
        window, the pose moved by at most speed times ``half_window_s`` (for motion that does not
        turn back within the half window).
        """
        tq = np.atleast_1d(np.asarray(t, dtype=float))
        lo, hi = self.span(a, b)
        T_mid = self.lookup(a, b, tq)
        w = np.zeros(len(tq))
        v = np.zeros(len(tq))
        for sign in (-1.0, 1.0):
            te = np.clip(tq + sign * half_window_s, lo, hi)
            ang, dist = pose_distance(T_mid, self.lookup(a, b, te))
            dt = np.abs(te - tq)
            ok = dt > 0
            w[ok] = np.maximum(w[ok], ang[ok] / dt[ok])
            v[ok] = np.maximum(v[ok], dist[ok] / dt[ok])
        return w, v


def _compose(links: Sequence[TfLink], tq: NDArray[np.float64]) -> NDArray[np.float64]:
    """Product of the links' transforms (from the ancestor down), at each query time."""
    T = np.broadcast_to(np.eye(4), (len(tq), 4, 4)).copy()
    for link in links:
        T = T @ link.at(tq)
    return T
