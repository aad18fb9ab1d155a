"""Shared fixtures and tolerances."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

#: Exact (noise-free) data: recovery to this in radians and metres.
EXACT_TOL = 1e-9
#: Agreement with OpenCV on identical noisy input.
OPENCV_TOL = 1e-8

DATASETS = Path(__file__).resolve().parents[1] / ".." / "shared" / "datasets"


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator, fresh for each test."""
    return np.random.default_rng(20261212)
