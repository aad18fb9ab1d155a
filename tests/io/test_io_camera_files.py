"""Readers of intrinsics files (ROS CameraInfo, OpenCV FileStorage, Kalibr) and pose folders."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from handeye.errors import DatasetError
from handeye.io.camera_files import read_camera_file
from handeye.io.pose_folder import pair_pose_files, read_pose_folder

K = np.array([[910.5, 0.0, 641.2], [0.0, 908.9, 362.7], [0.0, 0.0, 1.0]])
DIST = np.array([-0.11, 0.09, 0.0012, -0.0007, -0.02])

ROS = """image_width: 1280
image_height: 720
camera_name: narrow_stereo
camera_matrix:
  rows: 3
  cols: 3
  data: [910.5, 0, 641.2, 0, 908.9, 362.7, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.11, 0.09, 0.0012, -0.0007, -0.02]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [910.5, 0, 641.2, 0, 0, 908.9, 362.7, 0, 0, 0, 1, 0]
"""

KALIBR = """cam0:
  camera_model: pinhole
  intrinsics: [910.5, 908.9, 641.2, 362.7]
  distortion_model: radtan
  distortion_coeffs: [-0.11, 0.09, 0.0012, -0.0007]
  resolution: [1280, 720]
  rostopic: /cam0/image_raw
"""


def test_ros_camera_info(tmp_path):
    """A camera_calibration camera_info.yaml gives K, dist and the image size."""
    f = tmp_path / "camera_info.yaml"
    f.write_text(ROS)
    cam = read_camera_file(f)
    np.testing.assert_array_equal(cam["K"], K)
    np.testing.assert_array_equal(cam["dist"], DIST)
    assert cam["image_size"] == (1280, 720)


@pytest.mark.parametrize("suffix", [".yaml", ".xml"])
def test_opencv_filestorage_written_by_opencv(tmp_path, suffix):
    """A calibration written by cv2.FileStorage (YAML and XML) reads back exactly."""
    f = tmp_path / f"calib{suffix}"
    fs = cv2.FileStorage(str(f), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 1280)
    fs.write("image_height", 720)
    fs.write("camera_matrix", K)
    fs.write("distortion_coefficients", DIST.reshape(5, 1))
    fs.release()
    cam = read_camera_file(f)
    np.testing.assert_allclose(cam["K"], K, rtol=1e-15)
    np.testing.assert_allclose(cam["dist"], DIST, rtol=1e-15)
    assert cam["image_size"] == (1280, 720)


def test_kalibr_camchain(tmp_path):
    """A Kalibr camchain's pinhole-radtan camera maps to K and OpenCV's k1, k2, p1, p2."""
    f = tmp_path / "camchain.yaml"
    f.write_text(KALIBR)
    cam = read_camera_file(f)
    np.testing.assert_array_equal(cam["K"], K)
    np.testing.assert_array_equal(cam["dist"], DIST[:4])
    assert cam["image_size"] == (1280, 720)
    f.write_text(KALIBR.replace("radtan", "equidistant"))
    with pytest.raises(DatasetError, match="distortion_model 'equidistant' is not supported"):
        read_camera_file(f)


def test_unknown_camera_file_names_what_is_expected(tmp_path):
    """A YAML file without a camera matrix says which keys are expected."""
    f = tmp_path / "x.yaml"
    f.write_text("foo: 1\n")
    with pytest.raises(DatasetError, match=r"x.yaml: no camera matrix \(expected one of"):
        read_camera_file(f)


def test_pose_folder_txt_csv_npy(tmp_path, rng):
    """Matrices in .txt, .csv (mm) and .npy files are read in the images' order, in metres."""
    T = np.tile(np.eye(4), (3, 1, 1))
    for i in range(3):
        T[i, :3, :3] = cv2.Rodrigues(rng.normal(size=3))[0]
        T[i, :3, 3] = rng.normal(size=3)
    np.savetxt(tmp_path / "a.txt", T[0])
    np.savetxt(tmp_path / "b.csv", T[1], delimiter=",")
    np.save(tmp_path / "c.npy", T[2])
    got, files = read_pose_folder(tmp_path, ["a.png", "b.png", "c.png"])
    np.testing.assert_allclose(got, T, atol=1e-15)
    assert [f.name for f in files] == ["a.txt", "b.csv", "c.npy"]
    mm = T[0].copy()
    mm[:3, 3] *= 1000
    np.savetxt(tmp_path / "d.txt", mm)
    got_mm, _ = read_pose_folder(tmp_path, ["d.png"], unit="mm")
    np.testing.assert_allclose(got_mm[0], T[0], atol=1e-12)
    with pytest.raises(DatasetError, match=r"no pose file for image e.png \(tried e.txt"):
        read_pose_folder(tmp_path, ["e.png"])


def _pairs(images, poses):
    p = pair_pose_files([Path(n) for n in images], [Path(n) for n in poses])
    names = [(i.name, f.name) for i, f in p.pairs]
    return p.rule, names, [f.name for f in p.unpaired_images], [f.name for f in p.unpaired_poses]


def test_pairing_by_stem_then_by_view_number():
    """Same stems pair first (one pose file per stem, the .txt before the .csv); otherwise the
    view number, compared as an integer, with a run every name shares set aside (cam0_)."""
    assert _pairs(["0.png", "1.png"], ["1.csv", "0.txt", "1.txt"]) == (
        "same stem",
        [("0.png", "0.txt"), ("1.png", "1.txt")],
        [],
        ["1.csv"],
    )
    assert _pairs(["img_01.png", "img_10.png"], ["pose_10.txt", "pose_1.txt"]) == (
        "view number",
        [("img_01.png", "pose_1.txt"), ("img_10.png", "pose_10.txt")],
        [],
        [],
    )
    assert _pairs(["cam0_000.png", "cam0_001.png", "x.png"], ["000.txt", "001.txt"]) == (
        "view number",
        [("cam0_000.png", "000.txt"), ("cam0_001.png", "001.txt")],
        ["x.png"],
        [],
    )


def test_pairing_refusals_are_one_line_naming_the_files():
    """Two images of one stem, or no pair at all, are refused naming the files."""
    with pytest.raises(
        DatasetError, match=r"0.png, 0.jpg, 0.txt all have stem '0'; .* --exclude '\*.jpg'"
    ):
        pair_pose_files([Path("0.png"), Path("0.jpg")], [Path("0.txt")])
    with pytest.raises(DatasetError, match=r"no image pairs with a pose file.*images a.png"):
        pair_pose_files([Path("a.png")], [Path("b.txt")])


def test_header_image_size_reads_png_and_jpeg_headers(tmp_path):
    """PNG, JPEG and BMP sizes come from the headers (width, height); a cut header gives None
    (every format: tests/cli/test_hardening_limits.py)."""
    from handeye.io.image_header import image_size as header_image_size

    img = np.zeros((30, 50), np.uint8)
    for suffix, size in ((".png", (50, 30)), (".jpg", (50, 30)), (".bmp", (50, 30))):
        cv2.imwrite(str(tmp_path / f"a{suffix}"), img)
        assert header_image_size(tmp_path / f"a{suffix}") == size
    (tmp_path / "e.jpg").write_bytes(b"\xff\xd8\xff")
    assert header_image_size(tmp_path / "e.jpg") is None


def test_write_pose_table_default_is_read_by_the_native_loader(tmp_path):
    """A poses.csv written with write_pose_table's default name column loads as an image set."""
    from handeye.io import PRESETS, load_native, write_pose_table

    (tmp_path / "images").mkdir()
    (tmp_path / "images" / "0.png").write_bytes(b"")
    write_pose_table(tmp_path / "poses.csv", np.eye(4)[None], PRESETS["native"], ["0.png"])
    (tmp_path / "dataset.yaml").write_text(
        "format: handeye-dataset\nversion: 1\nsetup: eye_in_hand\n"
        "robot_poses: {file: poses.csv}\nimages: images\n"
    )
    ds = load_native(tmp_path)
    assert ds.view_names == ["0.png"]


def test_camera_file_refuses_yaml_aliases(tmp_path):
    """A camera file with YAML anchors and aliases is refused like a data set's YAML (an alias
    bomb would expand a few hundred bytes into gigabytes)."""
    from handeye.errors import DatasetError
    from handeye.io.camera_files import read_camera_file

    p = tmp_path / "camera_info.yaml"
    p.write_text("a: &x [1, 2]\nb: *x\n", encoding="utf-8")
    with pytest.raises(DatasetError, match="anchors and aliases"):
        read_camera_file(p)
