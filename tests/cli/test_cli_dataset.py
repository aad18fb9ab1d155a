"""``handeye dataset init``: a native data set from images, pose files and a camera file."""

from __future__ import annotations

import numpy as np
import pytest

from handeye.cli.main import main
from handeye.io import load_native


def test_dataset_init_writes_a_loadable_dataset(tmp_path, capsys):
    """Images + per-view matrices + a ROS camera_info give a dataset.yaml that loads back with the
    same poses, camera and target; a second run without --force is refused."""
    from test_io_camera_files import ROS

    (tmp_path / "images").mkdir()
    poses = tmp_path / "poses"
    poses.mkdir()
    T = np.tile(np.eye(4), (3, 1, 1))
    for i in range(3):
        (tmp_path / "images" / f"{i}.png").write_bytes(b"")
        T[i, :3, 3] = [0.1 * i, 0.2, 0.3]
        np.savetxt(poses / f"{i}.txt", T[i])
    (tmp_path / "camera_info.yaml").write_text(ROS)
    argv = [
        "dataset", "init", str(tmp_path), "--poses", str(poses),
        "--camera", str(tmp_path / "camera_info.yaml"),
        "--target", "{type: chessboard, rows: 9, cols: 11, square_m: 0.0202}",
    ]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "3 views (0.png .. 2.png)" in out and "1280 x 720" in out
    ds = load_native(tmp_path)
    np.testing.assert_allclose(ds.T_base_flange, T, atol=1e-12)
    assert ds.view_names == ["0.png", "1.png", "2.png"]
    assert ds.camera["image_size"] == (1280, 720) and ds.target["rows"] == 9
    assert main(argv) == 1
    assert "already exists" in capsys.readouterr().err


def test_dataset_init_bad_target_is_one_line(tmp_path, capsys):
    """A target without its keys is a one-line error naming them."""
    (tmp_path / "a.png").write_bytes(b"")
    argv = ["dataset", "init", str(tmp_path), "--poses", str(tmp_path), "--camera", "x.yaml",
            "--target", "{type: chessboard, rows: 9}"]  # fmt: skip
    np.savetxt(tmp_path / "a.txt", np.eye(4))
    assert main(argv) == 1
    assert "--target: target (chessboard): missing keys" in capsys.readouterr().err


@pytest.fixture(autouse=True)
def _io_tests_on_path():
    import sys
    from pathlib import Path

    p = str(Path(__file__).resolve().parents[1] / "io")
    sys.path.insert(0, p)
    yield
    sys.path.remove(p)
