"""Detections cached by the image's content, so that a rerun with other options does not detect
again.

An entry is keyed by the SHA-256 of the image file's bytes and of everything else the detection
depends on: the target's description, the detect options, :data:`handeye.vision.detect.
DETECTOR_VERSION` (bumped when the detector's answers change), the package's and OpenCV's
versions and the preview's width. It holds the :class:`~handeye.vision.detect.Detection` (its
arrays and fields, not its name: the entry serves any file with these bytes) and the image's
preview for the report, as one ``.npz`` file read without pickle.

Where: ``$HANDEYE_CACHE_DIR``, else ``$XDG_CACHE_HOME/handeye/detections``, else
``~/.cache/handeye/detections`` (:func:`default_cache_dir`). Writes are atomic (a temporary file
renamed into place), so concurrent runs and workers never see half an entry; an entry that cannot
be read or does not hold what its key says is ignored and replaced. The directory is kept below
:data:`MAX_BYTES` and :data:`MAX_ENTRIES` by removing the least recently used entries after a run
that wrote some (:meth:`DetectionCache.evict`). Any failure to read or write the cache only costs
a detection; it never fails a run.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from handeye.vision.detect import DETECTOR_VERSION, Detection
from handeye.vision.targets import Target

__all__ = ["CACHE_DIR_ENV", "MAX_BYTES", "MAX_ENTRIES", "DetectionCache", "default_cache_dir"]

#: Environment variable naming the cache directory (tests point it at a temporary folder).
CACHE_DIR_ENV = "HANDEYE_CACHE_DIR"
#: Largest total size of the entries, bytes.
MAX_BYTES = 500 * 2**20
#: Largest number of entries.
MAX_ENTRIES = 20_000
#: Version of the entry layout (part of every key).
_FORMAT = 1
#: Temporary files older than this (seconds) are a crashed writer's and are removed on eviction.
_STALE_TMP_S = 3600.0
_SUFFIX = ".npz"


def default_cache_dir() -> Path:
    """``$HANDEYE_CACHE_DIR``, else ``$XDG_CACHE_HOME/handeye/detections``, else
    ``~/.cache/handeye/detections``."""
    env = os.environ.get(CACHE_DIR_ENV)
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "handeye" / "detections"


@dataclass(frozen=True)
class CachedImage:
    """What an entry gives back: the detection (named as asked) and the image's preview."""

    detection: Detection
    preview: np.ndarray


@dataclass(frozen=True)
class DetectionCache:
    """A directory of cached detections (see the module docstring).

    Attributes
    ----------
    directory : Path
        Where the entries live (created on the first write).
    max_bytes, max_entries : int
        The bounds :meth:`evict` keeps the directory within.
    """

    directory: Path = field(default_factory=default_cache_dir)
    max_bytes: int = MAX_BYTES
    max_entries: int = MAX_ENTRIES

    @staticmethod
    def context(target: Target, options: Mapping[str, Any], preview_width: int) -> str:
        """The digest of everything but the image a detection depends on (computed once a
        run; :meth:`key` combines it with each image's)."""
        import cv2

        from handeye._version import __version__

        parts = {
            "format": _FORMAT,
            "detector": DETECTOR_VERSION,
            "handeye": __version__,
            "opencv": cv2.__version__,
            "preview_width": int(preview_width),
            "target": target.to_dict(),
            "options": dict(options),
        }
        text = json.dumps(parts, sort_keys=True, default=repr)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()

    @staticmethod
    def key(context: str, image_bytes: bytes) -> str:
        """The entry's key: the digest of the image file's bytes under ``context``."""
        h = hashlib.sha256(context.encode("ascii"))
        h.update(hashlib.sha256(image_bytes).digest())
        return h.hexdigest()

    def _path(self, key: str) -> Path:
        return Path(self.directory) / f"{key}{_SUFFIX}"

    def load(self, key: str, name: str) -> CachedImage | None:
        """The entry ``key`` with its detection named ``name``, or None when there is none or it
        cannot be read (a corrupt entry is ignored; the next :meth:`store` replaces it)."""
        path = self._path(key)
        try:
            with np.load(path, allow_pickle=False) as z:
                entry = _decode(z, key, name)
        except Exception:  # noqa: BLE001 - a missing or damaged entry costs a detection only
            return None
        if entry is not None:
            try:
                os.utime(path)  # least recently *used* goes first on eviction
            except OSError:
                pass
        return entry

    def store(self, key: str, detection: Detection, preview: np.ndarray) -> bool:
        """Write the entry ``key`` atomically; False (and nothing written) when it cannot be."""
        meta = {
            "key": key,
            "success": bool(detection.success),
            "reason": detection.reason,
            "image_size": [int(v) for v in detection.image_size],
            "n_orientations": int(detection.n_orientations),
            "note": detection.note,
        }
        from handeye.io.output_folder import write_file

        buf = io.BytesIO()
        try:
            np.savez_compressed(
                buf,
                meta=np.frombuffer(json.dumps(meta).encode("utf-8"), dtype=np.uint8),
                ids=np.asarray(detection.ids, dtype=np.int64),
                uv=np.asarray(detection.uv, dtype=np.float64),
                object_points=np.asarray(detection.object_points, dtype=np.float64),
                preview=np.asarray(preview, dtype=np.uint8),
            )
            Path(self.directory).mkdir(parents=True, exist_ok=True)
            write_file(self._path(key), buf.getvalue(), overwrite=True)  # all at once
            return True
        except Exception:  # noqa: BLE001 - a read-only or full disk costs the next run only
            return False

    def evict(self) -> int:
        """Remove the least recently used entries beyond :attr:`max_entries` or
        :attr:`max_bytes` (down to 90 % of each, so that not every run evicts) and stale
        temporary files; returns how many entries were removed. One directory listing."""
        entries = _entries(Path(self.directory))
        total = sum(size for _, size, _ in entries)
        if len(entries) <= self.max_entries and total <= self.max_bytes:
            return 0
        keep_n, keep_bytes = int(0.9 * self.max_entries), int(0.9 * self.max_bytes)
        entries.sort()
        removed = 0
        for _, size, path in entries:
            if len(entries) - removed <= keep_n and total <= keep_bytes:
                break
            try:
                os.unlink(path)
            except OSError:
                continue
            removed += 1
            total -= size
        return removed


def _entries(directory: Path) -> list[tuple[float, int, str]]:
    """``(mtime, size, path)`` of every entry in ``directory``; stale temporary files removed."""
    now = time.time()
    out = []
    try:
        with os.scandir(directory) as it:
            for e in it:
                try:
                    st = e.stat()
                    if e.name.endswith(".tmp") and now - st.st_mtime > _STALE_TMP_S:
                        os.unlink(e.path)
                    elif e.name.endswith(_SUFFIX):
                        out.append((st.st_mtime, st.st_size, e.path))
                except OSError:
                    continue
    except OSError:
        return []
    return out


def _decode(z: Any, key: str, name: str) -> CachedImage | None:
    """The entry in the open npz ``z`` if it is whole and is ``key``'s, else None."""
    meta = json.loads(bytes(z["meta"]).decode("utf-8"))
    ids, uv, P, preview = z["ids"], z["uv"], z["object_points"], z["preview"]
    m = len(ids)
    ok = (
        meta.get("key") == key
        and ids.shape == (m,)
        and ids.dtype == np.int64
        and uv.shape == (m, 2)
        and uv.dtype == np.float64
        and P.shape == (m, 3)
        and P.dtype == np.float64
        and preview.ndim == 2
        and preview.dtype == np.uint8
        and isinstance(meta.get("success"), bool)
        and isinstance(meta.get("reason"), str)
        and isinstance(meta.get("note"), str)
        and isinstance(meta.get("n_orientations"), int)
        and len(meta.get("image_size", ())) == 2
    )
    if not ok:
        return None
    w, h = (int(v) for v in meta["image_size"])
    det = Detection(
        name=name,
        success=meta["success"],
        reason=meta["reason"],
        ids=ids,
        uv=uv,
        object_points=P,
        image_size=(w, h),
        n_orientations=meta["n_orientations"],
        note=meta["note"],
    )
    return CachedImage(det, preview)
