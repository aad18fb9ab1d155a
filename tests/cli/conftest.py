"""Fixtures of the CLI tests."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import pytest

from handeye.cli.main import main


@pytest.fixture(scope="session")
def demo_eye_to_hand(tmp_path_factory) -> tuple[int, Path, str]:
    """``(exit code, output folder, stdout)`` of ``handeye demo --setup eye_to_hand --views 5
    --quiet``, run once a session for the tests that read it (they must not modify the folder)."""
    out = tmp_path_factory.mktemp("demo_eye_to_hand") / "demo"
    stdout = io.StringIO()
    args = ["demo", "--out", str(out), "--quiet", "--setup", "eye_to_hand", "--views", "5"]
    with contextlib.redirect_stdout(stdout):
        code = main(args)
    return code, out, stdout.getvalue()
