"""Images read once and detected in parallel or in this process, through the detection cache."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from render import centred_pose, render

import handeye.vision.image_batch as image_batch
from handeye.errors import InvalidArgumentError
from handeye.vision import Chessboard, DetectionCache, detect, detect_views
from handeye.vision.detection_cache import default_cache_dir
from handeye.vision.image_batch import PREVIEW_WIDTH, check_jobs, detect_images, preview_of

BOARD = Chessboard(6, 9, 0.03)
POSES = [(10, -10, 0), (-15, 10, 20), (20, 15, 40), (-10, -20, 60), (15, 5, 80)]


@pytest.fixture
def image_files(tmp_path, K_synth):
    """Five rendered chessboard views, a blank image, an undecodable, an empty and a missing
    file."""
    files = []
    for k, (rx, ry, rz) in enumerate(POSES):
        f = tmp_path / f"view{k}.png"
        cv2.imwrite(str(f), render(BOARD, centred_pose(BOARD, rx, ry, rz, 0.6), K_synth))
        files.append(f)
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((600, 800), 255, np.uint8))
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not an image")
    empty = tmp_path / "empty.png"
    empty.write_bytes(b"")
    return [*files, blank, bad, empty, tmp_path / "missing.png"]


def _same_image_results(a, b) -> None:
    """Two lists of ImageResult hold the same detections and previews, bit for bit."""
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x.unreadable == y.unreadable
        assert (x.detection is None) == (y.detection is None)
        assert (x.preview is None) == (y.preview is None)
        if x.preview is not None:
            assert x.preview.dtype == y.preview.dtype and np.array_equal(x.preview, y.preview)
        if x.detection is None:
            continue
        dx, dy = x.detection, y.detection
        for f in ("name", "success", "reason", "image_size", "n_orientations", "note"):
            assert getattr(dx, f) == getattr(dy, f), f
        for f in ("ids", "uv", "object_points"):
            u, v = getattr(dx, f), getattr(dy, f)
            assert u.dtype == v.dtype and u.shape == v.shape and u.tobytes() == v.tobytes(), f


def _counting_detector(monkeypatch) -> list[str]:
    """Replace the detector the batch calls by one that counts its calls (names)."""
    calls: list[str] = []

    def counted(image, target, **kwargs):
        calls.append(kwargs.get("name"))
        return detect(image, target, **kwargs)

    monkeypatch.setattr(image_batch, "detect", counted)
    return calls


def test_serial_batch_matches_detect_on_each_file(image_files):
    """jobs=1: each readable file's detection equals detect on the file; unreadable files say
    why (read_image's messages); previews are PREVIEW_WIDTH wide, uint8."""
    res = detect_images(image_files, BOARD, jobs=1)
    assert len(res) == len(image_files)
    for f, r in zip(image_files[:6], res, strict=False):
        d = detect(f, BOARD, name=str(f))
        assert r.detection is not None and r.detection.success == d.success
        assert np.array_equal(r.detection.uv, d.uv) and r.detection.reason == d.reason
        assert r.preview.dtype == np.uint8 and r.preview.shape == (240, PREVIEW_WIDTH)
        assert not r.cached
    assert not res[5].detection.success  # blank
    assert res[6].detection is None and "unreadable image (not a PNG, JPEG" in res[6].unreadable
    assert res[7].detection is None and "unreadable image (not a PNG, JPEG" in res[7].unreadable
    assert res[8].detection is None and "no such file" in res[8].unreadable


def test_preview_of_keeps_narrow_images_whole():
    """An image narrower than the preview width is kept as it is (a copy)."""
    img = np.arange(200 * 100, dtype=np.uint8).reshape(100, 200)
    p = preview_of(img)
    assert p.shape == img.shape and np.array_equal(p, img) and p is not img
    assert preview_of(np.zeros((480, 640), np.uint8)).shape == (240, 320)


def test_jobs_are_checked():
    """jobs: None and 0 mean every core; negative or non-integer values are refused."""
    assert check_jobs(None) == check_jobs(0) >= 1
    assert check_jobs(3) == 3
    for bad in (-1, 1.5, True):
        with pytest.raises(InvalidArgumentError, match="jobs: expected an int >= 1"):
            check_jobs(bad)


def test_a_small_set_is_detected_over_threads_not_processes(image_files, monkeypatch):
    """With the default jobs, images too few to repay worker processes are detected over
    threads of this process (no process pool started), equal to the serial run bit for bit."""
    import concurrent.futures
    import threading

    serial = detect_images(image_files, BOARD, jobs=1)
    threads: set[int] = set()

    def counted(image, target, **kwargs):
        threads.add(threading.get_ident())
        return detect(image, target, **kwargs)

    def no_processes(*args, **kwargs):
        raise AssertionError("a process pool was started")

    monkeypatch.setattr(image_batch, "detect", counted)
    monkeypatch.setattr(concurrent.futures, "ProcessPoolExecutor", no_processes)
    # the probe's decision, not the machine's load: processes never repay their start here
    monkeypatch.setattr(image_batch, "POOL_START_S", float("inf"))
    _same_image_results(serial, detect_images(image_files, BOARD))
    # the probe in this thread, then the pool's (none on one core)
    assert (len(threads) > 1) == (image_batch.available_cores() > 1)


@pytest.mark.slow  # starts a pool of worker processes
def test_parallel_equals_serial_bit_for_bit(image_files, K_synth):
    """Detected in a pool of 2 workers or in this process: the same detections, previews,
    kept views and poses, bit for bit; progress counts 1..n, once per image."""
    calls = []
    serial = detect_images(image_files, BOARD, jobs=1)
    pooled = detect_images(
        image_files, BOARD, jobs=2, progress=lambda k, n, f: calls.append((k, n, f))
    )
    _same_image_results(serial, pooled)
    assert [c[0] for c in calls] == list(range(1, len(image_files) + 1))
    assert sorted(c[2] for c in calls) == sorted(str(f) for f in image_files)
    a = detect_views(image_files, BOARD, K=K_synth, jobs=1)
    b = detect_views(image_files, BOARD, K=K_synth, jobs=2)
    assert np.array_equal(a.kept, b.kept) and a.skipped == b.skipped
    assert a.T_cam_target.tobytes() == b.T_cam_target.tobytes()
    assert a.reproj_rmse_px.tobytes() == b.reproj_rmse_px.tobytes()


@pytest.mark.slow  # starts a pool of worker processes
def test_parallel_run_fills_and_reads_the_cache(image_files, tmp_path):
    """Workers store what they detect; a serial rerun reads it all from the cache, equal."""
    cache = DetectionCache(tmp_path / "cache")
    first = detect_images(image_files, BOARD, jobs=2, cache=cache)
    again = detect_images(image_files, BOARD, jobs=1, cache=cache)
    _same_image_results(first, again)
    assert [r.cached for r in again] == [True] * 6 + [False] * 3  # unreadable: nothing cached


def test_cache_hit_does_not_detect(image_files, tmp_path, monkeypatch):
    """A rerun through the cache calls no detector and gives the same results bit for bit."""
    cache = DetectionCache(tmp_path / "cache")
    first = detect_images(image_files, BOARD, jobs=1, cache=cache)

    def refuse(*args, **kwargs):
        raise AssertionError("detected again")

    monkeypatch.setattr(image_batch, "detect", refuse)
    again = detect_images(image_files, BOARD, jobs=1, cache=cache)
    _same_image_results(first, again)
    assert all(r.cached for r in again[:6])


def test_cache_entry_serves_the_same_bytes_under_another_name(image_files, tmp_path, monkeypatch):
    """The key is the content: a copy of an image under another name is a hit, named as asked."""
    cache = DetectionCache(tmp_path / "cache")
    detect_images(image_files[:1], BOARD, jobs=1, cache=cache)
    copy = tmp_path / "copy.png"
    copy.write_bytes(image_files[0].read_bytes())
    calls = _counting_detector(monkeypatch)
    (r,) = detect_images([copy], BOARD, jobs=1, cache=cache)
    assert calls == [] and r.cached and r.detection.name == str(copy)


def test_cache_invalidated_by_target_options_and_content(
    image_files, tmp_path, K_synth, monkeypatch
):
    """Another target, other detect options or a changed file is detected again; the rest is
    still served from the cache."""
    cache = DetectionCache(tmp_path / "cache")
    files = image_files[:3]
    detect_images(files, BOARD, jobs=1, cache=cache)
    calls = _counting_detector(monkeypatch)
    detect_images(files, Chessboard(6, 9, 0.025), jobs=1, cache=cache)
    assert len(calls) == 3
    calls.clear()
    detect_images(files, BOARD, {"min_points": 6}, jobs=1, cache=cache)
    assert len(calls) == 3
    calls.clear()
    cv2.imwrite(str(files[1]), render(BOARD, centred_pose(BOARD, 0, 25, 10, 0.7), K_synth))
    res = detect_images(files, BOARD, jobs=1, cache=cache)
    assert calls == [str(files[1])]
    assert [r.cached for r in res] == [True, False, True]


def test_cache_invalidated_by_detector_version(image_files, tmp_path, monkeypatch):
    """Bumping DETECTOR_VERSION expires every entry."""
    import handeye.vision.detection_cache as detection_cache

    cache = DetectionCache(tmp_path / "cache")
    detect_images(image_files[:2], BOARD, jobs=1, cache=cache)
    monkeypatch.setattr(detection_cache, "DETECTOR_VERSION", "bumped")
    calls = _counting_detector(monkeypatch)
    detect_images(image_files[:2], BOARD, jobs=1, cache=cache)
    assert len(calls) == 2


@pytest.mark.parametrize("damage", ["garbage", "truncated", "empty", "other_key"])
def test_corrupt_cache_entry_is_ignored_and_replaced(image_files, tmp_path, monkeypatch, damage):
    """An entry that cannot be read, or holds another key's detection, is detected again
    (no error) and replaced by a good one."""
    cache = DetectionCache(tmp_path / "cache")
    first = detect_images(image_files[:2], BOARD, jobs=1, cache=cache)
    entries = sorted((tmp_path / "cache").glob("*.npz"))
    assert len(entries) == 2
    data = entries[0].read_bytes()
    if damage == "garbage":
        entries[0].write_bytes(b"\x00garbage" * 50)
    elif damage == "truncated":
        entries[0].write_bytes(data[: len(data) // 2])
    elif damage == "empty":
        entries[0].write_bytes(b"")
    else:
        entries[0].write_bytes(entries[1].read_bytes())
    calls = _counting_detector(monkeypatch)
    again = detect_images(image_files[:2], BOARD, jobs=1, cache=cache)
    _same_image_results(first, again)
    assert len(calls) == 1
    calls.clear()
    detect_images(image_files[:2], BOARD, jobs=1, cache=cache)
    assert calls == []  # replaced


def test_unwritable_cache_is_not_an_error(image_files, tmp_path):
    """A cache directory that cannot be created costs the next run its detections only."""
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    res = detect_images(image_files[:1], BOARD, jobs=1, cache=DetectionCache(blocker / "c"))
    assert res[0].detection.success


def test_eviction_keeps_the_cache_bounded(tmp_path):
    """Beyond max_entries the least recently used entries go, down to 90 %; stale temporary
    files are removed; below the bounds nothing is."""
    import os
    import time

    from handeye.vision.detect import Detection

    cache = DetectionCache(tmp_path, max_entries=10)
    det = Detection(name="x", success=False, reason="none", image_size=(8, 6))
    now = time.time()
    for k in range(12):
        assert cache.store(f"{k:064x}", det, np.zeros((6, 8), np.uint8))
        os.utime(tmp_path / f"{k:064x}.npz", (now - 100 + k, now - 100 + k))
    stale = tmp_path / ".x.tmp"
    stale.write_bytes(b"half")
    os.utime(stale, (now - 7200, now - 7200))
    assert cache.evict() == 3
    left = sorted(p.name for p in tmp_path.glob("*.npz"))
    assert left == [f"{k:064x}.npz" for k in range(3, 12)]
    assert not stale.exists()
    assert cache.evict() == 0
    big = DetectionCache(tmp_path, max_bytes=1)
    assert big.evict() == 9


def test_default_cache_dir(monkeypatch, tmp_path):
    """$HANDEYE_CACHE_DIR, else $XDG_CACHE_HOME/handeye/detections, else ~/.cache/...; the test
    session's own points at a temporary folder (tests/conftest.py), never the home."""
    from pathlib import Path

    assert not default_cache_dir().is_relative_to(Path.home() / ".cache")
    monkeypatch.setenv("HANDEYE_CACHE_DIR", str(tmp_path / "a"))
    assert default_cache_dir() == tmp_path / "a"
    monkeypatch.delenv("HANDEYE_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert default_cache_dir() == tmp_path / "xdg" / "handeye" / "detections"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert default_cache_dir() == tmp_path / "home" / ".cache" / "handeye" / "detections"


def test_view_set_keeps_every_detection_and_preview(image_files, K_synth):
    """detect_views keeps one detection (or None) and one preview per file, left out or not."""
    vs = detect_views(image_files, BOARD, K=K_synth, jobs=1)
    assert len(vs.found) == len(vs.previews) == len(image_files)
    assert [d is None for d in vs.found] == [False] * 6 + [True] * 3
    assert not vs.found[5].success and "no chessboard" in vs.found[5].reason
    assert all(p.shape == (240, PREVIEW_WIDTH) for p in vs.previews[:6])
    assert vs.previews[6] is None and vs.previews[7] is None and vs.previews[8] is None
