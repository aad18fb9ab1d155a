"""The output stage: a run's ``result.json`` content and the files written from it.

``result.json`` (format :data:`~handeye.io.result_file.SCHEMA_VERSION`, ``docs/result-format.md``,
the JSON Schema :func:`~handeye.io.result_file.schema_path`) names every transform by its frames
(``T_flange_cam`` / ``T_base_target`` eye-in-hand, ``T_base_cam`` / ``T_flange_target``
eye-to-hand), each as a matrix, xyz (m), both quaternion orders and rpy (deg); its paths are
relative (the data set to the output folder, the views' files to the data set's folder).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from handeye._version import __version__
from handeye.io.result_file import CONVENTIONS, SCHEMA_VERSION, pose_entry, relative_path
from handeye.io.ros import RosExport, default_namespace
from handeye.pipeline.records import Intrinsics, MethodResult, PipelineResult, ViewResidual

__all__ = ["result_json_text", "result_to_dict", "write_outputs"]

#: ``path -> str``: a file's entry in result.json (relative, ``/``-separated).
_PathNamer = Callable[[str], str]


def _num(v: Any) -> Any:
    """JSON-safe: NaN and infinity become None."""
    if v is None:
        return None
    f = float(v)
    return f if np.isfinite(f) else None


def _method_dict(m: MethodResult, frames: tuple[str, str]) -> dict[str, Any]:
    h = m.heldout
    out = {
        frames[0]: pose_entry(m.X, frames[0]),
        frames[1]: pose_entry(m.Y, frames[1]),
        "spread_mm": _num(m.spread_mm),
        "spread_deg": _num(m.spread_deg),
        "heldout_px": _num(m.heldout_px),
        "heldout_mm": None if h is None else _num(h.trans_rms_mm),
        "heldout_deg": None if h is None else _num(h.rot_rms_deg),
        "heldout_views": None if h is None else h.n_views,
        "heldout_folds": None if h is None else h.k_folds,
        "refined_from": m.refined_from,
    }
    if m.uncertainty is not None:
        out["uncertainty"] = {"of": frames[0], **m.uncertainty.to_dict()}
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
        "fitted": list(i.free),
        "choice": i.choice,
        "changes": [
            {"parameter": n, "given": g, "used": u, "sigma": _num(sd)} for n, g, u, sd in i.changes
        ],
    }


def _view_dict(v: ViewResidual, name_file: _PathNamer) -> dict[str, Any]:
    """The view's entry: the pixel keys only with images, the held-out keys only when computed."""
    out: dict[str, Any] = {
        "name": v.name,
        "file": None if v.file is None else name_file(v.file),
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


def _dataset_folder(source: Path) -> Path:
    """The folder of a data set's files: the source itself, or the folder of its main file."""
    return source.parent if source.is_file() else source


def _path_namer(result: PipelineResult, folder: Path, at: Callable[[Path], Path]) -> _PathNamer:
    """A file's entry: relative to the data set's ``folder``; a bare image name (the reason
    lists of detection give names) is first found among the data set's images."""
    images = {p.name: p for p in result.dataset.image_paths or ()}

    def name_file(f: str) -> str:
        if os.sep not in f and "/" not in f:
            if f not in images:
                return f  # a view name (pose-only data sets)
            f = str(images[f])
        return relative_path(at(Path(f)), folder)

    return name_file


def _ros_dict(result: PipelineResult, ros: RosExport) -> dict[str, Any]:
    """What the ROS files publish: parent and child frames and the published transform."""
    T = ros.T_camlink_cam
    return {
        "parent_frame": ros.frames.parent(result.setup),
        "child_frame": ros.frames.camera,
        "T_parent_child": pose_entry(ros.published(result.X)),
        "T_camlink_cam": None if T is None else pose_entry(T, "T_camlink_cam"),
        "easy_handeye_namespace": ros.namespace or default_namespace(result.setup),
    }


def result_to_dict(
    result: PipelineResult,
    place: str | Path = ".",
    ros: RosExport | None = None,
    written_in: str | Path | None = None,
) -> dict[str, Any]:
    """The ``result.json`` content (metres for the transforms; mm, deg, px where the key says so).

    Parameters
    ----------
    result : PipelineResult
        The run.
    place : str or Path
        The folder ``result.json`` is for: ``dataset.path`` and ``dataset.folder`` are written
        relative to it, the views' files relative to ``dataset.folder``.
    ros : RosExport, optional
        What the ROS files publish (default frame names, the optical frame as the child).
    written_in : str or Path, optional
        A staging folder that becomes ``place`` once written: a file inside it is named at its
        place in ``place``.
    """
    intr = result.intrinsics
    ros = ros or RosExport()
    frames = result.frames
    stage = None if written_in is None else os.path.abspath(written_in)

    def at(p: Path) -> Path:
        a = os.path.abspath(p)
        if stage is not None and (a == stage or a.startswith(stage + os.sep)):
            return Path(place) / os.path.relpath(a, stage)
        return Path(a)

    source = at(result.dataset.source)
    folder = _dataset_folder(source)
    name_file = _path_namer(result, folder, at)
    uncertainty = result.uncertainty
    return {
        "schema_version": SCHEMA_VERSION,
        "handeye_version": __version__,
        "conventions": dict(CONVENTIONS),
        "setup": str(result.setup),
        "hand_eye": frames[0],
        "constant": frames[1],
        frames[0]: pose_entry(result.X, frames[0]),
        frames[1]: pose_entry(result.Y, frames[1]),
        "dataset": {
            "name": result.dataset.name,
            "path": relative_path(source, place),
            "folder": relative_path(folder, place),
        },
        "method": result.method,
        "reason": result.reason,
        "verdict": None
        if result.verdict is None
        else {"level": result.verdict.level, "reason": result.verdict.reason},
        "uncertainty": None if uncertainty is None else {"of": frames[0], **uncertainty.to_dict()},
        "ros": _ros_dict(result, ros),
        "methods": {n: _method_dict(m, frames) for n, m in result.methods.items()},
        "views": [_view_dict(v, name_file) for v in result.views],
        "skipped": [{"file": name_file(f), "reason": r} for f, r in result.skipped],
        "suspects": [{"file": name_file(f), "reason": r} for f, r in result.suspects],
        "intrinsics": None if intr is None else _intrinsics_dict(intr),
        "timings_s": result.timings_s,
        "notes": list(result.notes),
    }


def result_json_text(
    result: PipelineResult,
    place: str | Path = ".",
    ros: RosExport | None = None,
    written_in: str | Path | None = None,
) -> str:
    """:func:`result_to_dict` as the text of ``result.json`` (what ``--json`` prints)."""
    return json.dumps(result_to_dict(result, place, ros, written_in), indent=2) + "\n"


def write_outputs(
    result: PipelineResult,
    out_dir: str | Path,
    ros: RosExport | None = None,
    place: str | Path | None = None,
) -> dict[str, Path]:
    """Write ``result.json`` and the ROS files (:func:`handeye.io.ros.write_ros_files`) into
    ``out_dir``; returns the written paths by kind.

    ``ros`` says what the ROS files publish (:class:`~handeye.io.ros.RosExport`); ``place`` is
    the folder ``out_dir`` becomes (a staging folder renamed into place; default ``out_dir``),
    which the relative paths of ``result.json`` start from. The HTML report is
    :func:`handeye.report.html.write_html`, a layer above the pipeline.
    """
    from handeye.io.ros import write_ros_files

    out = Path(out_dir)
    ros = ros or RosExport()
    out.mkdir(parents=True, exist_ok=True)
    paths = {"json": out / "result.json"}
    text = result_json_text(result, out if place is None else place, ros, out)
    paths["json"].write_text(text, encoding="utf-8")
    paths.update(
        write_ros_files(
            result.X,
            result.setup,
            out,
            ros.frames,
            result.dataset.name,
            T_camlink_cam=ros.T_camlink_cam,
            namespace=ros.namespace,
            T_parent_xparent=ros.T_parent_xparent,
            replaces=ros.replaces,
        )
    )
    return paths
