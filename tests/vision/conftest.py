"""Fixtures of the vision tests."""

import numpy as np
import pytest


@pytest.fixture(scope="session")
def K_synth():
    """Camera matrix of the synthetic views: 900 px focal length, principal point at the centre
    of the renderer's 800 x 600 images."""
    return np.array([[900.0, 0.0, 400.0], [0.0, 900.0, 300.0], [0.0, 0.0, 1.0]])
