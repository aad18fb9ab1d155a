"""Exceptions and warnings of ``handeye``.

Every error the library raises on bad input is a :class:`HandEyeError`; subclasses keep the
built-in meaning where one exists (``InvalidPoseError`` and ``InvalidArgumentError`` are also
``ValueError``), so ``except ValueError`` in user code keeps working. The CLI prints a
``HandEyeError`` as one line and exits with code 1.
"""

from __future__ import annotations

from collections.abc import Iterable

#: Items a message lists before it says "... and N more" (:func:`listing`).
LISTED_ITEMS = 5


class HandEyeError(Exception):
    """Root of every error raised by ``handeye`` on bad input or an unsolvable problem."""


class InvalidPoseError(HandEyeError, ValueError):
    """A pose or a stack of poses has the wrong shape, is not finite or is not rigid."""


class InvalidArgumentError(HandEyeError, ValueError):
    """An argument other than a pose is malformed: a name, a number out of range, an option."""


class DegenerateMotionError(HandEyeError, ValueError):
    """The robot motions do not determine the hand-eye transform (small or parallel rotations)."""


class DetectionError(HandEyeError):
    """A calibration target could not be found, or was found ambiguously, in an image."""


class DatasetError(HandEyeError):
    """A data set on disk is missing files or has malformed contents."""


class ResultFileError(HandEyeError):
    """A saved result (``result.json``) is missing, malformed or of an unknown format version."""


class MissingDependencyError(HandEyeError, ImportError):
    """An optional feature's package is not installed; the message names the extra to install."""


class ResourceLimitError(HandEyeError, ValueError):
    """An input exceeds a resource limit of :mod:`handeye.limits` (pixels per image, views);
    the message names the input, its size, the limit and how to raise it."""


def listing(items: Iterable[object], most: int = LISTED_ITEMS, sep: str = ", ") -> str:
    """The first ``most`` of ``items`` joined by ``sep``, then ``... and N more`` when there are
    more: the one way a message lists views, files, rows or keys, so none grows with its input."""
    shown: list[str] = []
    rest = 0
    for item in items:
        if len(shown) < most:
            shown.append(str(item))
        else:
            rest += 1
    return sep.join(shown) + (f"{sep}... and {rest} more" if rest else "")


class HandEyeWarning(UserWarning):
    """A soft problem in the input: few views, small rotations, units that look like mm."""


class ScaleWarning(HandEyeWarning):
    """The camera translations fit the robot motions far better after one common factor: a
    board size, a unit or a structure-from-motion scale is off. The pipeline checks it once on
    the chosen X and reports it itself (its verdict cannot hold such an error)."""


class ResultCheckWarning(HandEyeWarning):
    """A calibration's own result looks wrong: views whose residuals stand out, or an X that
    cannot be the setup's (a pose table inverted?). The pipeline runs the same checks with the
    user's settings and reports them itself."""
