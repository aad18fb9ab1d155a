"""One name per view in every part of the report: the data set's view name (usually the image
file's name), never a full path or a position."""

from __future__ import annotations

import re
from pathlib import Path

__all__ = ["skipped_views", "view_anchor", "view_namer"]


def view_namer(result) -> dict[str, str]:
    """``{key: view name}`` for every way the pipeline's records refer to a view: its view name,
    its image file's full path and its file name (skipped views are recorded by file name,
    suspects by full path)."""
    ds = result.dataset
    names = {n: n for n in ds.view_names}
    for path, name in zip(ds.image_paths or [], ds.view_names, strict=False):
        names[str(path)] = name
        names.setdefault(Path(path).name, name)
    for v in result.views:
        if v.file is not None:
            names[v.file] = v.name
    return names


def skipped_views(result) -> list[tuple[str, str]]:
    """``(view name, reason)`` of every view left out, in the pipeline's order."""
    names = view_namer(result)
    return [(names.get(f, Path(f).name), r) for f, r in result.skipped]


def view_anchor(name: str) -> str:
    """The HTML id of a view's thumbnail (letters, digits, ``_.-`` kept; the rest ``_``)."""
    return "view-" + re.sub(r"[^A-Za-z0-9_.-]", "_", name)
