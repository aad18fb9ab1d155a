"""Shared fixtures, tolerances and the CI settings."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

#: Exact (noise-free) data: recovery to this in radians and metres.
EXACT_TOL = 1e-9
#: Agreement with OpenCV on identical noisy input.
OPENCV_TOL = 1e-8

DATASETS = Path(__file__).resolve().parents[1] / ".." / "shared" / "datasets"

# CI draws the same hypothesis examples every run (a failure reproduces; no .hypothesis state
# is needed); developers keep random draws, which explore more over time.
settings.register_profile("ci", derandomize=True, database=None)
if os.environ.get("CI"):
    settings.load_profile("ci")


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
