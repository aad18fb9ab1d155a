"""Camera intrinsics from the files other tools write: ROS ``CameraInfo`` YAML, OpenCV
``FileStorage`` YAML / XML, Kalibr camchain YAML.

:func:`read_camera_file` detects the format from the content and returns the camera dictionary
of :class:`handeye.io.Dataset` (``K`` (3, 3) pixels, ``dist`` OpenCV order ``(k1, k2, p1, p2[,
k3...])``, ``image_size`` ``(width, height)`` pixels or None). Formats:

- ROS ``sensor_msgs/CameraInfo`` as written by ``camera_calibration`` (``image_width``,
  ``image_height``, ``camera_matrix: {rows, cols, data}``, ``distortion_model: plumb_bob``,
  ``distortion_coefficients: {rows, cols, data}``), or the message's own field names (``K``,
  ``D``, ``width``, ``height``).
- OpenCV ``FileStorage`` (``%YAML:1.0`` with ``!!opencv-matrix`` nodes, or XML
  ``<opencv_storage>`` with ``type_id="opencv-matrix"``), as written by OpenCV's
  ``calibration.cpp`` sample: ``camera_matrix`` (or ``cameraMatrix``, ``K``),
  ``distortion_coefficients`` (or ``dist_coeffs``, ``distCoeffs``, ``D``), ``image_width`` and
  ``image_height`` when present. Read without OpenCV.
- Kalibr camchain (``cam0: {camera_model: pinhole, intrinsics: [fu, fv, pu, pv],
  distortion_model: radtan, distortion_coeffs: [k1, k2, r1, r2], resolution: [w, h]}``); the
  first camera, or the one named ``camera=``. Only ``pinhole`` with ``radtan`` (OpenCV's model)
  or ``none`` translates; other models raise.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from handeye.errors import DatasetError
from handeye.io._common import NoAliasLoader, check_yaml_size, number, parse_yaml

__all__ = ["read_camera_file", "read_opencv_yaml"]

_K_KEYS = ("camera_matrix", "cameraMatrix", "K")
_DIST_KEYS = ("distortion_coefficients", "dist_coeffs", "distCoeffs", "D")


def read_camera_file(path: str | Path, camera: str | None = None) -> dict[str, Any]:
    """Camera intrinsics from a ROS, OpenCV or Kalibr file (see the module docstring).

    Parameters
    ----------
    path : str or Path
        The file.
    camera : str, optional
        Kalibr only: which camera of the chain (default the first, ``cam0``).

    Returns
    -------
    dict
        ``{"K": (3, 3) ndarray, "dist": (n,) ndarray, "image_size": (w, h) or None}``, pixels.

    Raises
    ------
    DatasetError
        Unreadable file, unknown layout, missing keys or an unsupported camera model; the
        message names the file and the key.
    """
    p = Path(path)
    check_yaml_size(p, "a camera file")
    text = p.read_text(encoding="utf-8", errors="replace")
    if text.lstrip().startswith("<"):
        return _from_mapping(_parse_opencv_xml(text, p), p)
    cfg = _parse_yaml(text, p)
    if not isinstance(cfg, dict):
        raise DatasetError(f"{p}: expected a mapping of camera parameters")
    kalibr = [k for k, v in cfg.items() if isinstance(v, dict) and "intrinsics" in v]
    if kalibr:
        return _from_kalibr(cfg, kalibr, camera, p)
    return _from_mapping(cfg, p)


class _OpenCVLoader(NoAliasLoader):
    """The package's YAML loader, also reading OpenCV's ``!!opencv-matrix`` nodes as mappings."""


def _opencv_matrix(loader: NoAliasLoader, node: yaml.Node) -> dict[str, Any]:
    assert isinstance(node, yaml.MappingNode)
    return {str(k): v for k, v in loader.construct_mapping(node, deep=True).items()}


_OpenCVLoader.add_constructor("tag:yaml.org,2002:opencv-matrix", _opencv_matrix)


def _parse_yaml(text: str, p: Path) -> Any:
    # OpenCV writes a YAML 1.0 directive PyYAML refuses, and "key:value" pairs without a space.
    return parse_yaml(re.sub(r"^%YAML:1\.0", "", text.lstrip()), str(p), _OpenCVLoader)


def _parse_opencv_xml(text: str, p: Path) -> dict[str, Any]:
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise DatasetError(f"{p}: invalid XML ({exc})") from None
    out: dict[str, Any] = {}
    for child in root:
        if child.get("type_id") == "opencv-matrix":
            out[child.tag] = {
                "rows": (child.findtext("rows") or "").strip(),
                "cols": (child.findtext("cols") or "").strip(),
                "data": (child.findtext("data") or "").split(),
            }
        else:
            out[child.tag] = (child.text or "").strip()
    return out


def _matrix(value: Any, where: str) -> np.ndarray:
    """A matrix from ``{rows, cols, data}`` or a (nested) list of numbers."""
    if isinstance(value, dict):
        if "data" not in value:
            raise DatasetError(f"{where}: expected a matrix with 'data'")
        data = np.array([number(v, where) for v in value["data"]], dtype=float)
        rows = int(number(value.get("rows", 1), where))
        cols = int(number(value.get("cols", data.size), where))
        if rows * cols != data.size:
            raise DatasetError(f"{where}: rows x cols = {rows} x {cols} but {data.size} values")
        return data.reshape(rows, cols)
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise DatasetError(f"{where}: expected a matrix of numbers, got {value!r}") from None


def read_opencv_yaml(path: Path, what: str) -> dict[str, Any]:
    """The top-level mapping of an OpenCV ``FileStorage`` YAML file (``%YAML:1.0``), each
    ``!!opencv-matrix`` node as a (rows, cols) float array; other values as YAML reads them.

    Raises
    ------
    DatasetError
        A missing or oversized file, YAML the loader refuses, a top level that is no mapping, a
        matrix whose ``data`` does not fill ``rows`` x ``cols``; the message names the file
        (and the key). ``what`` names the kind of file in the size message.
    """
    check_yaml_size(path, what)
    cfg = _parse_yaml(path.read_text(encoding="utf-8", errors="replace"), path)
    if not isinstance(cfg, dict):
        raise DatasetError(f"{path}: expected a mapping (OpenCV FileStorage YAML)")
    return {
        str(k): _matrix(v, f"{path}: {k}") if isinstance(v, dict) and "data" in v else v
        for k, v in cfg.items()
    }


def _first(cfg: dict[str, Any], keys: tuple[str, ...]) -> str | None:
    return next((k for k in keys if k in cfg), None)


def _from_mapping(cfg: dict[str, Any], p: Path) -> dict[str, Any]:
    """ROS CameraInfo or OpenCV FileStorage keys -> the camera dictionary."""
    k_key = _first(cfg, _K_KEYS)
    if k_key is None:
        raise DatasetError(
            f"{p}: no camera matrix (expected one of {list(_K_KEYS)}; for a Kalibr camchain, "
            "a camera with 'intrinsics')"
        )
    K = _matrix(cfg[k_key], f"{p}: {k_key}")
    if K.size != 9:
        raise DatasetError(f"{p}: {k_key}: expected 9 values, got {K.size}")
    d_key = _first(cfg, _DIST_KEYS)
    dist = np.zeros(5) if d_key is None else _matrix(cfg[d_key], f"{p}: {d_key}").ravel()
    model = cfg.get("distortion_model")
    if model not in (None, "plumb_bob", "rational_polynomial"):
        raise DatasetError(
            f"{p}: distortion_model {model!r} is not OpenCV's (plumb_bob, rational_polynomial)"
        )
    w = cfg.get("image_width", cfg.get("width"))
    h = cfg.get("image_height", cfg.get("height"))
    size = None
    if w is not None and h is not None:
        size = (int(number(w, f"{p}: image_width")), int(number(h, f"{p}: image_height")))
    return {"K": K.reshape(3, 3), "dist": dist, "image_size": size}


def _from_kalibr(
    cfg: dict[str, Any], cams: list[str], camera: str | None, p: Path
) -> dict[str, Any]:
    name = camera if camera is not None else sorted(cams)[0]
    if name not in cams:
        raise DatasetError(f"{p}: no camera {name!r} (cameras: {sorted(cams)})")
    cam = cfg[name]
    where = f"{p}: {name}"
    if cam.get("camera_model", "pinhole") != "pinhole":
        raise DatasetError(
            f"{where}: camera_model {cam.get('camera_model')!r} is not supported (pinhole only)"
        )
    model = cam.get("distortion_model", "none")
    if model not in ("radtan", "none"):
        raise DatasetError(
            f"{where}: distortion_model {model!r} is not supported (radtan = OpenCV's k1, k2, "
            "p1, p2; or none)"
        )
    intr = [number(v, f"{where}: intrinsics") for v in cam["intrinsics"]]
    if len(intr) != 4:
        raise DatasetError(f"{where}: intrinsics: expected [fu, fv, pu, pv], got {intr}")
    fu, fv, pu, pv = intr
    K = np.array([[fu, 0.0, pu], [0.0, fv, pv], [0.0, 0.0, 1.0]])
    coeffs = cam.get("distortion_coeffs") or []
    dist = np.array([number(v, f"{where}: distortion_coeffs") for v in coeffs] or [0.0] * 4)
    res = cam.get("resolution")
    size = None if res is None else (int(number(res[0], where)), int(number(res[1], where)))
    return {"K": K, "dist": dist, "image_size": size}
