"""The detection stage's contract on data sets that cannot be detected."""

from __future__ import annotations

import numpy as np
import pytest

from handeye.errors import DatasetError
from handeye.io.dataset import Dataset
from handeye.pipeline.detection import detect


def test_detect_without_images_or_target_raises_dataset_error(tmp_path):
    """A pose-only data set is a DatasetError naming it, not a TypeError from inside."""
    poses = Dataset(
        name="poses-only",
        setup="eye_in_hand",
        T_base_flange=np.tile(np.eye(4), (3, 1, 1)),
        T_cam_target=np.tile(np.eye(4), (3, 1, 1)),
        image_paths=None,
        view_names=["a", "b", "c"],
        camera=None,
        target=None,
        source=tmp_path,
    )
    with pytest.raises(DatasetError, match="poses-only: detection needs images and a target"):
        detect(poses, "auto", None)
