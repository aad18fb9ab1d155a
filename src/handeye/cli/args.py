"""The grammar every subcommand shares: poses typed on the command line, the setup option and
the help's format.

- A pose is ``x y z qx qy qz qw``: seven arguments, metres and a unit quaternion in ROS's order
  (x, y, z, w), as ``static_transform_publisher`` takes them; ``--quat-order wxyz`` reads every
  pose option of the
  command scalar first instead (the order of :mod:`scipy.spatial.transform` with
  ``scalar_first=True``, and of this package's own API).
- ``--setup`` takes ``eye_in_hand`` and ``eye_to_hand``, and easy_handeye's names of them
  (``eye_on_hand``, ``eye_on_base``; :data:`handeye.setup.SETUP_ALIASES`).
- ``--help`` is plain text: the docstring markup of the descriptions (````code````,
  ``:mod:`x```) is dropped, and every option with a default says it.
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Sequence
from typing import Any

from handeye.errors import InvalidArgumentError
from handeye.setup import SETUP_ALIASES, Setup

__all__ = [
    "QUAT_ORDERS",
    "HelpFormatter",
    "add_pose_argument",
    "add_quat_order_argument",
    "add_setup_argument",
    "pose_from_text",
    "use_help_formatter",
]

#: The quaternion orders ``--quat-order`` takes; the first is the default (ROS's).
QUAT_ORDERS = ("xyzw", "wxyz")


def add_quat_order_argument(p: argparse.ArgumentParser | Any) -> None:
    """``--quat-order``: the quaternion order of the command's pose options."""
    p.add_argument(
        "--quat-order",
        choices=QUAT_ORDERS,
        default=QUAT_ORDERS[0],
        help="the order of the quaternions typed in pose options: x y z w (ROS's, default) or "
        "w x y z (scalar first)",
    )


def add_pose_argument(p: argparse.ArgumentParser | Any, flag: str, help: str) -> None:
    """A pose option: seven numbers, read by :func:`pose_from_text` once ``--quat-order`` is
    known."""
    p.add_argument(
        flag, nargs=7, default=None, metavar=("X", "Y", "Z", "QX", "QY", "QZ", "QW"), help=help
    )


def pose_from_text(values: Sequence[str] | None, order: str, option: str) -> Any:
    """The pose (4, 4), metres, of a pose option's words (None: None).

    Raises
    ------
    InvalidArgumentError
        Not seven finite numbers, or a quaternion whose norm is off 1 by more than the readers'
        :data:`~handeye.io.poses.QUAT_NORM_TOL` (within it, it is normalised); the message
        names the option and the number.
    """
    if values is None:
        return None
    import numpy as np

    from handeye.geometry.se3 import make_transform
    from handeye.geometry.so3 import matrix_from_quat_wxyz
    from handeye.io.poses import QUAT_NORM_TOL, parse_number

    words = list(values)
    quat = ("qx", "qy", "qz", "qw") if order == "xyzw" else ("qw", "qx", "qy", "qz")
    names = ("x", "y", "z", *quat)
    if len(words) != 7:
        raise InvalidArgumentError(
            f"{option}: expected 7 numbers '{' '.join(names)}' (metres, --quat-order "
            f"{order}), got {len(words)}"
        )
    v = np.empty(7)
    for k, (name, word) in enumerate(zip(names, words, strict=True)):
        try:
            v[k] = parse_number(word)
        except ValueError:
            v[k] = np.nan
        if not np.isfinite(v[k]):
            raise InvalidArgumentError(f"{option}: {name.upper()} = {word} is not a finite number")
    q = v[3:] if order == "wxyz" else np.r_[v[6], v[3:6]]
    n = float(np.linalg.norm(q))
    if not abs(n - 1.0) <= QUAT_NORM_TOL:
        raise InvalidArgumentError(
            f"{option}: the quaternion has norm {n:.6g}, not 1 within {QUAT_NORM_TOL:g}: give "
            f"{' '.join(names)} (--quat-order {order})"
        )
    return make_transform(matrix_from_quat_wxyz(q / n), v[:3])


def _setup(text: str) -> str:
    """The setup's value (a plain string, as YAML and JSON writers take it)."""
    try:
        return Setup.from_name(text).value
    except InvalidArgumentError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--setup: ")) from None


def add_setup_argument(
    p: argparse.ArgumentParser | Any, default: str | None, help: str, extra: tuple[str, ...] = ()
) -> None:
    """``--setup``: a :class:`~handeye.setup.Setup`'s value (given as it, as easy_handeye's name
    of it, or as one of the ``extra`` words the command takes, e.g. ``both``)."""
    names = [s.value for s in Setup]
    p.add_argument(
        "--setup",
        type=lambda t: t if t in extra else _setup(t),
        # The aliases are converted before the choices are checked; listed for completion.
        choices=[*names, *SETUP_ALIASES, *extra],
        default=default,
        metavar="{" + ",".join([*names, *extra]) + "}",
        help=f"{help} (also easy_handeye's {' / '.join(SETUP_ALIASES)})",
    )


#: Docstring markup dropped from help texts: ``:role:`~a.b``` (the last part with ``~``), and
#: double backquotes.
_ROLE = re.compile(r":[a-z]+:`(~?)([^`]+)`")
_LITERAL = re.compile(r"``([^`]+)``")


def _plain(text: str) -> str:
    text = _ROLE.sub(lambda m: m.group(2).rsplit(".", 1)[-1] if m.group(1) else m.group(2), text)
    return _LITERAL.sub(r"\1", text)


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Plain-text help: descriptions as written but without docstring markup, option help with
    its default said (unless the help says it already, or there is none to say)."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        return super()._fill_text(_plain(text), width, indent)

    def _get_help_string(self, action: argparse.Action) -> str:
        text = _plain(action.help or "")
        default = action.default
        if (
            "default" in text
            or "%(default)" in text
            or default in (None, False, argparse.SUPPRESS, [], ())
            or action.nargs == 0
        ):
            return text
        shown = " ".join(map(str, default)) if isinstance(default, list | tuple) else default
        return f"{text} (default {str(shown).replace('%', '%%')})"


def use_help_formatter(parser: argparse.ArgumentParser) -> None:
    """Give ``parser`` and every subcommand's parser under it :class:`HelpFormatter`."""
    parser.formatter_class = HelpFormatter
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                use_help_formatter(sub)
