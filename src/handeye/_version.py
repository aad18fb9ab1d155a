"""The installed distribution's version, written only in ``pyproject.toml``.

A source tree on ``PYTHONPATH`` without an installed distribution reports ``"0+unknown"``.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("handeye")
except PackageNotFoundError:  # pragma: no cover - only outside an installation
    __version__ = "0+unknown"

__all__ = ["__version__"]
