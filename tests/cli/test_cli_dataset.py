"""``handeye dataset init``: a native data set from images, pose files and a camera file."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from handeye.cli.main import main
from handeye.io import load_native
from helpers import png_bytes

TARGET = "{type: chessboard, rows: 9, cols: 11, square_m: 0.0202}"


def _image(path: Path, size: tuple[int, int] = (64, 48)) -> None:
    """A black image of ``size`` (width, height) pixels, PNG or JPEG by the suffix."""
    if path.suffix == ".png":
        path.write_bytes(png_bytes(*size))
    else:
        assert cv2.imwrite(str(path), np.zeros(size[::-1], np.uint8))


def _pose(path: Path, i: int) -> np.ndarray:
    """Write view ``i``'s pose (identity rotation, translation [0.1 i, 0.2, 0.3] m); return it."""
    T = np.eye(4)
    T[:3, 3] = [0.1 * i, 0.2, 0.3]
    np.savetxt(path, T, delimiter="," if path.suffix == ".csv" else " ")
    return T


def _layout(folder: Path, images: list[str], poses: list[str], size=(64, 48)) -> np.ndarray:
    """Images and pose files; pose file k holds view k's pose. Returns the poses (K, 4, 4)."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in images:
        _image(folder / name, size)
    return np.array([_pose(folder / name, k) for k, name in enumerate(poses)])


def _init(folder: Path, *extra: str) -> list[str]:
    return ["dataset", "init", str(folder), "--target", TARGET, *extra]


def _camera(path: Path, width: int, height: int) -> Path:
    """A ROS camera_info.yaml for ``width`` x ``height`` images (principal point centred)."""
    from test_io_camera_files import ROS

    text = ROS.replace("1280", str(width)).replace("720", str(height))
    path.write_text(text.replace("641.2", f"{width / 2}").replace("362.7", f"{height / 2}"))
    return path


def _notes(folder: Path) -> list[str]:
    return yaml.safe_load((folder / "dataset.yaml").read_text(encoding="utf-8"))["notes"]


def test_dataset_init_writes_a_loadable_dataset(tmp_path, capsys):
    """Images + per-view matrices of the same stem + a ROS camera_info give a dataset.yaml that
    loads back with the same poses, camera and target; a second run without --force is
    refused, with --force it replaces the files."""
    from test_io_camera_files import ROS

    _layout(tmp_path / "images", [f"{i}.png" for i in range(3)], [], size=(1280, 720))
    T = _layout(tmp_path / "poses", [], [f"{i}.txt" for i in range(3)])
    (tmp_path / "camera_info.yaml").write_text(ROS)
    argv = _init(tmp_path, "--poses", str(tmp_path / "poses"), "--camera",
                 str(tmp_path / "camera_info.yaml"))  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "3 views (0.png .. 2.png)" in out and "1280 x 720" in out
    assert "pairing: same stem" in out and "pairs: 0.png + 0.txt, 1.png + 1.txt" in out
    ds = load_native(tmp_path)
    np.testing.assert_allclose(ds.T_base_flange, T, atol=1e-12)
    assert ds.view_names == ["0.png", "1.png", "2.png"]
    assert ds.camera["image_size"] == (1280, 720) and ds.target["rows"] == 9
    assert main(argv) == 1
    assert "already exists" in capsys.readouterr().err
    assert main([*argv, "--force"]) == 0
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary left


def test_dataset_init_bad_target_is_one_line(tmp_path, capsys):
    """A target without its keys is a one-line error naming them."""
    (tmp_path / "a.png").write_bytes(b"")
    argv = ["dataset", "init", str(tmp_path), "--poses", str(tmp_path), "--camera", "x.yaml",
            "--target", "{type: chessboard, rows: 9}"]  # fmt: skip
    np.savetxt(tmp_path / "a.txt", np.eye(4))
    assert main(argv) == 1
    assert "--target: target (chessboard): missing keys" in capsys.readouterr().err


def test_image_and_pose_suffixes_pair_by_view_number(tmp_path, capsys):
    """NNN_image.jpg + NNN_pose.csv in one folder pair by the view number; the rule and the
    pairs are printed and recorded in the notes."""
    n = 12
    T = _layout(tmp_path, [f"{i:03d}_image.jpg" for i in range(n)],
                [f"{i:03d}_pose.csv" for i in range(n)])  # fmt: skip
    assert main(_init(tmp_path)) == 0
    out = capsys.readouterr().out
    assert "pairing: view number (the run of digits in a file name" in out
    assert "pairs: 000_image.jpg + 000_pose.csv, 001_image.jpg + 001_pose.csv" in out
    assert "..., 011_image.jpg + 011_pose.csv (12 pairs)" in out
    ds = load_native(tmp_path)
    assert ds.view_names == [f"{i:03d}_image.jpg" for i in range(n)]
    np.testing.assert_allclose(ds.T_base_flange, T, atol=1e-12)
    assert any(note.startswith("pairing of images and pose files: view number") for note in
               ds.notes)  # fmt: skip


def test_overlays_beside_the_images_are_refused_until_excluded(tmp_path, capsys):
    """NNN_image.jpg + NNN.csv with NNN_image_charuco.jpg overlays: the clash is one line naming
    the files and a pattern; with --exclude the overlays are left out, listed and noted, and
    nothing was written by the refused run."""
    n = 4
    names = [f"{i:03d}_image.jpg" for i in range(n)] + [f"{i:03d}_image_charuco.jpg" for i in
                                                        range(n)]  # fmt: skip
    T = _layout(tmp_path, names, [f"{i:03d}.csv" for i in range(n)])
    assert main(_init(tmp_path)) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert (
        "000_image.jpg, 000_image_charuco.jpg, 000.csv all have view number 0 (3 other view "
        "numbers likewise); leave the extra files out with --exclude PATTERN" in err
    )
    assert "e.g. --exclude '*_charuco*'" in err
    assert not (tmp_path / "dataset.yaml").exists() and not (tmp_path / "poses.csv").exists()
    assert main(_init(tmp_path, "--exclude", "*_charuco*")) == 0
    out = capsys.readouterr().out
    assert "left out by --exclude: 000_image_charuco.jpg, 001_image_charuco.jpg" in out
    ds = load_native(tmp_path)
    assert ds.view_names == names[:n]
    np.testing.assert_allclose(ds.T_base_flange, T, atol=1e-12)
    assert any(note.startswith("left out by --exclude: 000_image_charuco.jpg") for note in
               ds.notes)  # fmt: skip


def test_prefixed_names_in_two_folders_pair_by_view_number(tmp_path, capsys):
    """img_01.png in images/ + pose_01.txt in poses/ pair by the number; the images' order is
    2 before 10, and the unpaired files on each side are named and left out."""
    images = [f"img_{i:02d}.png" for i in (1, 2, 10)] + ["img_03.png"]
    _layout(tmp_path / "images", images, [])
    T = _layout(tmp_path / "poses", [], [f"pose_{i:02d}.txt" for i in (1, 2, 10, 99)])
    assert main(_init(tmp_path, "--poses", str(tmp_path / "poses"))) == 0
    out = capsys.readouterr().out
    assert (
        "pairs: img_01.png + pose_01.txt, img_02.png + pose_02.txt, img_10.png + pose_10.txt"
        in out
    )
    assert "pairing: view number" in out and "pose_10.txt\n" in out
    assert "images without a pose file, left out: img_03.png" in out
    assert "pose files without an image, left out: pose_99.txt" in out
    ds = load_native(tmp_path)
    assert ds.view_names == ["img_01.png", "img_02.png", "img_10.png"]
    np.testing.assert_allclose(ds.T_base_flange, T[:3], atol=1e-12)
    notes = _notes(tmp_path)
    assert "images without a pose file, left out: img_03.png" in notes
    assert "pose files without an image, left out: pose_99.txt" in notes


def test_exact_stems_win_over_view_numbers(tmp_path, capsys):
    """0.png + 0.txt pair by their stem although 0_overlay.png has the same number; the overlay
    is left out by name; a poses.csv of the folder (init's own table) is no pose file."""
    _layout(tmp_path, ["0.png", "0_overlay.png", "1.png", "1_overlay.png", "2.png"], [])
    T = _layout(tmp_path, [], ["0.txt", "1.txt", "2.txt"])
    (tmp_path / "poses.csv").write_text("image,x\n")  # a table, not a matrix
    assert main(_init(tmp_path, "--force")) == 0
    out = capsys.readouterr().out
    assert "pairing: same stem" in out
    assert "images without a pose file, left out: 0_overlay.png, 1_overlay.png" in out
    np.testing.assert_allclose(load_native(tmp_path).T_base_flange, T, atol=1e-12)


def test_exclude_is_repeatable_and_applies_to_pose_files(tmp_path, capsys):
    """Two --exclude patterns leave out a bad image and an old pose file before pairing."""
    _layout(tmp_path, [f"{i}.png" for i in range(4)] + ["3_blurred.png"], [])
    T = _layout(tmp_path, [], ["0.txt", "1.txt", "2.txt", "3.txt", "3_old.txt"])
    argv = _init(tmp_path, "--exclude", "*_blurred*", "--exclude", "*_old.txt")
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "left out by --exclude: 3_blurred.png, 3_old.txt" in out
    np.testing.assert_allclose(load_native(tmp_path).T_base_flange, T[:4], atol=1e-12)
    assert main([*argv, "--force", "--exclude", "*.png"]) == 1
    assert "no images" in capsys.readouterr().err


def test_camera_estimate_and_no_camera_record_estimated_intrinsics(tmp_path, capsys):
    """--camera estimate, and no --camera at all, write camera: null with a note that the
    intrinsics are to be estimated, and say so in the output."""
    _layout(tmp_path, ["0.png", "1.png", "2.png"], ["0.txt", "1.txt", "2.txt"], size=(640, 480))
    for extra, how in ((["--camera", "estimate"], "--camera estimate"), ([], "no --camera given")):
        assert main(_init(tmp_path, "--force", *extra)) == 0
        note = f"camera: none ({how}): handeye calibrate estimates the intrinsics from the 640 x "
        assert note in capsys.readouterr().out
        cfg = yaml.safe_load((tmp_path / "dataset.yaml").read_text(encoding="utf-8"))
        assert "camera" in cfg and cfg["camera"] is None
        assert any(n.startswith(note) for n in cfg["notes"])
        assert load_native(tmp_path).camera is None


def test_camera_of_another_resolution_is_refused_before_writing(tmp_path, capsys):
    """A 1280 x 720 camera file for 640 x 480 images is one line naming both sizes, the file and
    what to do; nothing is written. A camera of the images' size is accepted."""
    _layout(tmp_path, ["0.jpg", "1.jpg"], ["0.txt", "1.txt"], size=(640, 480))
    cam = _camera(tmp_path / "camera_info.yaml", 1280, 720)
    assert main(_init(tmp_path, "--camera", str(cam))) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert (
        f"--camera {cam}: calibrated for 1280 x 720 images, but the images are 640 x 480 "
        "(0.jpg): give the camera file of this resolution, or --camera estimate" in err
    )
    assert not (tmp_path / "dataset.yaml").exists() and not (tmp_path / "poses.csv").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    assert main(_init(tmp_path, "--camera", str(_camera(cam, 640, 480)))) == 0
    assert load_native(tmp_path).camera["image_size"] == (640, 480)


def test_camera_without_size_is_checked_by_its_principal_point(tmp_path, capsys):
    """A camera file that states no image size is refused when its principal point lies outside
    the images, and otherwise accepted with a note that its size was not stated."""
    _layout(tmp_path, ["0.png", "1.png"], ["0.txt", "1.txt"], size=(640, 480))
    cam = _camera(tmp_path / "camera_info.yaml", 1920, 1080)
    cam.write_text("\n".join(ln for ln in cam.read_text().splitlines() if "image_" not in ln))
    assert main(_init(tmp_path, "--camera", str(cam))) == 1
    assert (
        "principal point (960.0, 540.0) px lies outside the 640 x 480 images (0.png)"
        in capsys.readouterr().err
    )
    cam.write_text(cam.read_text().replace("960.0", "320").replace("540.0", "240"))
    assert main(_init(tmp_path, "--camera", str(cam))) == 0
    assert f"camera: {cam} states no image size; the images are 640 x 480" in _notes(tmp_path)


def test_images_of_two_sizes_are_refused(tmp_path, capsys):
    """Images whose headers give two sizes are refused naming a file of each."""
    _layout(tmp_path, ["0.png", "1.png"], ["0.txt", "1.txt", "2.txt"])
    _image(tmp_path / "2.jpg", (32, 24))
    assert main(_init(tmp_path)) == 1
    assert "images differ in size: 64 x 48 (0.png), 32 x 24 (2.jpg)" in capsys.readouterr().err


def test_existing_poses_csv_is_not_replaced_without_force(tmp_path, capsys):
    """A poses.csv already in the folder (e.g. the lab's own table) is refused, not replaced."""
    _layout(tmp_path / "images", ["0.png"], [])
    _layout(tmp_path / "m", [], ["0.txt"])
    (tmp_path / "poses.csv").write_text("mine\n")
    assert main(_init(tmp_path, "--poses", str(tmp_path / "m"))) == 1
    assert "poses.csv: already exists (pass --force" in capsys.readouterr().err
    assert (tmp_path / "poses.csv").read_text() == "mine\n"


@pytest.fixture(autouse=True)
def _io_tests_on_path():
    import sys

    p = str(Path(__file__).resolve().parents[1] / "io")
    sys.path.insert(0, p)
    yield
    sys.path.remove(p)


def _rotated_poses(n: int) -> np.ndarray:
    """n poses with distinct rotations and translations (metres)."""
    from handeye.geometry.so3 import matrix_from_rotvec

    rng = np.random.default_rng(7)
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = matrix_from_rotvec(rng.normal(scale=1.0, size=(n, 3)))
    T[:, :3, 3] = rng.uniform(-0.5, 0.5, size=(n, 3))
    return T


def test_a_pose_table_of_euler_rows_pairs_row_i_with_image_i(tmp_path, capsys):
    """One poses.txt of 'x,y,z,rx,ry,rz' rows (metres, radians, fixed-axis xyz: what many lab
    scripts write) beside 0.jpg .. 11.jpg: row i pairs with the i-th image in view-number order
    (10.jpg after 9.jpg), read in the stated convention, the rule printed and in the notes."""
    from scipy.spatial.transform import Rotation

    n = 12
    _layout(tmp_path, [f"{i}.jpg" for i in range(n)], [])
    T = _rotated_poses(n)
    rows = np.hstack([T[:, :3, 3], Rotation.from_matrix(T[:, :3, :3]).as_euler("xyz")])
    np.savetxt(tmp_path / "poses.txt", rows, delimiter=",")
    conv = "{rotation: euler, euler_seq: xyz, angle_unit: rad}"
    assert (
        main(_init(tmp_path, "--pose-table", str(tmp_path / "poses.txt"), "--convention", conv))
        == 0
    )
    out = capsys.readouterr().out
    assert "pairing: table rows (row i of the pose table with the i-th image" in out
    assert "pairs: 0.jpg, 1.jpg, 2.jpg, 3.jpg, ... (12 in all) with the rows of poses.txt" in out
    ds = load_native(tmp_path)
    assert ds.view_names == [f"{i}.jpg" for i in range(n)]
    np.testing.assert_allclose(ds.T_base_flange, T, atol=1e-12)
    assert any("pose table read in convention" in note for note in ds.notes)


def test_a_pose_table_with_an_image_column_pairs_by_name(tmp_path, capsys):
    """A table whose header has an 'image' column pairs each row with the image it names,
    whatever the rows' order; a UR-style rotation vector in millimetres via a preset."""
    n = 5
    _layout(tmp_path / "images", [f"img_{i}.png" for i in range(n)], [])
    T = _rotated_poses(n)
    from handeye.geometry.so3 import rotvec_from_matrix

    order = [3, 0, 4, 1, 2]
    lines = ["image,x,y,z,rx,ry,rz"] + [
        f"img_{k}.png,"
        + ",".join(f"{v:.12g}" for v in (*(1e3 * T[k, :3, 3]), *rotvec_from_matrix(T[k, :3, :3])))
        for k in order
    ]
    (tmp_path / "robot.csv").write_text("\n".join(lines) + "\n")
    conv = "{preset: ur, length_unit: mm}"
    assert (
        main(_init(tmp_path, "--pose-table", str(tmp_path / "robot.csv"), "--convention", conv))
        == 0
    )
    np.testing.assert_allclose(load_native(tmp_path).T_base_flange, T, atol=1e-9)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--pose-table", "{t}"], "--pose-table needs --convention: a preset (kuka, fanuc"),
        (
            ["--poses", "{t}"],
            "poses.txt: is a file; --poses takes a folder of per-view 4 x 4 matrix files: for a "
            "table of every view's pose use --pose-table",
        ),
        (
            ["--pose-table", "{t}", "--convention", "ur", "--unit", "mm"],
            "--unit mm: the preset 'ur' states m; drop --unit or give a mapping",
        ),
        (
            ["--pose-table", "{t}", "--convention", "{rotation: euler, euler_seq: xyz}"],
            "poses.txt: 2 pose rows but 3 images (0.png, 1.png, 2.png); row i pairs with the "
            "i-th image",
        ),
        (["--convention", "ur"], "--convention: applies to --pose-table only"),
        (
            ["--pose-table", "{t}", "--convention", "{rotation: spin}"],
            "--convention: rotation: expected 'quat', 'rotvec' or 'euler', got 'spin'",
        ),
    ],
)
def test_pose_table_mistakes_are_one_line_and_write_nothing(tmp_path, capsys, extra, message):
    _layout(tmp_path, [f"{i}.png" for i in range(3)], [])
    table = tmp_path / "poses.txt"
    np.savetxt(table, np.zeros((2, 6)), delimiter=",")
    argv = _init(tmp_path, *[a.replace("{t}", str(table)) for a in extra])
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert not (tmp_path / "dataset.yaml").exists() and not (tmp_path / "poses.csv").exists()
