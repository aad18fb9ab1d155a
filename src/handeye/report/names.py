"""One name per view in every part of the report: the data set's view name (usually the image
file's name), never a full path or a position; and how a name the user chose (a view, a file,
a frame, a method, a note) reaches the report unharmed whatever its characters: HTML text and
attributes through :func:`html.escape`, the 3-D view's data through :func:`script_json`, the
figures' labels through :func:`plot_label`, ids through :func:`view_anchor`."""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path
from typing import Any

__all__ = [
    "PLOT_LABEL_CHARS",
    "plot_label",
    "script_json",
    "skipped_views",
    "view_anchor",
    "view_namer",
]

#: The longest name a figure draws (longer ones cut, "..." at the end): a figure makes room for
#: its labels, and a 10,000-character view name would make it tens of thousands of pixels tall.
PLOT_LABEL_CHARS = 40

#: What JSON inside a ``<script>`` element must not hold as itself: ``<`` (``</script>`` would
#: end the element, ``<!--`` followed by ``<script`` makes the HTML parser swallow the rest of
#: the page), ``>`` and ``&`` (harmless in a script, escaped so that the blob is safe in any
#: HTML context), and U+2028/U+2029 (line terminators in older JavaScript). Each as ``\uXXXX``,
#: which JSON reads back as the same character.
_SCRIPT_UNSAFE = {c: f"\\u{ord(c):04x}" for c in "<>&\u2028\u2029"}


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
    """The HTML id of a view's thumbnail: letters, digits, ``_.-`` kept, the rest ``_`` and a
    hash of the name appended, so that two names differing only there get different ids."""
    safe = re.sub(r"[^A-Za-z0-9_.-]", "_", name)
    if safe == name:
        return "view-" + name
    return f"view-{safe[:PLOT_LABEL_CHARS]}-{hashlib.sha1(name.encode()).hexdigest()[:8]}"


def script_json(data: Any) -> str:
    """``data`` as JSON safe inside an HTML ``<script>`` element (its ``<``, ``>``, ``&`` and
    U+2028/U+2029 written ``\\uXXXX``: ``JSON.parse`` of the element's text gives ``data``
    back, and no name in it can end the element or start an HTML comment)."""
    text = json.dumps(data, separators=(",", ":"), ensure_ascii=False)
    return re.sub("[<>&\u2028\u2029]", lambda m: _SCRIPT_UNSAFE[m.group()], text)


def plot_label(name: str) -> str:
    """A name as a figure draws it: at most :data:`PLOT_LABEL_CHARS` characters."""
    return name if len(name) <= PLOT_LABEL_CHARS else name[: PLOT_LABEL_CHARS - 3] + "..."
