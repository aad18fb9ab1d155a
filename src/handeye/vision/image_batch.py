"""Every image of a run read once and detected, over the cores, through the detection cache.

:func:`detect_images` gives, per image file and in file order, the
:class:`~handeye.vision.detect.Detection` (or why the file is unreadable) and a small grayscale
preview for the report's thumbnail (:data:`PREVIEW_WIDTH` pixels wide at most): each file's bytes
are read once (in this process), hashed for the cache (:mod:`handeye.vision.detection_cache`)
and, on a miss, sent to a worker that decodes it once and detects. A run whose images are all
in the cache starts no worker. At most two images per worker are in flight, and nothing larger
than a preview travels back, so memory stays bounded whatever the number of images.

Parallelism: ``jobs`` worker processes (default: every core this process may run on, at most one
per image) started by ``spawn`` (safe whatever threads the caller runs); each worker runs OpenCV
on one thread, and the BLAS libraries get one thread through ``OMP_NUM_THREADS``,
``OPENBLAS_NUM_THREADS`` and ``MKL_NUM_THREADS`` (set for the workers unless the user exported
them, as ``handeye`` itself sets them; see :mod:`handeye.cli.main`). With the default ``jobs``
(None or 0) the first image to detect is detected here and timed, and the process pool starts
only when the images left would take longer than :data:`POOL_START_S` more in this process than
in the pool (a worker takes about a second to start: a few dozen small images are detected
faster without one); otherwise the images left are detected over as many threads of this
process (decoding and detection are OpenCV's, which releases the GIL). A ``jobs`` above 1
always starts the process pool; ``jobs=1`` runs in this thread alone.
The results are the same bit for bit whichever runs them. A pool that breaks (a worker killed, a
script without an ``if __name__ == "__main__":`` guard) is not fatal: the images it did not
finish are detected in this process, with a warning.
"""

from __future__ import annotations

import multiprocessing
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from handeye.errors import DatasetError, HandEyeWarning
from handeye.io.image_header import check_image_header, image_size
from handeye.limits import check_image_pixels
from handeye.parallel import available_cores, check_jobs, one_blas_thread
from handeye.vision.detect import Detection, detect
from handeye.vision.detection_cache import DetectionCache
from handeye.vision.targets import Target

__all__ = ["PREVIEW_WIDTH", "ImageResult", "available_cores", "detect_images", "preview_of"]

#: Width of the previews kept for the report's thumbnails, pixels (narrower images are kept whole).
PREVIEW_WIDTH = 320

#: What starting the workers costs (spawn and imports, about a second each, in parallel),
#: seconds: with the default ``jobs`` the process pool starts only when it saves more than
#: this over detecting in this process (threads are used otherwise).
POOL_START_S = 1.0


@dataclass(frozen=True, eq=False)
class ImageResult:
    """One image file's outcome.

    Attributes
    ----------
    detection : Detection or None
        The target found (or why not); None when the file cannot be read.
    unreadable : str
        Why the file cannot be read (``"<path>: unreadable image (...)"``), else empty.
    preview : ndarray, shape (h, w), uint8, or None
        The image scaled to :data:`PREVIEW_WIDTH` pixels wide (INTER_AREA), None when
        unreadable; marks in full-image pixels scale by ``w / detection.image_size[0]``.
    cached : bool
        Whether the detection came from the cache.
    """

    detection: Detection | None
    unreadable: str = ""
    preview: np.ndarray | None = None
    cached: bool = False


def preview_of(gray: np.ndarray, width: int = PREVIEW_WIDTH) -> np.ndarray:
    """``gray`` scaled to ``width`` pixels wide (a narrower image is kept whole), shape (h, w),
    uint8: the size and interpolation :func:`handeye.vision.imageio.thumbnail_jpeg` uses, so a
    thumbnail of that width drawn on the preview equals one drawn on the full image."""
    h, w = gray.shape[:2]
    if w <= width:
        return np.ascontiguousarray(gray, dtype=np.uint8).copy()
    s = width / float(w)
    return cv2.resize(gray, (width, max(1, round(h * s))), interpolation=cv2.INTER_AREA)


def detect_images(
    files: Sequence[str | Path],
    target: Target,
    options: Mapping[str, Any] | None = None,
    *,
    jobs: int | None = None,
    cache: DetectionCache | None = None,
    progress: Callable[[int, int, str], None] | None = None,
) -> list[ImageResult]:
    """Read, detect and preview every image, in file order (see the module docstring).

    Parameters
    ----------
    files : sequence of path
        The image files.
    target : Target
        What to detect.
    options : mapping, optional
        Keyword arguments of :func:`handeye.vision.detect.detect` (``min_points``,
        ``blob_params``, ``aruco_params``).
    jobs : int, optional
        Worker processes; None or 0: every core (:func:`available_cores`); 1: this process.
    cache : DetectionCache, optional
        Where detections are looked up and stored by content; None: no cache.
    progress : callable, optional
        ``progress(k, n, file)`` as each image is done, ``k`` = images done so far (1..n), in
        the order they finish.

    Returns
    -------
    list of ImageResult
        One per file, in the order of ``files``; a file whose header's size cannot be read is
        unreadable (:func:`handeye.io.image_header.check_image_header`), never decoded.

    Raises
    ------
    ResourceLimitError
        An image of more pixels than :func:`handeye.limits.max_image_pixels`, from its header,
        before any image is decoded.
    """
    paths = [str(f) for f in files]
    opts = dict(options or {})
    jobs_n = check_jobs(jobs)
    _check_pixels(paths)
    context = None if cache is None else DetectionCache.context(target, opts, PREVIEW_WIDTH)
    task = _Task(target, opts, cache)
    results: list[ImageResult | None] = [None] * len(paths)
    done = 0

    def finish(i: int, r: ImageResult) -> None:
        nonlocal done
        results[i] = r
        done += 1
        if progress is not None:
            progress(done, len(paths), paths[i])

    runner = _Runner(task, finish, auto=jobs is None or jobs == 0)
    try:
        for i, p in enumerate(paths):
            data, unreadable = _read_bytes(p)
            if data is None:
                finish(i, ImageResult(None, unreadable))
                continue
            key = None
            if cache is not None and context is not None:
                key = DetectionCache.key(context, data)
                hit = cache.load(key, p)
                if hit is not None:
                    finish(i, ImageResult(hit.detection, preview=hit.preview, cached=True))
                    continue
            # the pool is sized when the first image to detect appears
            runner.put(i, p, data, key, min(jobs_n, len(paths) - i), len(paths) - i - 1)
        runner.drain()
    finally:
        runner.close()
    if cache is not None and any(r is not None and not r.cached for r in results):
        cache.evict()
    return [r for r in results if r is not None]


@dataclass(frozen=True)
class _Task:
    """What every image of a run is detected with (sent to the workers with each image)."""

    target: Target
    options: dict[str, Any]
    cache: DetectionCache | None

    def __call__(self, path: str, data: bytes, key: str | None) -> ImageResult:
        """Decode ``data`` (the bytes of ``path``), detect, preview, store under ``key``."""
        try:  # imdecode asserts on empty bytes where imread returns None
            gray = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_GRAYSCALE)
        except cv2.error:
            gray = None
        if gray is None:
            return ImageResult(None, f"{path}: unreadable image (OpenCV cannot decode it)")
        det = detect(gray, self.target, name=path, **self.options)
        preview = preview_of(gray)
        if self.cache is not None and key is not None:
            self.cache.store(key, det, preview)
        return ImageResult(det, preview=preview)


def _check_pixels(paths: list[str]) -> None:
    """Refuse, before any image is decoded, one whose header states more pixels than the limit
    (the headers that cannot be read make their image unreadable later, in :func:`_read_bytes`)."""
    for p in paths:
        size = image_size(p) if Path(p).is_file() else None
        if size is not None:
            check_image_pixels(p, *size)


def _read_bytes(path: str) -> tuple[bytes | None, str]:
    """The file's bytes once their header's size is within the limit, or None and why they
    cannot be read (the messages of :func:`handeye.vision.detect.read_image`)."""
    p = Path(path)
    if not p.is_file():
        return None, f"{p}: unreadable image (no such file)"
    try:
        data = p.read_bytes()
    except OSError as exc:
        return None, f"{p}: unreadable image ({exc.strerror or exc})"
    try:
        check_image_header(data, str(p))
    except DatasetError as exc:
        return None, str(exc)
    return data, ""


def _run(task: _Task, path: str, data: bytes, key: str | None) -> ImageResult:
    """A worker's job: one image."""
    return task(path, data, key)


def _init_worker() -> None:
    """Each worker runs OpenCV on one thread: the pool already uses every core."""
    cv2.setNumThreads(1)


class _Runner:
    """Detects the images it is given: in this process (alone, or over threads), or in a pool
    of worker processes started on the first image, at most two images per worker in flight.
    A process pool that breaks leaves its unfinished images to this process, with a warning."""

    def __init__(
        self, task: _Task, finish: Callable[[int, ImageResult], None], auto: bool
    ) -> None:
        self.task, self.finish = task, finish
        self.pool: Any = None
        self.workers = 0
        # auto: time the first image here and start processes only if they repay their start
        self.probe = auto
        self.threads = False  # the probe found processes too dear: threads of this process
        self.serial = False  # a process pool broke: this thread alone
        self.in_flight: dict[Any, tuple[int, str, bytes, str | None]] = {}

    def put(
        self, i: int, path: str, data: bytes, key: str | None, workers: int, after: int
    ) -> None:
        """Detect image ``i`` now (one worker) or in the pool (started with ``workers``);
        ``after``: how many images may follow."""
        if self.probe and workers > 1:
            self.probe = False
            t0 = time.perf_counter()
            self.finish(i, self.task(path, data, key))
            saved = after * (time.perf_counter() - t0) * (1.0 - 1.0 / workers)
            self.threads = saved <= POOL_START_S  # a process pool would not repay its start
            return
        if self.pool is None and not self.serial and workers > 1:
            self._start(workers)
        if self.pool is None:
            self.finish(i, self.task(path, data, key))
            return
        while len(self.in_flight) >= 2 * self.workers and self.pool is not None:
            self._collect()
        if self.pool is None:  # broke while waiting
            self.finish(i, self.task(path, data, key))
            return
        # Worker processes start as images are submitted: under the one-thread variables (not
        # for threads, which start no interpreter and would only see the environment change).
        with nullcontext() if self.threads else one_blas_thread():
            fut = self.pool.submit(_run, self.task, path, data, key)
        self.in_flight[fut] = (i, path, data, key)

    def _start(self, workers: int) -> None:
        """Start the pool: threads after a probe, else spawned processes.

        Threads cost nothing to start and OpenCV's decoders and detectors, where detection
        spends its time, release the GIL. OpenCV's own thread pool serves one parallel region
        at a time (a concurrent caller runs its region alone), so the threads do not multiply
        OpenCV's threads; ``cv2.setNumThreads`` is process-wide, so it is left as it is.
        """
        from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

        if self.threads:
            self.pool = ThreadPoolExecutor(workers)
        else:
            ctx = multiprocessing.get_context("spawn")
            self.pool = ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init_worker)
        self.workers = workers

    def drain(self) -> None:
        """Wait for every image in flight."""
        while self.in_flight and self.pool is not None:
            self._collect()

    def _collect(self) -> None:
        """Finish the images done (waiting for one); on a broken pool, detect the images in
        flight here."""
        from concurrent.futures import FIRST_COMPLETED, wait
        from concurrent.futures.process import BrokenProcessPool

        done, _ = wait(self.in_flight, return_when=FIRST_COMPLETED)
        try:
            for fut in done:
                result = fut.result()
                i = self.in_flight.pop(fut)[0]
                self.finish(i, result)
        except BrokenProcessPool as exc:
            warnings.warn(
                f"parallel detection stopped ({exc}); detecting the images left in this process",
                HandEyeWarning,
                stacklevel=5,
            )
            self.close()
            self.serial = True
            left, self.in_flight = self.in_flight, {}
            for i, path, data, key in sorted(left.values(), key=lambda v: v[0]):
                self.finish(i, self.task(path, data, key))

    def close(self) -> None:
        """Stop the pool (its unfinished images cancelled)."""
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)
            self.pool = None
