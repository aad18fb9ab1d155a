"""The capture tools' sample files (easy_handeye, easy_handeye2, MoveIt Calibration): files
written the way each tool writes them, from a simulated capture with a known X, read back."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

import handeye
from handeye.errors import DatasetError, InvalidArgumentError
from handeye.geometry import invert
from handeye.io import detect_format, load_dataset, save_native
from handeye.setup import Setup

EXACT = 1e-9
SETUPS = (Setup.EYE_IN_HAND, Setup.EYE_TO_HAND)


def _poses(rng: np.random.Generator, n: int, spread: float) -> np.ndarray:
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = Rotation.from_rotvec(rng.normal(0, spread, (n, 3))).as_matrix()
    T[:, :3, 3] = rng.uniform(-0.3, 0.3, (n, 3)) + [0.5, 0.0, 0.4]
    return T


def capture(setup: Setup, seed: int = 7, n: int = 8) -> dict[str, np.ndarray]:
    """Exact poses of a capture: eye-in-hand ``T_cam_target = inv(X) inv(F) Y`` with X =
    T_flange_cam, Y = T_base_target; eye-to-hand ``T_cam_target = inv(X) F Y`` with X =
    T_base_cam, Y = T_flange_target (F = T_base_flange, metres)."""
    rng = np.random.default_rng(seed)
    F = _poses(rng, n, 0.6)
    X, Y = _poses(rng, 2, 1.0)
    # The mounted frame (camera or board) near the flange, the other about a metre away.
    mounted, far = (X, Y) if setup is Setup.EYE_IN_HAND else (Y, X)
    mounted[:3, 3] *= 0.2
    far[:3, 3] *= 2.0
    H = F if setup is Setup.EYE_IN_HAND else invert(F)
    return {"F": F, "C": invert(X) @ invert(H) @ Y, "X": X}


def transform_msg(T: np.ndarray) -> dict:
    """A geometry_msgs/Transform as ROS serialises it (quaternion x, y, z, w)."""
    x, y, z, w = Rotation.from_matrix(T[:3, :3]).as_quat()
    t = T[:3, 3]
    return {
        "translation": {"x": float(t[0]), "y": float(t[1]), "z": float(t[2])},
        "rotation": {"x": float(x), "y": float(y), "z": float(z), "w": float(w)},
    }


def genpy_text(value, indent: str = "") -> str:
    """The layout of genpy's ``strify_message`` (what ``rosservice call`` prints): ``key: ``
    lines, list items as ``- `` on a line of their own, numbers by ``str``."""
    if isinstance(value, dict):
        body = "\n".join(f"{indent}{k}: {genpy_text(v, indent + '  ')}" for k, v in value.items())
        return "\n" + body if indent else body
    if isinstance(value, list):
        if not value:
            return "[]"
        return "\n" + "\n".join(indent + "- " + genpy_text(v, indent + "  ") for v in value)
    return str(value)


def robot_table(cap: dict, setup: Setup) -> np.ndarray:
    """easy_handeye's robot transform: lookup(base, effector) eye-on-hand, lookup(effector,
    base) eye-on-base."""
    return cap["F"] if setup is Setup.EYE_IN_HAND else invert(cap["F"])


def write_easy_handeye(path: Path, cap: dict, setup: Setup) -> Path:
    """The TakeSample response of easy_handeye's get_sample_list, as rosservice prints it."""
    sample_list = {
        "hand_world_samples": [transform_msg(T) for T in robot_table(cap, setup)],
        "camera_marker_samples": [transform_msg(T) for T in cap["C"]],
    }
    path.write_text(genpy_text({"samples": sample_list}) + "\n")
    return path


def eh2_parameters(calibration_type: str = "") -> dict:
    """easy_handeye2_msgs/HandeyeCalibrationParameters with its defaults."""
    return {
        "name": "",
        "calibration_type": calibration_type,
        "robot_base_frame": "",
        "robot_effector_frame": "",
        "tracking_base_frame": "",
        "tracking_marker_frame": "",
        "freehand_robot_movement": False,
        "move_group_namespace": "/",
        "move_group": "manipulator",
    }


def write_easy_handeye2(path: Path, cap: dict, setup: Setup, calibration_type=None) -> Path:
    """An easy_handeye2 SampleList as rosidl_runtime_py's message_to_yaml writes it."""
    if calibration_type is None:
        calibration_type = "eye_in_hand" if setup is Setup.EYE_IN_HAND else "eye_on_base"
    samples = [
        {"robot": transform_msg(R), "tracking": transform_msg(C)}
        for R, C in zip(robot_table(cap, setup), cap["C"], strict=True)
    ]
    doc = {"parameters": eh2_parameters(calibration_type), "samples": samples}
    path.write_text(yaml.dump(doc, allow_unicode=True, default_flow_style=False, sort_keys=False))
    return path


def write_moveit(path: Path, cap: dict) -> Path:
    """MoveIt Calibration's saved samples: yaml-cpp block lists of 16 row-major numbers,
    doubles printed with 17 significant digits (1.0 as ``1``)."""
    lines = []
    for F, C in zip(cap["F"], cap["C"], strict=True):
        for k, (key, T) in enumerate((("effector_wrt_world", F), ("object_wrt_sensor", C))):
            lines.append(("- " if k == 0 else "  ") + f"{key}:")
            lines += [f"    - {v:.17g}" for v in T.reshape(-1)]
    path.write_text("\n".join(lines) + "\n")
    return path


def write_moveit_pairs(path: Path, cap: dict) -> Path:
    """The layout of MoveIt Calibration's solver test file (test/pose_samples.json): a JSON
    list of [effector_wrt_world, object_wrt_sensor] pairs of nested 4 x 4 lists, which its
    handeye_solver_test.cpp reads as root[i][0][m][n] and root[i][1][m][n]."""
    pairs = [[F.tolist(), C.tolist()] for F, C in zip(cap["F"], cap["C"], strict=True)]
    path.write_text(json.dumps(pairs))
    return path


def write_camodocal(path: Path, cap: dict, count: int | None = None) -> Path:
    """handeye_calib_camodocal's TransformPairsInput.yml, written as its node writes it: with
    OpenCV's FileStorage, frameCount then T1_i (lookup(base, EE)) and T2_i (lookup(camera,
    marker)) as 4 x 4 double matrices."""
    import cv2

    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.write("frameCount", len(cap["F"]) if count is None else count)
    for i, (F, C) in enumerate(zip(cap["F"], cap["C"], strict=True)):
        fs.write(f"T1_{i}", F)
        fs.write(f"T2_{i}", C)
    fs.release()
    return path


#: Each sample file kind: (the format detect_format names, its writer).
WRITERS = {
    "easy_handeye": ("easy_handeye", lambda p, c, s: write_easy_handeye(p / "s.yaml", c, s)),
    "easy_handeye2": ("easy_handeye2", lambda p, c, s: write_easy_handeye2(p / "a.samples", c, s)),
    "moveit": ("moveit_calibration", lambda p, c, s: write_moveit(p / "samples.yaml", c)),
    "moveit_json": ("moveit_calibration", lambda p, c, s: write_moveit_pairs(p / "p.json", c)),
    "camodocal": ("camodocal", lambda p, c, s: write_camodocal(p / "TransformPairsInput.yml", c)),
}


def _given(tool: str, setup: Setup) -> dict:
    """The setup option: easy_handeye2 stores it, the others need it."""
    return {} if tool == "easy_handeye2" else {"setup": setup}


@pytest.mark.parametrize("setup", SETUPS)
@pytest.mark.parametrize("tool", sorted(WRITERS))
def test_sample_files_read_as_the_true_capture(tmp_path, tool, setup):
    """Each tool's file is detected, read as the true T_base_flange / T_cam_target, and
    calibrates to the true X."""
    cap = capture(setup)
    kind, write = WRITERS[tool]
    path = write(tmp_path, cap, setup)
    assert detect_format(path) == kind
    data = load_dataset(path, **_given(tool, setup))
    assert data.setup is setup and data.view_names[:2] == ["sample01", "sample02"]
    np.testing.assert_allclose(data.T_base_flange, cap["F"], atol=EXACT)
    np.testing.assert_allclose(data.T_cam_target, cap["C"], atol=EXACT)
    res = handeye.calibrate(data.T_base_flange, data.T_cam_target, data.setup, method="park")
    np.testing.assert_allclose(res.X, cap["X"], atol=1e-8)


@pytest.mark.filterwarnings("ignore::handeye.errors.HandEyeWarning")  # the unknown-scale hint
@pytest.mark.parametrize("setup", SETUPS)
def test_a_direction_mistake_does_not_fit(setup):
    """The captures above tell directions apart: an inverted robot or camera table (what a
    reader that got a lookup direction wrong would return) fits no X (closing spread > 10 mm)."""
    cap = capture(setup)
    for F, C in ((invert(cap["F"]), cap["C"]), (cap["F"], invert(cap["C"]))):
        res = handeye.calibrate(F, C, setup, method="park")
        assert res.spread_mm > 10.0


def test_easy_handeye_reads_the_bare_list_and_plain_exponents(tmp_path):
    """A bare SampleList (no ``samples:`` wrapper) reads the same, and ``1e-05`` (a string to
    YAML 1.1, as Python's str prints small floats) reads as the number."""
    cap = capture(Setup.EYE_IN_HAND, n=3)
    cap["F"][0, 0, 3] = 1e-05
    doc = {
        "hand_world_samples": [transform_msg(T) for T in cap["F"]],
        "camera_marker_samples": [transform_msg(T) for T in cap["C"]],
    }
    path = tmp_path / "list.yaml"
    path.write_text(genpy_text(doc))
    assert "x: 1e-05" in path.read_text()
    data = load_dataset(path, setup="eye_in_hand")
    np.testing.assert_allclose(data.T_base_flange, cap["F"], atol=EXACT)


def test_easy_handeye2_setup_from_the_calibration_beside(tmp_path):
    """Empty parameters (what easy_handeye2 saves): the setup comes from
    ../calibrations/<name>.calib; without that file it must be given."""
    cap = capture(Setup.EYE_TO_HAND, n=4)
    (tmp_path / "samples").mkdir()
    path = write_easy_handeye2(tmp_path / "samples" / "cell.samples", cap, Setup.EYE_TO_HAND, "")
    with pytest.raises(DatasetError, match=r"does not store the setup .*cell\.calib.*--setup"):
        load_dataset(path)
    data = load_dataset(path, setup="eye_to_hand")
    np.testing.assert_allclose(data.T_base_flange, cap["F"], atol=EXACT)
    (tmp_path / "calibrations").mkdir()
    calib = {"parameters": eh2_parameters("eye_on_base"), "transform": transform_msg(cap["X"])}
    (tmp_path / "calibrations" / "cell.calib").write_text(yaml.dump(calib, sort_keys=False))
    data = load_dataset(path)
    assert data.setup is Setup.EYE_TO_HAND and "cell.calib" in data.notes[0]
    np.testing.assert_allclose(data.T_base_flange, cap["F"], atol=EXACT)


def test_setup_errors(tmp_path):
    """A missing setup, one contradicting the file, an unknown calibration_type and a setup
    passed for a format that stores its own are one-line errors naming the problem."""
    cap = capture(Setup.EYE_IN_HAND, n=3)
    moveit = write_moveit(tmp_path / "m.yaml", cap)
    with pytest.raises(DatasetError, match=r"m\.yaml: .*no sensor mount type.*--setup"):
        load_dataset(moveit)
    eh2 = write_easy_handeye2(tmp_path / "a.samples", cap, Setup.EYE_IN_HAND)
    with pytest.raises(DatasetError, match="setup is eye_in_hand .* but eye_to_hand was given"):
        load_dataset(eh2, setup="eye_to_hand")
    bad = write_easy_handeye2(tmp_path / "b.samples", cap, Setup.EYE_IN_HAND, "eye_on_hand")
    with pytest.raises(DatasetError, match="calibration_type must be .* got 'eye_on_hand'"):
        load_dataset(bad)
    native = tmp_path / "native"
    data = load_dataset(eh2)
    save_native(data, native)
    with pytest.raises(InvalidArgumentError, match="setup applies to ROS bags and the capture"):
        load_dataset(native, setup="eye_in_hand")
    for err in (DatasetError, InvalidArgumentError):
        assert issubclass(err, handeye.HandEyeError)


def _edit(path: Path, old: str, new: str) -> Path:
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))
    return path


def test_malformed_samples(tmp_path):
    """Unequal lists, a missing field, a quaternion far from unit norm, a matrix entry list of
    the wrong length and a matrix that is no rigid transform are refused, naming the entry."""
    cap = capture(Setup.EYE_IN_HAND, n=3)
    ros1 = write_easy_handeye(tmp_path / "r.yaml", cap, Setup.EYE_IN_HAND)
    doc = yaml.safe_load(ros1.read_text())
    doc["samples"]["camera_marker_samples"].pop()
    ros1.write_text(yaml.safe_dump(doc))
    with pytest.raises(DatasetError, match="3 hand_world_samples but 2 camera_marker_samples"):
        load_dataset(ros1, setup="eye_in_hand")
    eh2 = write_easy_handeye2(tmp_path / "e.samples", cap, Setup.EYE_IN_HAND)
    doc = yaml.safe_load(eh2.read_text())
    del doc["samples"][1]["tracking"]["rotation"]["w"]
    doc["samples"][2]["robot"]["rotation"]["w"] = 3.0
    eh2.write_text(yaml.safe_dump(doc))
    with pytest.raises(DatasetError, match=r"samples\[\]\.robot\[2\]: rotation: quaternion norm"):
        load_dataset(eh2)
    doc["samples"][2]["robot"]["rotation"]["w"] = 0.5
    doc["samples"][2]["robot"] = transform_msg(cap["F"][2])
    eh2.write_text(yaml.safe_dump(doc))
    with pytest.raises(DatasetError, match=r"tracking\[1\]: rotation: missing w"):
        load_dataset(eh2)
    moveit = write_moveit(tmp_path / "m.yaml", cap)
    doc = yaml.safe_load(moveit.read_text())
    doc[1]["object_wrt_sensor"] = doc[1]["object_wrt_sensor"][:12]
    moveit.write_text(yaml.safe_dump(doc))
    with pytest.raises(DatasetError, match=r"\[1\]\.object_wrt_sensor: expected a list of 16"):
        load_dataset(moveit, setup="eye_in_hand")
    doc[1]["object_wrt_sensor"] = (2 * cap["C"][1]).reshape(-1).tolist()
    moveit.write_text(yaml.safe_dump(doc))
    with pytest.raises(DatasetError, match=r"m\.yaml: object_wrt_sensor\[1\]"):
        load_dataset(moveit, setup="eye_in_hand")


def test_not_a_sample_file(tmp_path):
    """YAML that none of the tools writes is not taken for a sample file."""
    for name, text in (("a.yaml", "- 1\n- 2\n"), ("b.yaml", "samples: 3\n"), ("c.yaml", "x: [")):
        (tmp_path / name).write_text(text)
        with pytest.raises(DatasetError, match="not a recognised data-set file"):
            detect_format(tmp_path / name)


@pytest.mark.slow
def test_cli_calibrates_a_sample_file(tmp_path, capsys):
    """``handeye calibrate FILE --setup ...`` on MoveIt samples writes the true X."""
    from handeye.cli.main import main

    cap = capture(Setup.EYE_TO_HAND, n=10)
    path = write_moveit(tmp_path / "samples.yaml", cap)
    out = tmp_path / "out"
    args = ["calibrate", str(path), "--out", str(out), "--quiet", "--no-html", "--no-heldout"]
    assert main([*args, "--refiner", "lm", "--setup", "eye_to_hand"]) == 0
    result = json.loads((out / "result.json").read_text())
    assert result["setup"] == "eye_to_hand"
    np.testing.assert_allclose(result["T_base_cam"]["matrix"], cap["X"], atol=1e-6)
    assert main([*args, "--overwrite"]) == 1
    assert "does not store the setup" in capsys.readouterr().err


def test_moveit_pairs_errors_name_what_the_file_holds(tmp_path):
    """A pairs file with a 3 x 4 matrix, or a list of something else, is refused with a line
    that says what the entry is, not a key the file never had."""
    cap = capture(Setup.EYE_TO_HAND, n=3)
    path = write_moveit_pairs(tmp_path / "p.json", cap)
    pairs = json.loads(path.read_text())
    pairs[1][1] = pairs[1][1][:3]
    path.write_text(json.dumps(pairs))
    with pytest.raises(DatasetError, match=r"p\.json: \[1\]: expected a pair .* a list of 2 "):
        load_dataset(path, setup="eye_to_hand")
    path.write_text(json.dumps([[1, 2, 3]]))
    with pytest.raises(DatasetError, match="not a recognised data-set file"):
        load_dataset(path, setup="eye_to_hand")
    from handeye.io.capture_tools import load_moveit_samples

    with pytest.raises(DatasetError, match=r"its first entry is a list of 3 item\(s\)"):
        load_moveit_samples(path, setup="eye_to_hand")
    path.write_text(json.dumps({"poses": []}))
    with pytest.raises(DatasetError, match="a mapping of poses"):
        load_moveit_samples(path, setup="eye_to_hand")


def test_camodocal_errors_name_what_the_file_holds(tmp_path):
    """A frameCount above the pairs written, a file without frameCount and a missing setup are
    one-line errors naming the key and what the file has; another FileStorage file (a camera
    file) is not taken for a pairs file."""
    import cv2

    from handeye.io.capture_tools import load_camodocal_pairs

    cap = capture(Setup.EYE_TO_HAND, n=3)
    path = write_camodocal(tmp_path / "pairs.yml", cap, count=4)
    with pytest.raises(DatasetError, match=r"pairs\.yml: T1_3: expected .* found missing; the "):
        load_dataset(path, setup="eye_to_hand")
    with pytest.raises(DatasetError, match="handeye_calib_camodocal saves no setup.*--setup"):
        load_dataset(write_camodocal(path, cap))
    fs = cv2.FileStorage(str(tmp_path / "camera.yml"), cv2.FILE_STORAGE_WRITE)
    fs.write("camera_matrix", np.eye(3))
    fs.release()
    with pytest.raises(DatasetError, match="not a recognised data-set file"):
        detect_format(tmp_path / "camera.yml")
    with pytest.raises(DatasetError, match="expected frameCount .* the file has camera_matrix"):
        load_camodocal_pairs(tmp_path / "camera.yml", setup="eye_to_hand")


def test_camodocal_opencv3_header(tmp_path):
    """The ``%YAML:1.0`` header without ``---`` that OpenCV 2 and 3 wrote (the tool's own
    example file holds it) reads as the same pairs."""
    cap = capture(Setup.EYE_IN_HAND, n=4)
    path = write_camodocal(tmp_path / "TransformPairsInput.yml", cap)
    text = path.read_text()
    assert text.startswith("%YAML 1.2\n---\n")
    path.write_text("%YAML:1.0\n" + text.split("---\n", 1)[1])
    assert detect_format(path) == "camodocal"
    data = load_dataset(path, setup="eye_in_hand")
    np.testing.assert_allclose(data.T_base_flange, cap["F"], atol=EXACT)
    np.testing.assert_allclose(data.T_cam_target, cap["C"], atol=EXACT)
