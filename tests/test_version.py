"""The version is written once, in pyproject.toml, and read from the installed metadata."""

from __future__ import annotations

import importlib.metadata

import pytest

import handeye
from handeye._version import __version__
from handeye.cli.main import main


def test_version_is_the_installed_distributions():
    """handeye._version.__version__ is the version importlib.metadata reports for handeye."""
    assert __version__ == importlib.metadata.version("handeye")


def test_package_reports_the_same_version():
    """handeye.__version__ is the same single-sourced version."""
    assert handeye.__version__ == __version__


def test_cli_prints_the_version(capsys):
    """`handeye --version` prints "handeye VERSION" on stdout and exits with 0."""
    with pytest.raises(SystemExit) as exit_info:
        main(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out == f"handeye {__version__}\n"
