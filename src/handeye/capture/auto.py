"""The unattended capture: follow the session's own suggestions with a robot it may command
(``handeye capture --simulate --auto``): capture where the robot stands, move to the best
suggestion, wait until the frame is usable (still, sharp, in view), capture, ... until the
number of views is reached (or, with ``stop_at_goal``, the predicted bounds meet the goal),
then calibrate.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from handeye.capture.session import CaptureRefused, CaptureSession
from handeye.errors import HandEyeError

__all__ = ["AutoRun", "run_auto"]


@dataclass(frozen=True)
class AutoRun:
    """What :func:`run_auto` did: the views captured, the suggestions given up (unusable
    there, with the reason), and the calibration summary (:meth:`CaptureSession.calibrate`)."""

    captured: list[str]
    given_up: list[tuple[int, str]]
    calibration: dict


def run_auto(
    session: CaptureSession,
    views: int,
    *,
    timeout_s: float = 10.0,
    stop_at_goal: bool = False,
    say: Callable[[str], None] = lambda _text: None,
    progress: Callable[[str, int, int], None] | None = None,
) -> AutoRun:
    """Capture up to ``views`` views in all by following the suggestions, then calibrate.

    Parameters
    ----------
    session : CaptureSession
        With a ``mover`` (the robot goes where the suggestions say).
    views : int
        Views the data set should hold at the end (at least 3).
    timeout_s : float
        Seconds to wait for a usable frame at a suggestion before trying the next one.
    stop_at_goal : bool
        End as soon as the predicted bounds meet the session's goal.
    say : callable
        Receives one line per view (what the command prints).
    progress : callable, optional
        The calibration's progress (``progress(step, i, n)``).

    Raises
    ------
    HandEyeError
        No mover, fewer than 3 views asked, or no suggestion gives a usable frame.
    """
    if session.mover is None:
        raise HandEyeError("--auto: the robot source cannot be commanded (use --simulate)")
    if views < 3:
        raise HandEyeError(f"--views: need at least 3 views, got {views}")
    captured: list[str] = []
    given_up: list[tuple[int, str]] = []
    if not len(session.store):
        captured.append(_first(session, timeout_s))
        say(_line(session))
    while len(session.store) < views:
        if stop_at_goal and session.guidance is not None and session.guidance.met:
            break
        captured.append(_next(session, timeout_s, given_up, say))
        say(_line(session))
    return AutoRun(captured, given_up, session.calibrate(progress=progress))


def _first(session: CaptureSession, timeout_s: float) -> str:
    live = session.wait_usable(timeout_s)
    if not live.check.usable:
        raise HandEyeError(
            "--auto: the first view is not usable: " + "; ".join(live.check.reasons)
        )
    return session.capture()


def _next(session: CaptureSession, timeout_s: float, given_up: list, say) -> str:
    """Move to the first suggestion that gives a usable frame and capture it."""
    g = session.guidance
    assert g is not None
    reasons = []
    for i in range(len(g.q)):
        session.move_to_suggestion(i)
        live = session.wait_usable(timeout_s)
        try:
            if live.check.usable:
                return session.capture()
            reasons.append("; ".join(live.check.reasons))
        except CaptureRefused as exc:
            reasons.append(str(exc))
        given_up.append((len(session.store), reasons[-1]))
        say(f"  suggestion {i + 1} not usable: {reasons[-1]}")
    raise HandEyeError(f"--auto: no suggestion gave a usable frame ({reasons[-1]})")


def _line(session: CaptureSession) -> str:
    """One line per view: its name and the predicted bounds after it."""
    g = session.guidance
    n = len(session.store)
    if g is None or not g.determined:
        return f"view {n}: {session.store.names[-1]}; X not determined yet (3 views needed)"
    r = " / ".join(f"{v:.4f}" for v in g.sigma_rot_deg)
    t = " / ".join(f"{v:.3f}" for v in g.sigma_trans_mm)
    return (
        f"view {n}: {session.store.names[-1]}; predicted std of X: rotation {r} deg, "
        f"translation {t} mm; 95 % bounds {g.rot_deg_95:.4f} deg, {g.trans_mm_95:.3f} mm"
        + (" (goal met)" if g.met else "")
    )
