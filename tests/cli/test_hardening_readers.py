"""Hostile files for the readers (issue 24, round 2): bags of random bytes, result files that
parse but lie, numbers Python's ``float`` reads too kindly, text with a BOM or a NUL, complex
arrays, errors naming temporary folders. Each case: the refusal in one line naming what is
wrong, and nothing of the user's touched."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from test_hardening import FAST, _capture, _edit_yaml, _fail, _native, _no_partial

import handeye
from handeye.errors import DatasetError, InvalidPoseError, ResultFileError
from handeye.geometry.so3 import quat_wxyz_from_matrix
from handeye.io import load_dataset
from handeye.io.result_file import SCHEMA_VERSION, load_result, pose_entry
from helpers import png_bytes


def _snapshot(root: Path) -> dict[str, bytes]:
    """Every file under ``root`` (or ``root`` itself) with its bytes."""
    files = [root] if root.is_file() else sorted(p for p in root.rglob("*") if p.is_file())
    return {str(p): p.read_bytes() for p in files}


# ------------------------------------------------------------------ bags


@pytest.mark.parametrize("name", ["capture.bag", "capture.db3", "capture.mcap"])
def test_random_bytes_as_a_bag(tmp_path, capsys, name) -> None:
    """Random bytes named as a ROS 1 or ROS 2 bag: one line naming the file as not a readable
    bag (not the UnicodeDecodeError of rosbags' ROS 1 header parser); the file untouched."""
    bag = tmp_path / name
    bag.write_bytes(np.random.default_rng(3).bytes(4096))
    before = _snapshot(bag)
    out = tmp_path / "out"
    argv = ["calibrate", str(bag), "--out", str(out), "--target-pose-topic", "/board", *FAST]
    err = _fail(capsys, argv, rf"{name}: not a readable ROS 1 or ROS 2 bag \(")
    assert "Traceback" not in err
    assert _snapshot(bag) == before
    _no_partial(tmp_path, out)


# ------------------------------------------------------------------ result.json


def _result(**changes) -> dict:
    """A result.json's content that load_result reads (an eye-in-hand X and Y, a verdict, the
    data set one folder up), with ``changes`` applied to its top-level keys."""
    cap = _capture()
    data = {
        "schema_version": SCHEMA_VERSION,
        "setup": "eye_in_hand",
        "hand_eye": "T_flange_cam",
        "constant": "T_base_target",
        "T_flange_cam": pose_entry(cap.X_true, "T_flange_cam"),
        "T_base_target": pose_entry(cap.Y_true, "T_base_target"),
        "dataset": {"name": "set", "path": "../set", "folder": "../set"},
        "verdict": {"level": "good", "reason": "fits"},
        "views": [{"file": "images/v0.png"}],
    }
    data.update(changes)
    return data


def _refused(f: Path, match: str) -> None:
    """load_result refuses ``f`` in one line naming it and ``match``; ``f`` is unchanged."""
    before = f.read_bytes()
    with pytest.raises(ResultFileError, match=match) as exc:
        load_result(f)
    message = str(exc.value)
    assert "\n" not in message and message.startswith(f"{f}: ") and len(message) < 400
    assert f.read_bytes() == before


def _moved(block: dict, dx: float) -> dict:
    """The pose block with its matrix moved by dx metres in x (its other forms left)."""
    matrix = [list(r) for r in block["matrix"]]
    matrix[0][3] += dx
    return {**block, "matrix": matrix}


def _retyped(block: dict, value) -> dict:
    return {**block, "matrix": [[value] * 4 for _ in range(4)]}


def test_valid_result_file_loads(tmp_path) -> None:
    """The reference content of these cases loads (so each refusal below is its one change)."""
    f = tmp_path / "result.json"
    f.write_text(json.dumps(_result()))
    saved = load_result(f)
    assert saved.verdict == "good" and saved.frames == ("T_flange_cam", "T_base_target")
    assert saved.resolve("images/v0.png") == tmp_path.parent / "set" / "images" / "v0.png"


def _ragged(d: dict) -> dict:
    block = d["T_flange_cam"]
    return {"T_flange_cam": {**block, "matrix": [*block["matrix"][:3], [0.0, 0.0, 1.0]]}}


def _quat_off(d: dict) -> dict:
    block = d["T_flange_cam"]
    x, y, z, w = block["quat_xyzw"]
    return {"T_flange_cam": {**block, "quat_xyzw": [y, x, z, w]}}


RESULT_CASES = {
    "ragged matrix": (_ragged, r"T_flange_cam\.matrix\[3\]: expected 4 numbers, got list"),
    "verdict a string": (lambda d: {"verdict": "good"}, r"verdict: expected null or \{level"),
    "verdict level unknown": (
        lambda d: {"verdict": {"level": "great", "reason": ""}},
        r"verdict: expected null or",
    ),
    "quat_xyzw disagrees": (_quat_off, r"T_flange_cam\.quat_xyzw: disagrees with matrix"),
    "matrix moved, forms not": (
        lambda d: {"T_base_target": _moved(d["T_base_target"], 0.05)},
        r"T_base_target\.xyz_m: disagrees with matrix \(its translation, m\) by 0\.05",
    ),
    "1e300 m": (
        lambda d: {"T_flange_cam": _moved(d["T_flange_cam"], 1e300)},
        r"T_flange_cam\.matrix: translation 1e\+300 m is beyond 100 m",
    ),
    "strings": (
        lambda d: {"T_flange_cam": _retyped(d["T_flange_cam"], "1")},
        r"T_flange_cam\.matrix\[0\]\[0\]: expected a number, got str '1'",
    ),
    "booleans": (
        lambda d: {"T_flange_cam": _retyped(d["T_flange_cam"], True)},
        r"T_flange_cam\.matrix\[0\]\[0\]: expected a number, got bool",
    ),
    "setup not a string": (lambda d: {"setup": ["eye_in_hand"]}, r"setup: expected 'eye_in_"),
    "hand_eye of the other setup": (
        lambda d: {"hand_eye": "T_base_cam"},
        r"hand_eye: str 'T_base_cam' is not the eye_in_hand transform 'T_flange_cam'",
    ),
    "version not a string": (
        lambda d: {"schema_version": 1.2},
        r"schema_version '1\.2' is not MAJOR\.MINOR",
    ),
    "dataset.folder elsewhere": (
        lambda d: {"dataset": {"name": "x", "path": "../set", "folder": "../etc/passwd"}},
        r"dataset\.folder: '\.\./etc/passwd' is neither dataset\.path '\.\./set' nor its folder",
    ),
    "dataset.folder absolute": (
        lambda d: {"dataset": {"name": "x", "path": "/etc/passwd", "folder": "/etc"}},
        r"dataset\.path: '/etc/passwd' is absolute",
    ),
}


@pytest.mark.parametrize("case", RESULT_CASES)
def test_result_file_fields_are_checked(tmp_path, case) -> None:
    """A result.json that parses but whose fields are of the wrong type or shape, disagree
    with each other (matrix, xyz_m, quat_xyzw, quat_wxyz, rpy_deg) or lie beyond 100 m: one
    line naming the file and the field, the file untouched."""
    edit, match = RESULT_CASES[case]
    f = tmp_path / "result.json"
    f.write_text(json.dumps(_result(**edit(_result()))))
    _refused(f, match)


def test_result_file_duplicate_keys(tmp_path) -> None:
    """A duplicated key (the last one X moved 5 m, which json.loads would keep silently) is
    refused, naming the key."""
    d = _result()
    moved = json.dumps(_moved(d["T_flange_cam"], 5.0))
    text = json.dumps(d)[:-1] + f', "T_flange_cam": {moved}}}'
    f = tmp_path / "result.json"
    f.write_text(text)
    _refused(f, r"duplicate key 'T_flange_cam'")


def test_result_file_nan_constant(tmp_path) -> None:
    """NaN (which Python's json reads, and the format never writes) is refused by name."""
    f = tmp_path / "result.json"
    f.write_text(json.dumps(_result()).replace('"views"', '"notes": NaN, "views"'))
    _refused(f, r"NaN is not a JSON number")


def test_result_file_deep_nesting_refused_before_parsing(tmp_path, monkeypatch) -> None:
    """200,000 nested arrays (a RecursionError in json.loads) are refused by their depth
    before the parser runs."""
    deep = "[" * 200_000 + "]" * 200_000
    f = tmp_path / "result.json"
    f.write_text(json.dumps(_result())[:-1] + f', "notes": {deep}}}')

    def never(*a, **k):
        raise AssertionError("parsed")

    monkeypatch.setattr(json, "loads", never)
    _refused(f, r"nested 200001 deep, more than the 32")


def test_result_file_size_refused_before_reading(tmp_path, monkeypatch) -> None:
    """A result.json over the size limit is refused from its size, without reading it."""
    import handeye.io.result_file as rf

    f = tmp_path / "result.json"
    f.write_text(json.dumps(_result()))
    monkeypatch.setattr(rf, "RESULT_MAX_BYTES", 100)
    monkeypatch.setattr(Path, "read_bytes", lambda self: pytest.fail("read"))
    with pytest.raises(ResultFileError, match=r"bytes, more than the 100 a result\.json"):
        load_result(f)


def test_result_file_paths_stay_in_the_data_set(tmp_path) -> None:
    """resolve() refuses a view file leading out of dataset.folder (.., absolute) and a
    dataset.folder that is a file (../etc/passwd-like); a data set beside the output folder
    ('..', as the writer writes it) resolves."""
    (tmp_path / "secret.txt").write_text("keep")
    f = tmp_path / "out" / "result.json"
    f.parent.mkdir()
    f.write_text(json.dumps(_result()))
    saved = load_result(f)
    for bad in ("../../secret.txt", "/etc/passwd", "images/../../x"):
        with pytest.raises(ResultFileError, match=r"is not a path inside dataset\.folder"):
            saved.resolve(bad)
    f.write_text(json.dumps(_result(dataset={"name": "s", "path": "..", "folder": ".."})))
    assert load_result(f).resolve("secret.txt") == tmp_path / "secret.txt"
    d = {"name": "s", "path": "../secret.txt", "folder": "../secret.txt"}
    f.write_text(json.dumps(_result(dataset=d)))
    with pytest.raises(ResultFileError, match=r"dataset\.folder '\.\./secret\.txt' is a file"):
        load_result(f).resolve("x.png")
    assert (tmp_path / "secret.txt").read_text() == "keep"


# ------------------------------------------------------------------ numbers in text


@pytest.mark.parametrize("value", ["0.5_0", "1_000", "\u0661.5"])
def test_number_spellings_float_accepts_are_refused(tmp_path, capsys, value) -> None:
    """A pose table field that Python's float reads (0.5_0 as 0.50, Arabic-Indic digits) but
    no table writes: one line naming the file, line and column; the table untouched."""
    root = _native(tmp_path / "d")
    table = root / "poses.csv"
    lines = table.read_text().splitlines()
    fields = lines[3].split(",")
    fields[1] = value
    lines[3] = ",".join(fields)
    table.write_text("\n".join(lines) + "\n", encoding="utf-8")
    before = _snapshot(root)
    out = tmp_path / "out"
    _fail(
        capsys,
        ["calibrate", str(root), "--out", str(out), *FAST],
        rf"poses\.csv: line 4: column x: '{value}' is not a number",
    )
    assert _snapshot(root) == before
    _no_partial(tmp_path, out)


def _transform_msg(T: np.ndarray, x) -> dict:
    """A geometry_msgs/Transform mapping of T, its translation.x replaced by ``x``."""
    w, qx, qy, qz = (float(v) for v in quat_wxyz_from_matrix(T[:3, :3]))
    t = [float(v) for v in T[:3, 3]]
    return {
        "translation": {"x": x, "y": t[1], "z": t[2]},
        "rotation": {"x": qx, "y": qy, "z": qz, "w": w},
    }


def _capture_tool_files(root: Path, x) -> tuple[Path, Path]:
    """An easy_handeye SampleList and an easy_handeye2 .samples file of the same 4 samples,
    the first robot transform's x written as ``x``."""
    cap = _capture(n=4)
    F, C = cap.T_base_flange, cap.T_cam_target
    robot = [_transform_msg(T, x if i == 0 else float(T[0, 3])) for i, T in enumerate(F)]
    cam = [_transform_msg(T, float(T[0, 3])) for T in C]
    root.mkdir(exist_ok=True)
    ros1 = root / "samples.yaml"
    doc1 = {"samples": {"hand_world_samples": robot, "camera_marker_samples": cam}}
    ros1.write_text(yaml.safe_dump(doc1))
    ros2 = root / "cell.samples"
    samples = [{"robot": r, "tracking": c} for r, c in zip(robot, cam, strict=True)]
    ros2.write_text(
        yaml.safe_dump({"parameters": {"calibration_type": "eye_in_hand"}, "samples": samples})
    )
    return ros1, ros2


def test_capture_tools_share_one_number_rule(tmp_path) -> None:
    """easy_handeye and easy_handeye2 read a quoted number by the same rule: '1e-05' (a string
    to YAML 1.1, as Python's str prints small floats) reads in both; '0.5_0' and '0x1' are
    refused by both, naming the field; the files untouched."""
    ros1, ros2 = _capture_tool_files(tmp_path / "ok", "1e-05")
    assert load_dataset(ros1, setup="eye_in_hand").T_base_flange[0, 0, 3] == 1e-05
    assert load_dataset(ros2).T_base_flange[0, 0, 3] == 1e-05
    for k, value in enumerate(("0.5_0", "0x1")):
        ros1, ros2 = _capture_tool_files(tmp_path / f"bad{k}", value)
        before = {**_snapshot(ros1), **_snapshot(ros2)}
        cases = (
            (ros1, {"setup": "eye_in_hand"}, "hand_world_samples"),
            (ros2, {}, r"samples\[\]\.robot"),
        )
        for f, kw, where in cases:
            match = rf"{where}\[0\]: translation\.x: expected a number, got '{value}'"
            with pytest.raises(DatasetError, match=match):
                load_dataset(f, **kw)
        assert {**_snapshot(ros1), **_snapshot(ros2)} == before


def test_utf8_bom_table_reads_all_rows(tmp_path) -> None:
    """Excel's "CSV UTF-8" (a byte-order mark before the header) reads every row (already so
    on main: text_lines decodes utf-8-sig; kept as a test)."""
    root = _native(tmp_path / "d")
    for name in ("poses.csv", "cam_target.csv"):
        table = root / name
        table.write_bytes(b"\xef\xbb\xbf" + table.read_bytes())
    data = load_dataset(root)
    assert data.n_views == 10
    np.testing.assert_allclose(data.T_base_flange, _capture().T_base_flange, atol=1e-12)


def test_nul_byte_in_a_table_names_the_line(tmp_path, capsys) -> None:
    """A NUL byte in a pose table: one line naming the file and the line it is on (not a
    misleading header or 'no data rows' message); the table untouched, no --out."""
    root = _native(tmp_path / "d")
    table = root / "poses.csv"
    lines = table.read_bytes().split(b"\n")
    lines[5] = lines[5][:10] + b"\x00" + lines[5][10:]
    table.write_bytes(b"\n".join(lines))
    before = _snapshot(root)
    out = tmp_path / "out"
    _fail(
        capsys,
        ["calibrate", str(root), "--out", str(out), *FAST],
        r"poses\.csv: line 6: a NUL byte \(offset \d+\)",
    )
    assert _snapshot(root) == before
    _no_partial(tmp_path, out)


# ------------------------------------------------------------------ arrays and options


@pytest.mark.parametrize(
    ("kind", "dtype"),
    [("complex", "complex128"), ("str", "<U"), ("object", "object"), ("bool", "bool")],
)
def test_api_refuses_arrays_of_other_kinds(kind, dtype) -> None:
    """calibrate() refuses complex (whose imaginary part a cast drops), string ('0.5_0' would
    read as 0.5), object and boolean arrays, naming the argument and the dtype; the caller's
    array is not modified."""
    cap = _capture()
    F = cap.T_base_flange.astype(kind)
    if kind == "complex":
        F = F + 1e-3j
    copy = F.copy()
    with pytest.raises(
        InvalidPoseError,
        match=rf"^T_base_flange: cannot be read as a numeric array: expected real .*{dtype}",
    ):
        handeye.calibrate(F, cap.T_cam_target, "eye_in_hand", method="park")
    assert (F == copy).all()
    with pytest.raises(InvalidPoseError, match=r"^T_cam_target: .*cannot be read as a numeric"):
        handeye.calibrate(cap.T_base_flange, [[[1.0]], [1.0, 2.0]], "eye_in_hand")


@pytest.mark.parametrize(
    ("values", "named"), [("0 0 0 nan 0 0 1", "QX = nan"), ("inf 0 0 0 0 0 1", "X = inf")]
)
def test_camera_link_to_optical_names_the_non_finite_number(
    tmp_path, capsys, values, named
) -> None:
    """--camera-link-to-optical with a NaN or an infinity names that number (not the
    quaternion's norm), before any work: no --out."""
    root = _native(tmp_path / "d")
    out = tmp_path / "out"
    _fail(
        capsys,
        [
            "calibrate",
            str(root),
            "--out",
            str(out),
            "--camera-link-to-optical",
            *values.split(),
            *FAST,
        ],
        rf"--camera-link-to-optical: {named} is not a finite number",
    )
    _no_partial(tmp_path, out)


# ------------------------------------------------------------------ no temporary names


def _damaged_image_bag(path: Path, monkeypatch) -> Path:
    """A ROS 2 bag of 4 robot stops whose compressed frames (PNG) are cut short at 40 bytes."""
    pytest.importorskip("rosbags")
    import cv2

    from handeye.geometry.se3 import invert
    from handeye.io.bag_write import BagContent, write_bag
    from handeye.simulation import default_ground_truth, random_camera_poses
    from handeye.simulation.streams import stop_and_go

    X, Y = default_ground_truth("eye_in_hand")
    motion = stop_and_go(
        Y @ random_camera_poses(4, np.random.default_rng(14)) @ invert(X), 0.4, 0.3
    )
    t_r = np.arange(0.0, motion.duration_s, 0.02)
    t_c = np.arange(0.02, motion.duration_s - 0.05, 0.1)
    content = BagContent(
        tf=[
            (float(t), "base_link", "tool0", T)
            for t, T in zip(t_r, motion.pose_at(t_r), strict=True)
        ],
        images=[(float(t), np.full((48, 64), 128, np.uint8)) for t in t_c],
        compressed=True,
        camera={
            "K": np.array([[50.0, 0, 32], [0, 50, 24], [0, 0, 1]]),
            "dist": np.zeros(5),
            "image_size": (64, 48),
        },
    )
    encode = cv2.imencode
    with monkeypatch.context() as m:
        m.setattr(cv2, "imencode", lambda ext, img, *a: (True, encode(ext, img)[1][:40]))
        return write_bag(path, content)


def test_errors_name_the_bag_not_the_staging_folder(tmp_path, capsys, monkeypatch) -> None:
    """A bag's frames are written into the staging --out, which goes with the error: the error
    names the bag and the frame, not a file in that removed folder; the bag untouched."""
    bag = _damaged_image_bag(tmp_path / "capture", monkeypatch)
    before = _snapshot(bag)
    out = tmp_path / "out"
    argv = [
        "calibrate",
        str(bag),
        "--out",
        str(out),
        "--image-topic",
        "/camera/image_raw/compressed",
        "--camera-info-topic",
        "/camera/camera_info",
        "--target",
        "{type: chessboard, rows: 4, cols: 5, square_m: 0.02}",
        *FAST,
    ]
    err = _fail(capsys, argv, rf"unreadable: {bag}: frame t\d+\.png: unreadable image")
    assert ".partial-" not in err and "bag_images" not in err
    assert _snapshot(bag) == before
    _no_partial(tmp_path, out)


def test_dataset_init_error_names_the_files_it_would_write(tmp_path, capsys, monkeypatch) -> None:
    """dataset init reads its files back from temporary ones before writing them: an error
    there names dataset.yaml / poses.csv, not the removed temporary files; nothing written."""
    import handeye.io.native

    folder = tmp_path / "set"
    (folder / "images").mkdir(parents=True)
    (folder / "poses").mkdir()
    for i in range(3):
        (folder / "images" / f"{i}.png").write_bytes(png_bytes(64, 48))
        T = np.eye(4)
        T[:3, 3] = [0.1 * i, 0.2, 0.3]
        np.savetxt(folder / "poses" / f"{i}.txt", T)
    before = _snapshot(folder)

    def refuses(probe: Path):
        table = probe.parent / yaml.safe_load(probe.read_text())["robot_poses"]["file"]
        raise DatasetError(f"{table}: line 2: column x: '1,5' is not a number (via {probe})")

    monkeypatch.setattr(handeye.io.native, "load_native", refuses)
    argv = [
        "dataset",
        "init",
        str(folder),
        "--poses",
        str(folder / "poses"),
        "--target",
        "{type: chessboard, rows: 4, cols: 5, square_m: 0.02}",
    ]
    err = _fail(
        capsys, argv, rf"{folder / 'poses.csv'}: line 2: .* \(via {folder / 'dataset.yaml'}\)"
    )
    assert ".handeye-init-" not in err and "nothing was" in err
    assert _snapshot(folder) == before


# ------------------------------------------------------------------ what the fuzz suite found


@pytest.mark.parametrize(
    ("content", "match"),
    [
        ("type: chessb\xe4rd\n".encode("latin-1"), r"target\.yaml: line 1: not UTF-8 text"),
        (b"type: [chessboard]\nrows: 4\n", r"--target: target type: expected one of"),
        (
            b"{type: charuco, squares_x: 5, squares_y: 4, square_m: 0.03, marker_m: 0.02, "
            b"dictionary: [DICT_5X5_100]}",
            r"--target: dictionary: expected one of",
        ),
        (b"a: &x [1]\nb: *x\n", r"target\.yaml: invalid YAML \(line 1: YAML anchors and aliases"),
    ],
)
def test_target_file_refusals(tmp_path, content, match) -> None:
    """A --target file in Latin-1, with a list for its type or dictionary, or with YAML
    aliases: a one-line error naming the file or the key (the fuzz suite found a
    UnicodeDecodeError and a TypeError); the file untouched."""
    from handeye.cli.dataset import _target

    f = tmp_path / "target.yaml"
    f.write_bytes(content)
    with pytest.raises(handeye.HandEyeError, match=match):
        _target(str(f))
    assert f.read_bytes() == content


def test_urdf_joint_origin_beyond_any_arm(tmp_path) -> None:
    """plan --urdf's reader on a joint origin of 1e308 m (the fuzz suite found a RuntimeError
    from the compiler's self-check): refused naming the joint."""
    pytest.importorskip("pinocchio")
    from handeye.errors import InvalidArgumentError
    from handeye.kinematics import get_robot
    from handeye.kinematics.urdf import load_urdf
    from urdf_samples import model_urdf

    text = model_urdf(get_robot("ur5e"))
    start = text.index('<origin xyz="', text.index('name="joint_5"')) + len('<origin xyz="')
    end = text.index('"', start)
    f = tmp_path / "robot.urdf"
    f.write_text(text[:start] + "1e308 1e308 1e308" + text[end:])
    with pytest.raises(InvalidArgumentError, match=r"joint 'joint_5': origin 1e\+308 m"):
        load_urdf(f, "base_link", "tool0")


def test_yaml_numbers_as_text_follow_the_same_rule(tmp_path) -> None:
    """A dataset.yaml whose camera matrix holds numbers as text reads them by the text readers'
    rule: '600' reads, '6_00' (which numpy's cast reads as 600) and true are refused, naming
    the key; the file untouched."""
    root = _native(tmp_path / "d")
    K = [["600", 0, 4], [0, 600, 3], [0, 0, 1]]
    cam = {"K": K, "dist": [0, 0, 0, 0, 0], "image_size": [8, 6]}
    _edit_yaml(root, lambda cfg: cfg.update(camera=cam))
    assert load_dataset(root).camera["K"][0][0] == 600
    for bad in ("6_00", True):
        K[0][0] = bad
        _edit_yaml(root, lambda cfg: cfg.update(camera=cam))
        before = _snapshot(root)
        with pytest.raises(DatasetError, match=r"camera: K: expected numbers"):
            load_dataset(root)
        assert _snapshot(root) == before
