"""Samplers shared by the geometry tests: batch shapes and rotation regimes."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

SHAPES = [(), (1,), (5,), (2, 3)]
REGIMES = ["uniform", "moderate", "near_identity", "near_pi"]


def sample_rotvec(rng, shape, regime):
    """Rotation vectors in a regime: uniform, moderate (< 1 rad), near identity, near pi."""
    axis = rng.normal(size=shape + (3,))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    if regime == "uniform":
        return Rotation.random(int(np.prod(shape)) or 1, rng).as_rotvec().reshape(shape + (3,))
    angle = {
        "moderate": rng.uniform(0.1, 1.0, shape),
        "near_identity": rng.uniform(0.0, 1e-7, shape),
        "near_pi": np.pi - rng.uniform(0.0, 1e-7, shape),
    }[regime]
    return axis * np.asarray(angle)[..., None]
