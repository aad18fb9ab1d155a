"""Resource limits on untrusted input, each stated once: pixels per image, views per calibration.

A hostile or mistaken input can otherwise exhaust memory or time before anything fails: three
20000 x 20000 PNGs of 1.2 MB on disk decode to 1.2 GB and took 19.5 GB through detection; 10^5
views did not finish a calibration in 250 s. Each limit is checked before any work, and its
error (:class:`~handeye.errors.ResourceLimitError`) names the input, its size, the limit and how
to raise it: the command line's ``--max-image-pixels`` / ``--max-views``, or in Python
``with handeye.limits.raised_limits(image_pixels=..., views=...):`` around the call (the limits
hold in that thread or task only, for every function that reads images or takes views).

- :data:`MAX_IMAGE_PIXELS`: the largest machine-vision sensors in use have about 151 MP (Sony
  IMX411, 14192 x 10640; Phase One's 150 MP backs); 200 MP leaves room above them. One such
  image decodes to 200 MB of grey (600 MB of colour before the conversion) and detection's
  working images take several times that per worker process; the 400 MP of a 20000 x 20000
  bomb are refused. The size is read from the file's header (:mod:`handeye.io.image_header`)
  before any decoder runs.
- :data:`MAX_VIEWS`: real calibrations have tens of views, a long recorded stream a few
  hundred to a few thousand after ``--every``. At 5000 views the whole ``handeye calibrate``
  (every closed form, refiners, held-out folds, bootstrap, report) took 2 min 24 s and 0.5 GB
  on two shared cores, :func:`handeye.calibrate` 12 s (``docs/formats.md``); 10^5 views did not
  finish in 250 s.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar

from handeye.errors import InvalidArgumentError, ResourceLimitError

__all__ = [
    "MAX_IMAGE_PIXELS",
    "MAX_VIEWS",
    "check_image_pixels",
    "check_view_count",
    "max_image_pixels",
    "max_views",
    "raised_limits",
]

#: Largest image decoded, pixels (width * height); see the module docstring.
MAX_IMAGE_PIXELS = 200_000_000

#: Most views one calibration takes; see the module docstring.
MAX_VIEWS = 5000

_image_pixels: ContextVar[int | None] = ContextVar("handeye_max_image_pixels", default=None)
_views: ContextVar[int | None] = ContextVar("handeye_max_views", default=None)


def max_image_pixels() -> int:
    """The pixel limit in force: :func:`raised_limits`' value, else :data:`MAX_IMAGE_PIXELS`."""
    value = _image_pixels.get()
    return MAX_IMAGE_PIXELS if value is None else value


def max_views() -> int:
    """The view limit in force: :func:`raised_limits`' value, else :data:`MAX_VIEWS`."""
    value = _views.get()
    return MAX_VIEWS if value is None else value


@contextmanager
def raised_limits(*, image_pixels: int | None = None, views: int | None = None) -> Iterator[None]:
    """Set the pixel limit (pixels per image) and the view limit (views per calibration) for the
    code run inside the ``with`` block; None keeps a limit as it is.

    Raises
    ------
    InvalidArgumentError
        A limit that is not an integer >= 1.
    """
    for name, value in (("image_pixels", image_pixels), ("views", views)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int)):
            raise InvalidArgumentError(f"{name}: expected an integer >= 1, got {value!r}")
        if value is not None and value < 1:
            raise InvalidArgumentError(f"{name}: expected an integer >= 1, got {value}")
    tokens = (
        None if image_pixels is None else _image_pixels.set(image_pixels),
        None if views is None else _views.set(views),
    )
    try:
        yield
    finally:
        if tokens[1] is not None:
            _views.reset(tokens[1])
        if tokens[0] is not None:
            _image_pixels.reset(tokens[0])


def check_image_pixels(name: str, width: int, height: int) -> None:
    """Refuse an image of ``width`` x ``height`` pixels over :func:`max_image_pixels`, before it
    is decoded; ``name`` (a file or a topic) is named in the message."""
    limit = max_image_pixels()
    if width * height > limit:
        raise ResourceLimitError(
            f"{name}: {width} x {height} = {width * height} pixels, more than the limit of "
            f"{limit} pixels per image; if the image is genuine, raise the limit with "
            "--max-image-pixels N (Python: handeye.limits.raised_limits(image_pixels=N))"
        )


def check_view_count(n: int, where: str) -> None:
    """Refuse ``n`` views over :func:`max_views` before any work; ``where`` names the input."""
    limit = max_views()
    if n > limit:
        raise ResourceLimitError(
            f"{where}: {n} views, more than the limit of {limit} per calibration; keep fewer "
            "(e.g. --every K), or raise the limit with --max-views N (Python: "
            "handeye.limits.raised_limits(views=N))"
        )
