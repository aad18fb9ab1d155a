"""The output stage: a run's ``result.json`` content and the files written from it."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from handeye.pipeline.records import Intrinsics, MethodResult, PipelineResult, ViewResidual

__all__ = ["result_to_dict", "write_outputs"]


def _num(v: Any) -> Any:
    """JSON-safe: NaN and infinity become None."""
    if v is None:
        return None
    f = float(v)
    return f if np.isfinite(f) else None


def _method_dict(m: MethodResult) -> dict[str, Any]:
    h = m.heldout
    out = {
        "X": m.X.tolist(),
        "Y": m.Y.tolist(),
        "spread_mm": _num(m.spread_mm),
        "spread_deg": _num(m.spread_deg),
        "heldout_px": _num(m.heldout_px),
        "heldout_mm": None if h is None else _num(h.trans_rms_mm),
        "heldout_deg": None if h is None else _num(h.rot_rms_deg),
        "refined_from": m.refined_from,
    }
    if m.uncertainty is not None:
        out["uncertainty"] = m.uncertainty.to_dict()
    if m.info:
        out["refinement"] = {
            "objective": m.info.get("objective"),
            "start": _num(m.info.get("start")),
            "final": _num(m.info.get("final")),
            "nfev": m.info.get("nfev"),
        }
        if "noise" in m.info:
            out["refinement"]["noise"] = m.info["noise"]
    return out


def _intrinsics_dict(i: Intrinsics) -> dict[str, Any]:
    return {
        "mode": i.mode,
        "K": np.asarray(i.K).tolist(),
        "dist": np.asarray(i.dist).tolist(),
        "rmse_px": _num(i.rmse_px),
        "image_size": list(i.image_size) if i.image_size else None,
    }


def _view_dict(v: ViewResidual) -> dict[str, Any]:
    """The view's entry: the pixel keys only with images, the held-out keys only when computed."""
    out: dict[str, Any] = {
        "name": v.name,
        "file": v.file,
        "spread_rot_deg": _num(v.spread_rot_deg),
        "spread_trans_mm": _num(v.spread_trans_mm),
    }
    if v.pnp_rmse_px is not None:
        out["pnp_rmse_px"] = _num(v.pnp_rmse_px)
        out["chain_rmse_px"] = _num(v.chain_rmse_px)
    if v.heldout_rot_deg is not None:
        out["heldout_rot_deg"] = _num(v.heldout_rot_deg)
        out["heldout_trans_mm"] = _num(v.heldout_trans_mm)
        out["heldout_px"] = _num(v.heldout_px)
    out["suspect"] = v.suspect
    return out


def result_to_dict(result: PipelineResult) -> dict[str, Any]:
    """The ``result.json`` content (metres for X and Y; mm, deg, px where the key says so)."""
    intr = result.intrinsics
    return {
        "dataset": {"name": result.dataset.name, "source": str(result.dataset.source)},
        "setup": result.setup,
        "frames": {"X": result.frames[0], "Y": result.frames[1]},
        "method": result.method,
        "reason": result.reason,
        "X": result.X.tolist(),
        "Y": result.Y.tolist(),
        "methods": {n: _method_dict(m) for n, m in result.methods.items()},
        "views": [_view_dict(v) for v in result.views],
        "skipped": [{"file": f, "reason": r} for f, r in result.skipped],
        "intrinsics": None if intr is None else _intrinsics_dict(intr),
        "timings_s": result.timings_s,
        "notes": list(result.notes),
        "suspects": [{"file": f, "reason": r} for f, r in result.suspects],
        "uncertainty": None if result.uncertainty is None else result.uncertainty.to_dict(),
        "verdict": None
        if result.verdict is None
        else {"level": result.verdict.level, "reason": result.verdict.reason},
    }


def write_outputs(result: PipelineResult, out_dir: str | Path, frames=None) -> dict[str, Path]:
    """Write ``result.json`` and the ROS files (:func:`handeye.io.ros.write_ros_files`) into
    ``out_dir``; returns the written paths by kind.

    The HTML report is :func:`handeye.report.html.write_html`, a layer above the pipeline.
    """
    import json

    from handeye.io.ros import write_ros_files

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"json": out / "result.json"}
    paths["json"].write_text(json.dumps(result_to_dict(result), indent=2), encoding="utf-8")
    paths.update(write_ros_files(result.X, result.setup, out, frames, result.dataset.name))
    return paths
