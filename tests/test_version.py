"""The version is written once, in pyproject.toml, and read from the installed metadata."""

from __future__ import annotations

import importlib.metadata

import handeye
from handeye._version import __version__


def test_version_is_the_installed_distributions():
    """handeye._version.__version__ is the version importlib.metadata reports for handeye."""
    assert __version__ == importlib.metadata.version("handeye")


def test_package_reports_the_same_version():
    """handeye.__version__ is the same single-sourced version."""
    assert handeye.__version__ == __version__
