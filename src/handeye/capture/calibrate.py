"""The capture's views calibrated as ``handeye calibrate DIR --out DIR/calibration`` does: the
pipeline (:func:`handeye.pipeline.run_pipeline`, its default methods, refiners and checks),
``result.json`` and the ROS files (:func:`handeye.pipeline.write_outputs`) and the HTML report
(:func:`handeye.report.html.write_html`), written all at once
(:class:`handeye.io.OutputFolder`; an earlier calibration of the capture is replaced as a
whole). Frames and units: X and Y named by the setup's frames, metres; the summary's numbers in
millimetres and degrees as named.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from handeye.capture.store import CaptureStore

__all__ = ["Truth", "calibrate_capture"]


@dataclass(frozen=True, eq=False)
class Truth:
    """The true X and Y of a simulated cell (Y with the target description's frame), metres."""

    X: NDArray[np.float64]
    Y: NDArray[np.float64]


def calibrate_capture(
    store: CaptureStore,
    *,
    seed: int = 0,
    truth: Truth | None = None,
    progress: Callable[[str, int, int], None] | None = None,
) -> dict[str, Any]:
    """Calibrate the data set of ``store`` into ``store.folder / "calibration"``.

    Parameters
    ----------
    store : CaptureStore
    seed : int
        The pipeline's seed.
    truth : Truth, optional
        The true X and Y (simulation): their error is in the summary.
    progress : callable, optional
        ``progress(step, i, n)``, as :func:`handeye.pipeline.run_pipeline` takes it.

    Returns
    -------
    dict
        ``verdict`` (level, reason), ``method``, ``frames``, ``X`` and ``Y`` (``result.json``'s
        pose blocks: matrix, xyz_m, quaternions, rpy_deg), ``bound_rot_deg_95`` and
        ``bound_trans_mm_95`` (None without an uncertainty), ``views_used``, ``skipped``,
        ``files`` (paths relative to the data set folder), and with ``truth`` ``error``
        (``X_rot_deg``, ``X_trans_mm``, ``Y_rot_deg``, ``Y_trans_mm``).
    """
    from handeye.io.output_folder import OutputFolder
    from handeye.io.result_file import pose_entry
    from handeye.pipeline import run_pipeline, write_outputs
    from handeye.report.html import write_html

    dest = store.folder / "calibration"
    dataset = store.dataset()
    with OutputFolder(dest, overwrite=True, option="calibration") as tmp:
        result = run_pipeline(dataset, seed=seed, progress=progress)
        paths = write_outputs(result, tmp, place=dest)
        paths["html"] = write_html(result, tmp / "report.html")
    u = result.uncertainty
    summary: dict[str, Any] = {
        "verdict": _verdict(result.verdict),
        "method": result.method,
        "frames": list(result.frames),
        "X": pose_entry(result.X, result.frames[0]),
        "Y": pose_entry(result.Y, result.frames[1]),
        "bound_rot_deg_95": None if u is None else float(u.rot_deg_95),
        "bound_trans_mm_95": None if u is None else float(u.trans_mm_95),
        "views_used": len(result.view_names),
        "skipped": [[str(f), r] for f, r in result.skipped],
        "files": sorted(f"calibration/{p.name}" for p in paths.values()),
    }
    if truth is not None:
        summary["error"] = _error(result.X, result.Y, truth)
    return summary


def _verdict(v) -> dict[str, str]:
    if v is None:
        return {"level": "none", "reason": "no verdict"}
    return {"level": v.level, "reason": v.reason}


def _error(X: np.ndarray, Y: np.ndarray, truth: Truth) -> dict[str, float]:
    """X's and Y's error against the truth, degrees and millimetres."""
    from handeye.geometry.se3 import pose_distance

    ax, dx = pose_distance(X, truth.X)
    ay, dy = pose_distance(Y, truth.Y)
    return {
        "X_rot_deg": float(np.degrees(ax)),
        "X_trans_mm": float(1e3 * dx),
        "Y_rot_deg": float(np.degrees(ay)),
        "Y_trans_mm": float(1e3 * dy),
    }
