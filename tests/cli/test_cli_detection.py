"""handeye calibrate's detection: each image decoded once a run, --jobs, the cache, --no-cache."""

from __future__ import annotations

import shutil
from collections import Counter

import cv2
import pytest

from handeye.cli.main import main

#: A quick calibration of the demo's images (the detection is what these tests look at).
QUICK = ["--quiet", "--no-heldout", "--refiner", "lsq-pose"]


def _count_decodes(monkeypatch) -> Counter:
    """Count every image decode (cv2.imread, cv2.imdecode) in this process."""
    counts: Counter = Counter()
    for name in ("imread", "imdecode"):
        real = getattr(cv2, name)

        def counted(*args, _real=real, _name=name, **kwargs):
            counts[_name] += 1
            return _real(*args, **kwargs)

        monkeypatch.setattr(cv2, name, counted)
    return counts


@pytest.mark.slow
def test_each_image_is_decoded_once_and_a_rerun_none(demo_eye_to_hand, tmp_path, monkeypatch):
    """A whole `handeye calibrate` run (detection, size check, report thumbnails) decodes each
    image once; through the cache a rerun with other options decodes and detects none, and
    writes the same thumbnails; --no-cache detects again."""
    import handeye.vision.image_batch as image_batch

    _, demo, _ = demo_eye_to_hand
    ds = tmp_path / "ds"
    shutil.copytree(demo / "dataset", ds)
    n_images = len(list((ds / "images").glob("*.png")))
    monkeypatch.setenv("HANDEYE_CACHE_DIR", str(tmp_path / "cache"))
    counts = _count_decodes(monkeypatch)
    out1 = tmp_path / "o1"
    assert main(["calibrate", str(ds), "--out", str(out1), "--jobs", "1", *QUICK]) == 0
    assert sum(counts.values()) == n_images, counts
    assert len(list((tmp_path / "cache").glob("*.npz"))) == n_images

    def refuse(*args, **kwargs):
        raise AssertionError("detected again")

    with monkeypatch.context() as mp:
        mp.setattr(image_batch, "detect", refuse)
        counts.clear()
        out2 = tmp_path / "o2"
        argv = ["calibrate", str(ds), "--out", str(out2), "--robust", "none", *QUICK]
        assert main(argv) == 0
        assert sum(counts.values()) == 0, counts
    report1 = (out1 / "report.html").read_text(encoding="utf-8")
    report2 = (out2 / "report.html").read_text(encoding="utf-8")
    thumbs = report1.count("<figure class=thumb")
    assert thumbs == n_images == report2.count("<figure class=thumb")
    counts.clear()
    argv = ["calibrate", str(ds), "--out", str(tmp_path / "o3"), "--jobs", "1", "--no-cache"]
    assert main([*argv, *QUICK]) == 0
    assert sum(counts.values()) == n_images


@pytest.mark.slow
def test_report_thumbnails_need_no_image_file(demo_eye_to_hand, tmp_path, monkeypatch):
    """The report's thumbnails come from the previews and detections of the run: with the
    images gone after detection, every view still gets its thumbnail."""
    from handeye.io import load_dataset
    from handeye.pipeline import run_pipeline
    from handeye.report.thumbnails import view_thumbnails

    _, demo, _ = demo_eye_to_hand
    ds = tmp_path / "ds"
    shutil.copytree(demo / "dataset", ds)
    result = run_pipeline(load_dataset(ds), refiners=(), heldout=False, jobs=1)
    shutil.rmtree(ds / "images")
    counts = _count_decodes(monkeypatch)
    thumbs = view_thumbnails(result)
    assert len(thumbs) == len(result.dataset.image_paths) and sum(counts.values()) == 0
    assert all(t.jpeg.startswith(b"\xff\xd8\xff") for t in thumbs)


def test_jobs_must_not_be_negative(tmp_path, capsys):
    """--jobs -1 is refused in one line before any work; --help states the default."""
    argv = ["calibrate", str(tmp_path), "--out", str(tmp_path / "o"), "--jobs", "-1"]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--jobs: expected 1 or more (0: every core), got -1" in err
    with pytest.raises(SystemExit):
        main(["calibrate", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--jobs N" in text and "default: all cores" in text and "--no-cache" in text
