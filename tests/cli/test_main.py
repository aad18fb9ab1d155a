"""The CLI entry point: exit codes, one-line errors, help."""

from __future__ import annotations

import subprocess
import sys

import pytest

from handeye.cli.main import main


def test_help_in_a_subprocess():
    """`python -m handeye --help` works and lists the subcommands."""
    out = subprocess.run(
        [sys.executable, "-m", "handeye", "--help"], capture_output=True, text=True, check=True
    )
    assert "demo" in out.stdout and "usage: handeye" in out.stdout


def test_help_imports_no_numerical_library():
    """Building the parser for --help loads no numpy, scipy, OpenCV or matplotlib."""
    code = (
        "import sys\nfrom handeye.cli.main import build_parser\nbuild_parser()\n"
        "print(' '.join(m for m in sys.modules if m.split('.')[0] in "
        "('numpy', 'scipy', 'cv2', 'matplotlib')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == []


def test_no_command_prints_help(capsys):
    """Without a subcommand the CLI prints help and exits with 2."""
    assert main([]) == 2
    assert "usage: handeye" in capsys.readouterr().out


@pytest.mark.slow
def test_demo_runs_and_prints_every_method(demo_eye_to_hand):
    """`handeye demo` on a small capture prints a row per method with finite errors."""
    code, _, out = demo_eye_to_hand
    assert code == 0
    for name in ("tsai", "park", "horaud", "andreff", "daniilidis", "shah", "li"):
        assert f"\n{name} " in out
    assert "T_base_cam" in out and "nan" not in out


def test_handeye_error_is_one_line_with_exit_code_1(capsys):
    """A HandEyeError becomes one line on stderr and exit code 1."""
    assert main(["demo", "--views", "2"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "need at least 3 views" in err
