"""A pipeline result the report tests share: a simulated pose-only capture with one view's robot
pose 10 mm off, so that the run names a suspect."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from handeye.io.dataset import Dataset
from handeye.pipeline import run_pipeline
from handeye.simulation import random_camera_poses, simulate_capture


@pytest.fixture(scope="session")
def bad_view_result():
    """The pipeline's result (no held-out errors, every view kept: robust="none") on 12
    simulated views, view 4 moved 10 mm."""
    rng = np.random.default_rng(3)
    cap = simulate_capture(random_camera_poses(12, rng), rng)
    F = cap.T_base_flange.copy()
    F[4, :3, 3] += [0.01, 0.0, 0.0]
    ds = Dataset(
        name="sim",
        setup=cap.setup,
        T_base_flange=F,
        T_cam_target=cap.T_cam_target,
        image_paths=None,
        view_names=[f"v{i}" for i in range(12)],
        camera=None,
        target=None,
        source=Path("sim"),
    )
    return run_pipeline(ds, heldout=False, robust="none")
