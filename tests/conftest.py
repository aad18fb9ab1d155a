"""Shared fixtures and the CI settings; shared constants are in ``helpers.py``."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager

# One BLAS thread, as the command sets it (see handeye.cli.main): before numpy loads.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

# The detection cache (handeye calibrate's default, handeye.vision.detection_cache) of this
# session's process: a fresh temporary folder, never the user's ~/.cache (nor a folder the user
# exported), removed at the end (pytest_unconfigure).
_CACHE_DIR = tempfile.mkdtemp(prefix="handeye-test-cache-")
os.environ["HANDEYE_CACHE_DIR"] = _CACHE_DIR

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402

from helpers import DATASETS, FAST_LOOP, SHARED_SETS  # noqa: E402

# Under pytest-xdist (make test) every core already runs a worker: OpenCV's own thread pool (one
# thread per core by default) would only make the workers' detections compete for the cores.
if os.environ.get("PYTEST_XDIST_WORKER"):
    import cv2

    cv2.setNumThreads(1)

# CI draws the same hypothesis examples every run (a failure reproduces; no .hypothesis state
# is needed); developers keep random draws, which explore more over time. The quick loop
# (make test-fast: HANDEYE_TEST_PROFILE=fast) draws fewer examples: the profile for tests that
# state no count, helpers.examples for those that do.
settings.register_profile("ci", derandomize=True, database=None)
settings.register_profile("fast", max_examples=20)
settings.register_profile("ci-fast", settings.get_profile("ci"), max_examples=20)
if os.environ.get("CI"):
    settings.load_profile("ci-fast" if FAST_LOOP else "ci")
elif FAST_LOOP:
    settings.load_profile("fast")


#: Session fixtures that take seconds (real-image detection and pipeline runs on the shared sets,
#: the demo end to end), each with the xdist group of the tests that use it: under
#: ``pytest -n N --dist loadgroup`` (make test) those tests run on one worker, so each fixture is
#: still computed once a session instead of once per worker.
_SHARED_GROUPS = {"shared_detections": "shared_sets", "demo_eye_to_hand": "demo"}

#: Fixtures that run the pipeline (or the demo) end to end. The quick loop (``make test-fast``,
#: ``-m "not slow"``) holds unit tests only, so a test that uses one must be marked slow.
_END_TO_END_FIXTURES = {
    "shared_detections",
    "shared_run",
    "small_runs",
    "demo_eye_to_hand",
    "bad_view_result",
}


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Put the tests that use an expensive session fixture in that fixture's xdist group; refuse
    a test that uses an end-to-end fixture without the ``slow`` mark."""
    unmarked = []
    for item in items:
        used = getattr(item, "fixturenames", ())
        groups = sorted({g for f, g in _SHARED_GROUPS.items() if f in used})
        if groups:
            item.add_marker(pytest.mark.xdist_group("+".join(groups)))
        if _END_TO_END_FIXTURES.intersection(used) and item.get_closest_marker("slow") is None:
            unmarked.append(item.nodeid)
    if unmarked:
        raise pytest.UsageError(
            "these tests run the pipeline end to end (through a fixture of "
            f"{sorted(_END_TO_END_FIXTURES)}) but are not marked slow, so make test-fast would "
            f"run them: {', '.join(unmarked)}; add @pytest.mark.slow (tests/conftest.py)"
        )


def pytest_unconfigure(config: pytest.Config) -> None:
    """Remove this process's detection cache folder."""
    shutil.rmtree(_CACHE_DIR, ignore_errors=True)


def pytest_sessionstart(session: pytest.Session) -> None:
    """In CI the shared data sets must be present: the tests that read them would otherwise
    skip, and a wrong path would pass unnoticed."""
    if os.environ.get("CI") and not DATASETS.is_dir():
        raise pytest.UsageError(
            f"CI is set but the shared data sets are missing at {DATASETS.resolve()}; the "
            "real-data tests need ../shared/datasets beside the clone"
        )


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator, fresh for each test."""
    return np.random.default_rng(20261212)


@pytest.fixture
def no_result_checks(monkeypatch) -> None:
    """``handeye.calibrate`` without its checks of the result (suspect views, the plausibility
    of X): they only add warnings and notes, never change X or Y, and are most of the cost of a
    small calibration. For tests that compare X or Y over many calibrations."""
    import handeye.calibration.api

    monkeypatch.setattr(handeye.calibration.api, "result_checks", lambda *args, **kwargs: ())


def _load(name: str):
    from handeye.io import load_dataset

    if not DATASETS.is_dir():
        pytest.skip("shared data sets not present")
    return load_dataset(SHARED_SETS[name])


def _default_detection_request(dataset) -> dict:
    """The arguments :func:`handeye.pipeline.run_pipeline` passes to ``detect_views`` with its
    default ``intrinsics="auto"``: the data set's camera unless the images contradict it,
    estimated without one; the robot poses and the setup settle a symmetric target's
    orientation and take part in the camera's test."""
    from handeye.pipeline import target_from_dataset

    cam = dataset.camera
    return {
        "image_paths": list(dataset.image_paths),
        "target": target_from_dataset(dataset.target),
        "K": None if cam is None else cam["K"],
        "dist": None if cam is None else cam["dist"],
        "intrinsics": "estimate" if cam is None else "auto",
        "T_base_flange": dataset.T_base_flange,
        "setup": dataset.setup,
    }


def _same_request(a: dict, b: dict) -> bool:
    def same(x, y) -> bool:
        if x is None or y is None:
            return x is y
        return np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y

    return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)


@pytest.fixture(scope="session")
def shared_detections() -> Callable[[str], object]:
    """``shared_detections(name)``: the ViewSet of a shared image set as the pipeline detects it
    with its default settings, computed once per session."""
    from handeye.vision import detect_views

    cache: dict[str, object] = {}

    def detections(name: str):
        if name not in cache:
            cache[name] = detect_views(**_default_detection_request(_load(name)))
        return cache[name]

    return detections


@contextmanager
def _detections_from(dataset, viewset) -> Iterator[None]:
    """``handeye.vision.detect_views`` answers with ``viewset`` when asked exactly what the
    pipeline's defaults ask on ``dataset``; any other request is detected as usual."""
    import handeye.vision

    real = handeye.vision.detect_views
    expected = _default_detection_request(dataset)

    def detect_views(image_paths, target, K=None, dist=None, intrinsics="given", **options):
        asked = {"image_paths": list(image_paths), "target": target, "K": K, "dist": dist}
        asked["intrinsics"] = intrinsics
        asked["T_base_flange"] = options.pop("T_base_flange", None)
        asked["setup"] = options.pop("setup", None)
        # How many processes detect, and whether through the cache, does not change the answer.
        how = {k: options.pop(k) for k in ("jobs", "cache") if k in options}
        if _same_request(asked, expected) and options in ({}, {"progress": None}):
            return viewset
        return real(
            image_paths,
            target,
            K,
            dist,
            intrinsics,
            T_base_flange=asked["T_base_flange"],
            setup=asked["setup"],
            **options,
            **how,
        )

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(handeye.vision, "detect_views", detect_views)
        yield


@pytest.fixture(scope="session")
def shared_run(shared_detections) -> Callable[[str], object]:
    """``shared_run(name)``: the PipelineResult of ``run_pipeline(load_dataset(path))`` on a
    shared set, default settings, computed once per session; image sets reuse
    ``shared_detections(name)``. Tests read it and must not modify it."""
    from handeye.pipeline import run_pipeline

    cache: dict[str, object] = {}

    def run(name: str):
        if name not in cache:
            dataset = _load(name)
            if dataset.image_paths is None:
                cache[name] = run_pipeline(dataset)
            else:
                viewset = shared_detections(name)
                with _detections_from(dataset, viewset):
                    cache[name] = run_pipeline(dataset)
                assert cache[name].viewset is viewset, (
                    f"{name}: the pipeline no longer detects through handeye.vision.detect_views "
                    "with its default request; update _detections_from in tests/conftest.py"
                )
        return cache[name]

    return run


@pytest.fixture(scope="session")
def small_runs(tmp_path_factory) -> Callable[[str, str], tuple[object, object]]:
    """``small_runs(setup, quality)``: ``(main file, PipelineResult)`` of a native pose-only
    data set of 8 simulated views written once a session, calibrated by closed forms only (no
    refiner, no held-out runs, 0.2 s); quality ``"good"`` (default noise: verdict good) or
    ``"poor"`` (noise 40 times larger: do not use). Tests must not modify them."""
    from handeye.io import Dataset, load_native, save_native
    from handeye.pipeline import run_pipeline
    from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture

    cache: dict[tuple[str, str], tuple[object, object]] = {}
    noises = {"good": NoiseModel(), "poor": NoiseModel(2.0, 20.0, 0.5, 5.0)}

    def run(setup: str, quality: str = "good") -> tuple[object, object]:
        if (setup, quality) not in cache:
            rng = np.random.default_rng(7)
            cap = simulate_capture(random_camera_poses(8, rng), rng, setup, noises[quality])
            ds = Dataset(
                name=f"small_{setup}_{quality}",
                setup=setup,
                T_base_flange=cap.T_base_flange,
                T_cam_target=cap.T_cam_target,
                image_paths=None,
                view_names=[f"v{i}" for i in range(8)],
                camera=None,
                target=None,
                source=".",
            )
            folder = tmp_path_factory.mktemp("small_runs") / f"{setup}_{quality}"
            main_file = save_native(ds, folder)
            loaded = load_native(main_file)
            cache[setup, quality] = (main_file, run_pipeline(loaded, refiners=(), heldout=False))
        return cache[setup, quality]

    return run
