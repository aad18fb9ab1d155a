"""``--max-image-pixels`` and ``--max-views``: the command line's hold on
:mod:`handeye.limits`, declared here once for every subcommand that reads images or views."""

from __future__ import annotations

import argparse
from collections.abc import Iterator
from contextlib import contextmanager

from handeye.limits import MAX_IMAGE_PIXELS, MAX_VIEWS

__all__ = ["add_limit_arguments", "limits_of"]


def add_limit_arguments(p: argparse.ArgumentParser, views: bool = True) -> None:
    """Add ``--max-image-pixels`` (and, with ``views``, ``--max-views``) to ``p``."""
    p.add_argument(
        "--max-image-pixels",
        type=int,
        default=None,
        metavar="N",
        help=f"refuse images of more than N pixels, read from their header before decoding "
        f"(default {MAX_IMAGE_PIXELS}: above the largest machine-vision sensors)",
    )
    if views:
        p.add_argument(
            "--max-views",
            type=int,
            default=None,
            metavar="N",
            help=f"refuse data sets of more than N views before any work (default {MAX_VIEWS})",
        )


@contextmanager
def limits_of(args: argparse.Namespace) -> Iterator[None]:
    """The limits the command line gave, checked (an integer >= 1, else InvalidArgumentError
    naming the option), in force while its command runs."""
    from handeye.errors import InvalidArgumentError
    from handeye.limits import raised_limits

    given = {}
    for option, key in (("--max-image-pixels", "image_pixels"), ("--max-views", "views")):
        value = getattr(args, option[2:].replace("-", "_"), None)
        if value is not None and value < 1:
            raise InvalidArgumentError(f"{option}: expected an integer >= 1, got {value}")
        given[key] = value
    with raised_limits(**given):
        yield
