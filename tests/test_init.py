"""The public API of ``handeye``: every exported name importable, imported only on first use."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

import handeye

HEAVY = ("numpy", "scipy", "cv2", "matplotlib")


def loaded_after(code: str) -> set[str]:
    """Top-level packages and handeye modules in sys.modules after running ``code`` afresh."""
    report = "import sys; print(' '.join(sorted(sys.modules)))"
    out = subprocess.run(
        [sys.executable, "-c", f"{code}\n{report}"], capture_output=True, text=True, check=True
    )
    return {m if m.startswith("handeye") else m.split(".")[0] for m in out.stdout.split()}


@pytest.mark.parametrize("name", handeye.__all__)
def test_every_public_name_imports_from_its_module(name):
    """`from handeye import X` works for each name of __all__ and gives the defining object."""
    namespace: dict = {}
    exec(f"from handeye import {name}", namespace)
    value = namespace[name]
    module = handeye._LAZY.get(name)
    if module is not None:
        assert value is getattr(importlib.import_module(module), name)


def test_dir_lists_every_public_name():
    """dir(handeye) shows the whole public API, imported or not, and every lazy name is public."""
    assert set(handeye.__all__) <= set(dir(handeye))
    assert set(handeye._LAZY) <= set(handeye.__all__)


def test_unknown_name_raises_attribute_error():
    """A name outside the API is an AttributeError that names it."""
    with pytest.raises(AttributeError, match="has no attribute 'no_such_name'"):
        handeye.no_such_name  # noqa: B018


def test_import_handeye_loads_no_numerical_library():
    """`import handeye` imports only the errors module: no numpy, scipy, OpenCV or matplotlib."""
    loaded = loaded_after("import handeye")
    assert not loaded & set(HEAVY)
    assert {m for m in loaded if m.startswith("handeye")} == {"handeye", "handeye.errors"}


def test_submodule_import_keeps_the_public_function():
    """Importing the submodule handeye.refine first leaves handeye.refine the function."""
    loaded_after(
        "import sys\nimport handeye.refine\nfrom handeye import refine\n"
        "assert callable(refine) and refine is handeye.refine\n"
        "assert refine is sys.modules['handeye.refine'].refine"
    )
