"""The public API of ``handeye``: every exported name importable, imported only on first use."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

import handeye

HEAVY = ("numpy", "scipy", "cv2", "matplotlib", "rosbags")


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
    """`import handeye` imports only the errors module: no numpy, scipy, OpenCV, matplotlib or
    rosbags."""
    loaded = loaded_after("import handeye")
    assert not loaded & set(HEAVY)
    assert {m for m in loaded if m.startswith("handeye")} == {"handeye", "handeye.errors"}


def test_refine_is_the_package_and_still_callable_for_one_release():
    """``handeye.refine`` is the refinement package (``import handeye.refine as hr`` reaches its
    names); called as the old function it warns and runs :func:`handeye.refine_x`."""
    loaded_after(
        "import warnings\nimport handeye.refine as hr\nimport handeye\n"
        "assert callable(hr.run_refiner) and hr is handeye.refine\n"
        "assert handeye.refine_x is hr.refine_x\n"
        "with warnings.catch_warnings(record=True) as w:\n"
        "    warnings.simplefilter('always')\n"
        "    assert hr.refine is hr.refine_x\n"
        "assert w and issubclass(w[0].category, DeprecationWarning)"
    )


def test_moved_modules_import_from_their_old_names_with_a_warning():
    """A module moved in 0.2 imports from its old name as the same module object, with a
    DeprecationWarning that names the new one; its own __spec__ is kept."""
    import warnings

    from handeye import _MOVED_MODULES

    for old, new in _MOVED_MODULES.items():
        sys.modules.pop(old, None)
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            module = importlib.import_module(old)
        assert module is importlib.import_module(new) and module.__spec__.name == new
        assert any(issubclass(x.category, DeprecationWarning) and new in str(x.message) for x in w)
