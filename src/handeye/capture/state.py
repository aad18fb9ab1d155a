"""What the capture page shows, as plain JSON-ready values: the live frame and its check, the
robot's pose, the views, the prediction after each view, the suggestions, a small 3-D scene and
the calibration. Non-finite numbers become None (JSON has no inf).

Units: millimetres and degrees as the keys say; the scene's points in the robot base, mm.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from handeye.setup import Setup

#: A :class:`handeye.capture.session.CaptureSession` (not imported: the session imports this).
CaptureSession = Any

__all__ = ["plain", "pose_mm_deg", "session_state"]


def plain(value: Any) -> Any:
    """Numpy values to plain Python, non-finite floats to None, recursively."""
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, np.generic):
        return plain(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def pose_mm_deg(T: np.ndarray) -> dict[str, list[float]]:
    """A pose (4, 4, metres) as ``xyz_mm`` and ``rpy_deg`` (extrinsic x-y-z, as result.json)."""
    from handeye.io.result_file import rpy_from_matrix

    return {
        "xyz_mm": [round(1e3 * float(v), 2) for v in T[:3, 3]],
        "rpy_deg": [round(float(v), 3) for v in np.degrees(rpy_from_matrix(T[:3, :3]))],
    }


def _live(s: CaptureSession) -> dict[str, Any] | None:
    live = s.latest()
    if live is None:
        return None
    q = live.pose.q
    return {
        **live.check.to_dict(),
        "pose": pose_mm_deg(live.pose.T_base_flange),
        "q_deg": None if q is None else [round(float(v), 3) for v in np.degrees(q)],
        "added": live.added,
        "duplicate_of": s.duplicate_of(live.pose),
    }


def _guidance(s: CaptureSession) -> dict[str, Any] | None:
    g = s.guidance
    if g is None:
        return None
    suggestions = [
        {
            "q_deg": [round(float(v), 3) for v in np.degrees(g.q[i])],
            "flange": pose_mm_deg(g.T_base_flange[i]),
            "after_rot_deg_95": float(g.after_rot_deg_95[i]),
            "after_trans_mm_95": float(g.after_trans_mm_95[i]),
        }
        for i in range(len(g.q))
    ]
    return {
        "n_views": g.n_views,
        "determined": g.determined,
        "sigma_rot_deg": g.sigma_rot_deg.tolist(),
        "sigma_trans_mm": g.sigma_trans_mm.tolist(),
        "rot_deg_95": g.rot_deg_95,
        "trans_mm_95": g.trans_mm_95,
        "met": g.met,
        "note": g.note,
        "suggestions": suggestions,
    }


def _scene(s: CaptureSession) -> dict[str, Any] | None:
    """Base-frame points (mm): the board's outline, and the camera (eye-in-hand) or the board
    (eye-to-hand) at each view, now and at each suggestion, with its viewing direction."""
    from handeye.planning.optimal import board_model

    g = s.guidance
    if g is None:
        return None
    board = board_model(s.target)
    eih = s.store.setup == Setup.EYE_IN_HAND

    def mover(F: np.ndarray) -> np.ndarray:
        return F @ g.X if eih else F @ g.Y

    def item(T: np.ndarray) -> dict[str, list[float]]:
        return {"p": (1e3 * T[:3, 3]).round(1).tolist(), "z": T[:3, 2].round(4).tolist()}

    fixed = g.Y if eih else g.X
    outline = (fixed[:3, :3] @ board.outline.T).T + fixed[:3, 3] if eih else None
    live = s.latest()
    return {
        "setup": str(s.store.setup),
        "board": None if outline is None else (1e3 * outline).round(1).tolist(),
        "fixed": item(fixed),
        "views": [item(mover(F)) for F in s.store.T_base_flange],
        "now": None if live is None else item(mover(live.pose.T_base_flange)),
        "suggestions": [item(mover(F)) for F in g.T_base_flange],
    }


def session_state(s: CaptureSession) -> dict[str, Any]:
    """The whole state of the page (module docstring)."""
    h = s.history
    return plain(
        {
            "folder": str(s.folder),
            "setup": str(s.store.setup),
            "sources": {"poses": s.poses.describe(), "images": s.images.describe()},
            "can_move": s.mover is not None,
            "auto_capture": s.auto_capture,
            "goal": {"rot_deg_95": s.goal.rot_deg_95, "trans_mm_95": s.goal.trans_mm_95},
            "views": list(s.store.names),
            "live": _live(s),
            "guidance": _guidance(s),
            "history": {
                "n_views": h.n_views,
                "rot_deg_95": h.rot_deg_95,
                "trans_mm_95": h.trans_mm_95,
                "sigma_rot_deg": h.sigma_rot_deg,
                "sigma_trans_mm": h.sigma_trans_mm,
            },
            "scene": _scene(s),
            "calibration": s.calibration,
            "calibrating": s.calibrating,
            "message": s.message,
        }
    )
