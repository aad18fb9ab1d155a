"""Reader behaviour on small synthetic files: exact values, every error path, format detection."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from handeye.errors import DatasetError, InvalidPoseError
from handeye.io import (
    Dataset,
    detect_format,
    interpolate_pose_stream,
    load_dataset,
    load_ethz,
    load_fishros,
    load_native,
    load_ros_industrial,
    read_pose_stream,
    save_native,
)
from handeye.io.poses import PRESETS, PoseConvention
from helpers import png_bytes

EXACT = 1e-9


PNG_1X1 = png_bytes(1, 1)


def random_poses(rng: np.random.Generator, n: int) -> np.ndarray:
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = Rotation.random(n, rng=rng).as_matrix()
    T[:, :3, 3] = rng.uniform(-1, 1, size=(n, 3))
    return T


# ------------------------------------------------------------------ ROS-Industrial


def write_ros_i(root: Path, static: bool = False, n: int = 2) -> Path:
    """A minimal industrial_calibration data set with n views."""
    (root / "poses").mkdir(parents=True)
    (root / "images").mkdir()
    cfg = {
        "data": [{"pose": f"poses/{i}.yaml", "image": f"images/{i}.png"} for i in range(n)],
        "target_finder": {
            "type": "CharucoGridTargetFinder",
            "rows": 7,
            "cols": 5,
            "chessboard_dim": 0.03,
            "aruco_marker_dim": 0.02,
            "dictionary": 10,
        },
        "intrinsics": {"fx": 500.0, "fy": 510.0, "cx": 320.0, "cy": 240.0},
        "camera_mount_to_camera_guess": {
            "x": 0.1,
            "y": 0.0,
            "z": 0.0,
            "qx": 0.0,
            "qy": 0.0,
            "qz": 0.0,
            "qw": 1.0,
        },
        "static_camera": static,
    }
    (root / "cal_data.yaml").write_text(yaml.safe_dump(cfg))
    s = math.sqrt(0.5)
    for i in range(n):
        pose = {"qw": s, "qz": s, "x": 0.1 * i, "y": 0.2, "z": 0.3, "qx": 0.0, "qy": 0.0}
        (root / "poses" / f"{i}.yaml").write_text(yaml.safe_dump(pose))
        (root / "images" / f"{i}.png").write_bytes(PNG_1X1)
    return root


def test_ros_i_reads_values_and_setup(tmp_path) -> None:
    """Pose files become T_base_flange (qx..qw in any key order); static_camera sets the setup."""
    d = load_ros_industrial(write_ros_i(tmp_path / "a"))
    assert (len(d), d.setup, d.view_names) == (2, "eye_in_hand", ["0.png", "1.png"])
    np.testing.assert_allclose(d.T_base_flange[1, :3, 3], [0.1, 0.2, 0.3])
    np.testing.assert_allclose(
        d.T_base_flange[1, :3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=EXACT
    )
    assert d.camera["image_size"] == (1, 1)
    assert d.target["dictionary"] == "DICT_6X6_250"
    np.testing.assert_allclose(d.extra["initial_guess"]["T_flange_cam"][:3, 3], [0.1, 0, 0])
    e = load_dataset(write_ros_i(tmp_path / "b", static=True))
    assert e.setup == "eye_to_hand"
    assert set(e.extra["initial_guess"]) == {"T_base_cam"}


def _edit_yaml(path: Path, fn) -> None:
    data = yaml.safe_load(path.read_text())
    fn(data)
    path.write_text(yaml.safe_dump(data))


@pytest.mark.parametrize(
    "edit, match",
    [
        (lambda r: (r / "cal_data.yaml").unlink(), r"cal_data\.yaml: file not found"),
        (
            lambda r: (r / "cal_data.yaml").write_text("data: [\n"),
            r"cal_data\.yaml: .*invalid YAML",
        ),
        (lambda r: (r / "cal_data.yaml").write_text("- 1\n"), r"mapping at the top level"),
        (lambda r: _edit_yaml(r / "cal_data.yaml", lambda c: c.update(data=[])), r"under 'data'"),
        (
            lambda r: _edit_yaml(r / "cal_data.yaml", lambda c: c["data"][1].pop("image")),
            r"data\[1\]: expected a mapping with 'pose' and 'image'",
        ),
        (lambda r: (r / "poses" / "1.yaml").unlink(), r"poses/1\.yaml: file not found"),
        (lambda r: (r / "images" / "0.png").unlink(), r"data\[0\]: image not found"),
        (
            lambda r: _edit_yaml(r / "poses" / "1.yaml", lambda p: p.pop("qw")),
            r"1\.yaml: missing key\(s\) qw",
        ),
        (
            lambda r: _edit_yaml(r / "poses" / "0.yaml", lambda p: p.update(x="abc")),
            r"0\.yaml: x: expected a number, got 'abc'",
        ),
        (
            lambda r: _edit_yaml(r / "poses" / "0.yaml", lambda p: p.update(z=float("nan"))),
            r"0\.yaml: z: non-finite value",
        ),
        (
            lambda r: _edit_yaml(r / "poses" / "0.yaml", lambda p: p.update(qw=2.0)),
            r"0\.yaml: quaternion norm is",
        ),
        (lambda r: (r / "poses" / "0.yaml").write_text("- 1\n"), r"0\.yaml: expected a mapping"),
        (
            lambda r: _edit_yaml(r / "cal_data.yaml", lambda c: c.pop("intrinsics")),
            r"missing 'intrinsics'",
        ),
        (
            lambda r: _edit_yaml(r / "cal_data.yaml", lambda c: c["intrinsics"].pop("cy")),
            r"intrinsics: missing cy",
        ),
        (
            lambda r: _edit_yaml(r / "cal_data.yaml", lambda c: c.update(static_camera="yes")),
            r"static_camera must be true or false",
        ),
        (
            lambda r: _edit_yaml(
                r / "cal_data.yaml", lambda c: c["target_finder"].update(dictionary=99)
            ),
            r"unknown ArUco dictionary 99",
        ),
        (
            lambda r: _edit_yaml(
                r / "cal_data.yaml", lambda c: c["target_finder"].pop("aruco_marker_dim")
            ),
            r"target_finder \(CharucoGridTargetFinder\) lacks 'aruco_marker_dim'",
        ),
        (
            lambda r: (r / "images" / "1.png").write_bytes(png_bytes(2, 1)),
            r"images differ in size: 1x1 \(0\.png\), 2x1 \(1\.png\)",
        ),
    ],
)
def test_ros_i_errors(tmp_path, edit, match) -> None:
    """Each defect of a ROS-I data set raises DatasetError naming the file and the problem."""
    root = write_ros_i(tmp_path / "ds")
    edit(root)
    with pytest.raises(DatasetError, match=match):
        load_ros_industrial(root)


def test_ros_i_unknown_finder_is_noted(tmp_path) -> None:
    """An untranslated target_finder type leaves target None and says so in notes."""
    root = write_ros_i(tmp_path / "ds")
    _edit_yaml(root / "cal_data.yaml", lambda c: c["target_finder"].update(type="DotFinder"))
    d = load_ros_industrial(root)
    assert d.target is None
    assert any("'DotFinder' is not translated" in n for n in d.notes)


# ------------------------------------------------------------------ ETH streams


def _stream_rows(t: np.ndarray, T: np.ndarray) -> str:
    q = Rotation.from_matrix(T[:, :3, :3]).as_quat()  # x, y, z, w
    return "".join(
        ", ".join(repr(float(v)) for v in (ti, *p, *qi)) + "\n"
        for ti, p, qi in zip(t, T[:, :3, 3], q, strict=True)
    )


def screw(t: np.ndarray) -> np.ndarray:
    """Exact constant-rate motion: rotation 0.5 rad/s about a fixed axis, linear translation."""
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    T = np.tile(np.eye(4), (len(t), 1, 1))
    T[:, :3, :3] = Rotation.from_rotvec(np.outer(0.5 * t, axis)).as_matrix()
    T[:, :3, 3] = np.outer(t, [0.1, -0.2, 0.05]) + [0.5, 0.0, 0.8]
    return T


def write_eth(root: Path, t_rob=None, t_cam=None) -> tuple[Path, Path]:
    root.mkdir(parents=True, exist_ok=True)
    t_rob = np.arange(0.0, 10.01, 0.02) if t_rob is None else t_rob
    t_cam = np.arange(0.01, 10.0, 1 / 30) if t_cam is None else t_cam
    robot = root / "bag_base_link_hinge.csv"
    cam = root / "bag_target_ir.csv"
    robot.write_text(_stream_rows(t_rob, screw(t_rob)))
    T_target_cam = random_poses(np.random.default_rng(3), len(t_cam))
    cam.write_text(_stream_rows(t_cam, T_target_cam))
    return robot, cam


def test_interpolation_is_exact_on_constant_rate_motion() -> None:
    """Slerp + linear interpolation reproduces a constant-rate screw motion between samples."""
    t = np.linspace(0.0, 4.0, 9)
    tq = np.array([0.0, 0.1, 1.37, 2.5, 3.99, 4.0])
    np.testing.assert_allclose(interpolate_pose_stream(t, screw(t), tq), screw(tq), atol=EXACT)


def test_interpolation_refuses_to_extrapolate() -> None:
    """Query times outside the sampled span raise DatasetError."""
    t = np.linspace(0.0, 4.0, 9)
    with pytest.raises(DatasetError, match=r"t_query\[1\] = 4\.5 s is outside .* extrapolate"):
        interpolate_pose_stream(t, screw(t), [1.0, 4.5])
    with pytest.raises(DatasetError, match=r"need at least 2 samples"):
        interpolate_pose_stream(t[:1], screw(t[:1]), [0.0])


def test_interpolation_needs_increasing_times() -> None:
    """Repeated or decreasing sample times raise DatasetError naming the first bad pair."""
    t = np.array([0.0, 1.0, 1.0, 2.0])
    with pytest.raises(DatasetError, match=r"strictly increasing, got t\[1\] = 1\.0 s and t\[2\]"):
        interpolate_pose_stream(t, screw(t), [0.5])


def test_interpolation_matches_scipy_slerp() -> None:
    """On random poses at irregular times the result equals scipy's Slerp and np.interp."""
    from scipy.spatial.transform import Rotation, Slerp

    rng = np.random.default_rng(5)
    t = np.cumsum(rng.uniform(0.01, 0.2, 30))
    T = random_poses(rng, 30)
    tq = np.concatenate([t[[0, 11, -1]], rng.uniform(t[0], t[-1], 50)])
    out = interpolate_pose_stream(t, T, tq)
    R = Slerp(t, Rotation.from_matrix(T[:, :3, :3]))(tq).as_matrix()
    p = np.stack([np.interp(tq, t, T[:, i, 3]) for i in range(3)], axis=1)
    np.testing.assert_allclose(out[:, :3, :3], R, atol=1e-12)
    np.testing.assert_allclose(out[:, :3, 3], p, atol=1e-12)
    np.testing.assert_allclose(out[:3], T[[0, 11, -1]], atol=1e-12)


def test_ethz_reader_pairs_streams_and_inverts_camera_rows(tmp_path) -> None:
    """Robot rows are T_base_flange (interpolated); camera rows T_target_cam are inverted."""
    robot, cam = write_eth(tmp_path / "eth")
    d = load_ethz(tmp_path / "eth", every=10)
    _, T_target_cam, _ = read_pose_stream(cam)
    t_cam = d.extra["t_cam_s"]
    assert len(d) == len(range(0, len(T_target_cam), 10))
    np.testing.assert_allclose(d.T_base_flange, screw(t_cam), atol=1e-8)
    product = d.T_cam_target @ T_target_cam[::10]
    np.testing.assert_allclose(product, np.broadcast_to(np.eye(4), product.shape), atol=EXACT)
    assert detect_format(tmp_path / "eth") == "ethz"
    # the camera sample stamped t pairs with the robot at t + offset
    e = load_ethz(robot, cam, every=10, time_offset_s=-0.005)
    np.testing.assert_allclose(e.T_base_flange, screw(e.extra["t_cam_s"] - 0.005), atol=1e-8)


def test_ethz_drops_or_refuses_samples_outside_the_robot_span(tmp_path) -> None:
    """Camera samples beyond the robot stream are dropped with a note, or refused on request."""
    robot, cam = write_eth(tmp_path, t_rob=np.arange(1.0, 5.0, 0.02), t_cam=np.arange(0, 6, 0.5))
    d = load_ethz(robot, cam, every=1)
    np.testing.assert_allclose(d.extra["t_cam_s"], np.arange(1.0, 4.99, 0.5))
    np.testing.assert_allclose(d.extra["dropped_t_cam_s"], [0.0, 0.5, 5.0, 5.5])
    assert any("4 camera sample(s) outside" in n for n in d.notes)
    with pytest.raises(DatasetError, match=r"bag_target_ir\.csv: line 1: camera time 0\.0 s"):
        load_ethz(robot, cam, every=1, outside="error")
    with pytest.raises(DatasetError, match=r"no camera sample falls inside"):
        load_ethz(robot, cam, time_offset_s=100.0)


@pytest.mark.parametrize(
    "line, match",
    [
        ("1.0, 1, 2, 3, 0, 0, 0\n", r"line 2: expected 8 fields"),
        ("1.0, 1, 2, a, 0, 0, 0, 1\n", r"line 2: column z: 'a' is not a number"),
        ("1.0, 1, 2, 3, 0, 0, nan, 1\n", r"line 2: column qz: non-finite value"),
        ("1.0, 1, 2, 3, 0, 0, 0, 3\n", r"line 2: quaternion norm is 3"),
        ("0.5, 1, 2, 3, 0, 0, 0, 1\n", r"line 2: time stamp 0\.5 does not increase"),
    ],
)
def test_pose_stream_errors(tmp_path, line, match) -> None:
    """A malformed stream row raises DatasetError naming the file and line."""
    p = tmp_path / "s.csv"
    p.write_text("0.5, 1, 2, 3, 0, 0, 0, 1\n" + line)
    with pytest.raises(DatasetError, match=r"s\.csv: " + match):
        read_pose_stream(p)


def test_ethz_argument_and_layout_errors(tmp_path) -> None:
    """Missing files, an incomplete folder and bad options raise DatasetError."""
    robot, cam = write_eth(tmp_path / "eth")
    with pytest.raises(DatasetError, match=r"needs its camera stream"):
        load_ethz(robot)
    with pytest.raises(DatasetError, match=r"every: expected a positive integer, got 0"):
        load_ethz(robot, cam, every=0)
    with pytest.raises(DatasetError, match=r"outside: expected 'drop' or 'error'"):
        load_ethz(robot, cam, outside="clip")
    with pytest.raises(DatasetError, match=r"time_offset_s: expected a finite number"):
        load_ethz(robot, cam, time_offset_s=float("nan"))
    with pytest.raises(DatasetError, match=r"nope\.csv: file not found"):
        load_ethz(robot, tmp_path / "nope.csv")
    cam.unlink()
    with pytest.raises(DatasetError, match=r"expected exactly two CSV streams.*found: bag_base"):
        load_ethz(tmp_path / "eth")
    (tmp_path / "h.csv").write_text("t,x,y,z,qx,qy,qz,qw\n1.5,1,2,3,0,0,0,1\n")
    t, T, lines = read_pose_stream(tmp_path / "h.csv")
    assert (t.tolist(), lines) == ([1.5], [2])
    (tmp_path / "e.csv").write_text("# nothing\n")
    with pytest.raises(DatasetError, match=r"e\.csv: no data rows"):
        read_pose_stream(tmp_path / "e.csv")


# ------------------------------------------------------------------ fishros


def test_fishros_values(tmp_path) -> None:
    """hand/eye lines: metres, degrees, R = Rz(rz) Ry(ry) Rx(rx), neither inverted."""
    p = tmp_path / "f.csv"
    p.write_text("hand,1,2,3,0,0,90\neye,0.1,0.2,0.3,90,0,0\n\nresult:\n[[1 0]]\n")
    d = load_fishros(p)
    np.testing.assert_allclose(d.T_base_flange[0, :3, 3], [1, 2, 3])
    np.testing.assert_allclose(
        d.T_base_flange[0, :3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=EXACT
    )
    np.testing.assert_allclose(
        d.T_cam_target[0, :3, :3], [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=EXACT
    )
    assert d.extra["skipped_lines"] == [4, 5]
    assert d.view_names == ["pair00"]


@pytest.mark.parametrize(
    "content, match",
    [
        ("hand,1,2,3,0,0,0\nhand,1,2,3,0,0,0\n", r"line 2: 'hand' line follows the 'hand' line 1"),
        ("eye,1,2,3,0,0,0\n", r"line 1: 'eye' line without a preceding 'hand' line"),
        ("hand,1,2,3,0,0,0\neye,1,2,3,0,0,0\nhand,1,2,3,0,0,0\n", r"line 3: 'hand' line without"),
        ("hand,1,2,3,0,0\n", r"line 1: expected 7 fields \(hand,x,y,z,rx,ry,rz\), got 6"),
        ("hand,1,2,3,0,0,0\neye,1,2,3,0,x,0\n", r"line 2: column ry: 'x' is not a number"),
        ("hand,1,2,inf,0,0,0\neye,1,2,3,0,0,0\n", r"line 1: column z: non-finite value"),
        ("something else\n", r"no hand/eye pairs found"),
    ],
)
def test_fishros_errors(tmp_path, content, match) -> None:
    """Each defect of a fishros file raises DatasetError naming the file and line."""
    p = tmp_path / "f.csv"
    p.write_text(content)
    with pytest.raises(DatasetError, match=r"f\.csv: " + match):
        load_fishros(p)


def test_fishros_path_errors(tmp_path) -> None:
    """A missing file, or a folder instead of one file, is refused."""
    with pytest.raises(DatasetError, match=r"x\.csv: file not found"):
        load_fishros(tmp_path / "x.csv")
    (tmp_path / "a.csv").write_text("hand,1,2,3,0,0,0\neye,1,2,3,0,0,0\n")
    with pytest.raises(DatasetError, match=r"is one CSV file; pass one of: a\.csv"):
        load_fishros(tmp_path)


# ------------------------------------------------------------------ native


def make_dataset(rng, tmp_path: Path, images: bool) -> Dataset:
    paths = None
    if images:
        (tmp_path / "src").mkdir()
        paths = []
        for i in range(4):
            paths.append(tmp_path / "src" / f"v{i}.png")
            paths[-1].write_bytes(PNG_1X1)
    return Dataset(
        name="synthetic",
        setup="eye_to_hand",
        T_base_flange=random_poses(rng, 4),
        T_cam_target=None if images else random_poses(rng, 4),
        image_paths=paths,
        view_names=[f"v{i}.png" for i in range(4)],
        camera={"K": [[600, 0, 320], [0, 600, 240], [0, 0, 1]], "dist": [0.1, -0.2, 0, 0, 0.01]},
        target={"type": "chessboard", "rows": 7, "cols": 9, "square_m": 0.025},
        source=tmp_path,
        notes=["made up"],
    )


@pytest.mark.parametrize("images", [True, False])
@pytest.mark.parametrize("preset", ["native", "abb", "fanuc", "ur"])
def test_native_round_trip(rng, tmp_path, images, preset) -> None:
    """save_native then load_native reproduces poses, names, camera, target, notes and images."""
    d = make_dataset(rng, tmp_path, images)
    save_native(d, tmp_path / "out", convention=PoseConvention.preset(preset, inverse=True))
    e = load_native(tmp_path / "out")
    np.testing.assert_allclose(e.T_base_flange, d.T_base_flange, atol=EXACT)
    if images:
        assert e.T_cam_target is None
        assert [p.parent for p in e.image_paths] == [tmp_path / "out" / "images"] * 4
    else:
        np.testing.assert_allclose(e.T_cam_target, d.T_cam_target, atol=EXACT)
    assert (e.name, e.setup, e.view_names, e.notes, e.target) == (
        d.name,
        d.setup,
        d.view_names,
        d.notes,
        d.target,
    )
    np.testing.assert_allclose(e.camera["dist"], d.camera["dist"])
    with pytest.raises(DatasetError, match=r"already exists \(pass overwrite=True"):
        save_native(d, tmp_path / "out")
    save_native(d, tmp_path / "out", overwrite=True)


def test_native_hand_written_kuka_table(tmp_path) -> None:
    """A hand-written dataset.yaml with a KUKA table in mm/deg loads in metres."""
    (tmp_path / "dataset.yaml").write_text(
        "format: handeye-dataset\nversion: 1\nsetup: eye_in_hand\n"
        "robot_poses: {file: robot.txt, convention: {preset: kuka}}\n"
    )
    (tmp_path / "robot.txt").write_text("view x y z a b c\nfirst 1000 0 500 90 0 0\n")
    d = load_dataset(tmp_path)
    assert d.view_names == ["first"] and d.name == tmp_path.name
    np.testing.assert_allclose(d.T_base_flange[0, :3, 3], [1.0, 0.0, 0.5])
    np.testing.assert_allclose(
        d.T_base_flange[0, :3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=EXACT
    )


def _native(tmp_path: Path, rng) -> Path:
    d = make_dataset(rng, tmp_path, images=True)
    d.T_cam_target = random_poses(rng, 4)
    save_native(d, tmp_path / "n")
    return tmp_path / "n"


@pytest.mark.parametrize(
    "edit, match",
    [
        (lambda r: (r / "dataset.yaml").unlink(), r"dataset\.yaml: file not found"),
        (lambda r: _edit_yaml(r / "dataset.yaml", lambda c: c.update(format="x")), r"format:"),
        (lambda r: _edit_yaml(r / "dataset.yaml", lambda c: c.update(version=2)), r"version:"),
        (lambda r: _edit_yaml(r / "dataset.yaml", lambda c: c.pop("setup")), r"key 'setup'"),
        (
            lambda r: _edit_yaml(r / "dataset.yaml", lambda c: c.update(setup="eye_on_base")),
            r"setup must be 'eye_in_hand' or 'eye_to_hand'",
        ),
        (
            lambda r: _edit_yaml(r / "dataset.yaml", lambda c: c.update(robot_poses="poses.csv")),
            r"robot_poses: expected a mapping with 'file'",
        ),
        (
            lambda r: _edit_yaml(
                r / "dataset.yaml", lambda c: c["robot_poses"].update(convention={"order": 1})
            ),
            r"robot_poses: convention: pose convention: unknown key",
        ),
        (
            lambda r: _edit_yaml(
                r / "dataset.yaml", lambda c: c["robot_poses"].update(convention={"preset": "x"})
            ),
            r"robot_poses: convention: preset: unknown name 'x'",
        ),
        (lambda r: (r / "poses.csv").unlink(), r"poses\.csv: file not found"),
        (lambda r: (r / "images" / "v2.png").unlink(), r"poses\.csv: data row 3: image not found"),
        (
            lambda r: _edit_yaml(r / "dataset.yaml", lambda c: c.update(images="pics")),
            r"images: folder not found",
        ),
        (
            lambda r: (r / "cam_target.csv").write_text(
                (r / "cam_target.csv").read_text().replace("v1.png", "v9.png")
            ),
            r"cam_target\.csv: view names differ from poses\.csv .*data row 2",
        ),
        (
            lambda r: (r / "poses.csv").write_text(
                (r / "poses.csv").read_text().replace("v3.png,", "v3.png,nan,")
            ),
            r"poses\.csv: line 5: expected 8 fields, got 9",
        ),
        (
            lambda r: _edit_yaml(r / "dataset.yaml", lambda c: c["camera"].update(K=[[1, 0]])),
            r"dataset\.yaml: .*camera: K must be a finite 3x3 matrix",
        ),
        (
            lambda r: _edit_yaml(r / "dataset.yaml", lambda c: c["target"].update(square_m=25.0)),
            r"target: square_m = 25\.0 m is implausibly large",
        ),
    ],
)
def test_native_errors(tmp_path, rng, edit, match) -> None:
    """Each defect of a native data set raises DatasetError naming the file and the problem."""
    root = _native(tmp_path, rng)
    edit(root)
    with pytest.raises(DatasetError, match=match):
        load_native(root)


def test_save_native_refuses_duplicate_image_names(tmp_path, rng) -> None:
    """Two images with one file name cannot share images/."""
    d = make_dataset(rng, tmp_path, images=True)
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "v0.png").write_bytes(PNG_1X1)
    d.image_paths[1] = tmp_path / "other" / "v0.png"
    with pytest.raises(DatasetError, match=r"images share file names \['v0\.png'\]"):
        save_native(d, tmp_path / "out")


# ------------------------------------------------------------------ Dataset and detection


def test_dataset_validation(rng, tmp_path) -> None:
    """The Dataset constructor refuses inconsistent or malformed content."""
    T = random_poses(rng, 3)
    kw = dict(
        name="d",
        setup="eye_in_hand",
        T_base_flange=T,
        T_cam_target=None,
        image_paths=None,
        view_names=["a", "b", "c"],
        camera=None,
        target=None,
        source=tmp_path,
    )
    assert len(Dataset(**kw)) == 3
    cases = [
        ({"setup": "eye_on_hand"}, DatasetError, r"setup must be"),
        ({"T_cam_target": T[:2]}, DatasetError, r"3 robot poses but 2 camera poses"),
        ({"view_names": ["a", "b"]}, DatasetError, r"3 views but 2 view names"),
        ({"view_names": ["a", "b", "a"]}, DatasetError, r"duplicate view names \['a'\]"),
        ({"image_paths": ["x.png"]}, DatasetError, r"3 views but 1 images"),
        ({"T_base_flange": T[:, :3]}, InvalidPoseError, r"T_base_flange: expected shape"),
        ({"camera": {"dist": [0] * 5}}, DatasetError, r"camera: missing 'K'"),
        ({"camera": {"K": np.eye(3), "dist": [0] * 3}}, DatasetError, r"dist must hold 4, 5"),
        (
            {"camera": {"K": np.eye(3), "image_size": (640.5, 480)}},
            DatasetError,
            r"image_size must be \(width, height\)",
        ),
        ({"camera": {"K": -np.eye(3)}}, DatasetError, r"fx, fy > 0"),
        ({"target": {"type": "dots"}}, DatasetError, r"target: type must be one of"),
        ({"target": {"type": "chessboard", "rows": 0}}, DatasetError, r"rows must be a positive"),
        (
            {"target": {"type": "chessboard", "square_m": -1}},
            DatasetError,
            r"square_m must be a positive",
        ),
    ]
    for change, err, match in cases:
        with pytest.raises(err, match=match):
            Dataset(**{**kw, **change})
    with pytest.raises(DatasetError, match=r"d: no views"):
        Dataset(**{**kw, "T_base_flange": np.zeros((0, 4, 4)), "view_names": []})
    sub = Dataset(**kw).subset([2, 0], note="kept two")
    assert sub.view_names == ["c", "a"] and sub.notes == ["kept two"]
    np.testing.assert_allclose(sub.T_base_flange, T[[2, 0]])


def test_detect_format_errors(tmp_path) -> None:
    """Unrecognised paths raise DatasetError naming what was found and what is expected."""
    with pytest.raises(DatasetError, match=r"no such file or folder"):
        detect_format(tmp_path / "missing")
    (tmp_path / "readme.txt").write_text("hello")
    with pytest.raises(
        DatasetError, match=r"no data set recognised; found: readme\.txt; expected"
    ):
        load_dataset(tmp_path)
    with pytest.raises(DatasetError, match=r"readme\.txt: not a recognised data-set file"):
        load_dataset(tmp_path / "readme.txt")
    robot, _ = write_eth(tmp_path / "eth")
    with pytest.raises(DatasetError, match=r"needs its pair"):
        load_dataset(robot)
    (tmp_path / "eth" / "third_target_x.csv").write_text(robot.read_text())
    with pytest.raises(DatasetError, match=r"3 pose-stream CSV file\(s\), an ETH pair needs"):
        load_dataset(tmp_path / "eth")
    for name in ("a.csv", "b.csv"):
        (tmp_path / "fr" / name).parent.mkdir(exist_ok=True)
        (tmp_path / "fr" / name).write_text("hand,1,2,3,0,0,0\neye,1,2,3,0,0,0\n")
    with pytest.raises(DatasetError, match=r"2 fishros CSV files: a\.csv, b\.csv; pass one"):
        load_dataset(tmp_path / "fr")
    assert detect_format(tmp_path / "fr" / "a.csv") == "fishros"
    (tmp_path / "fr" / "b.csv").unlink()
    assert len(load_dataset(tmp_path / "fr")) == 1


def test_presets_are_the_documented_ones() -> None:
    """The presets carry the units and rotation kinds the docs state."""
    assert (PRESETS["abb"].length_unit, PRESETS["abb"].quat_order) == ("mm", "wxyz")
    assert (PRESETS["kuka"].euler_seq, PRESETS["kuka"].angle_unit) == ("ZYX", "deg")
    assert (PRESETS["fanuc"].euler_seq, PRESETS["fanuc"].length_unit) == ("xyz", "mm")
    assert (PRESETS["ur"].rotation, PRESETS["ur"].angle_unit) == ("rotvec", "rad")
