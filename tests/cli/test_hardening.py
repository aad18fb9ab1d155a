"""Hostile and careless inputs of the CLI and the API: each case's exit code and one-line message,
outputs written all at once or not at all, generated files that compile and read back."""

from __future__ import annotations

import ast
import errno
import json
import os
import re
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import yaml

import handeye
from handeye.cli.main import main
from handeye.errors import (
    DatasetError,
    HandEyeError,
    InvalidArgumentError,
    InvalidPoseError,
    ResultCheckWarning,
)
from handeye.geometry.se3 import invert
from handeye.io import Dataset, load_dataset, save_native
from handeye.io.ros import RosFrames, launch_file_text, write_ros_files
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture
from helpers import png_bytes

NOISE = NoiseModel(0.05, 0.5, 0.01, 0.1)
OUTPUTS = {
    "result.json",
    "result.yaml",
    "result_easy_handeye2.yaml",
    "handeye_calibration.launch.py",
    "handeye_calibration.urdf",
    "handeye_calibration.urdf.xacro",
}
# The cheap run: one refiner, and a closed form reported, whose bootstrap is one batched solve;
# FAST_REFINED reports the method of the lowest spread, here the refined one, whose bootstrap
# re-runs the refiner on each of its 100 resamples (10 times the cost).
FAST = ["--quiet", "--no-heldout", "--no-html", "--refiner", "lsq-pose", "--method", "park"]
FAST_REFINED = FAST[:-2]


def _capture(seed: int = 5, n: int = 10, setup: str = "eye_in_hand"):
    rng = np.random.default_rng(seed)
    return simulate_capture(random_camera_poses(n, rng), rng, setup, NOISE)


def _native(root: Path, F=None, C=None, names=None, seed: int = 5) -> Path:
    """A valid pose-only eye-in-hand native data set at root (returned)."""
    cap = _capture(seed)
    F = cap.T_base_flange if F is None else F
    C = cap.T_cam_target if C is None else C
    d = Dataset(
        name="case",
        setup="eye_in_hand",
        T_base_flange=F,
        T_cam_target=C,
        image_paths=None,
        view_names=names or [f"v{i}" for i in range(len(F))],
        camera=None,
        target=None,
        source=root,
    )
    save_native(d, root)
    return root


def _image_set(root: Path, images: list[bytes], target: dict | None = None) -> Path:
    """A native eye-in-hand data set at root (returned) of the images ``images`` (bytes of
    image files, written into root's sibling ``src``), with ``target`` (a chessboard's
    description, or None)."""
    cap = _capture(n=len(images))
    (root.parent / "src").mkdir(parents=True)
    paths = [root.parent / "src" / f"v{i}.png" for i in range(len(images))]
    for p, data in zip(paths, images, strict=True):
        p.write_bytes(data)
    d = Dataset(
        name="images",
        setup="eye_in_hand",
        T_base_flange=cap.T_base_flange,
        T_cam_target=None,
        image_paths=paths,
        view_names=[p.name for p in paths],
        camera=None,
        target=target,
        source=root,
    )
    save_native(d, root)
    return root


def _edit_yaml(root: Path, edit) -> None:
    cfg = yaml.safe_load((root / "dataset.yaml").read_text())
    edit(cfg)
    (root / "dataset.yaml").write_text(yaml.safe_dump(cfg))


def _fail(capsys, argv, match: str, code: int = 1) -> str:
    """Run the CLI, expect ``code`` and one line on stderr matching ``match``."""
    assert main(argv) == code
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert pytest.importorskip("re").search(match, err), err
    return err


def _no_partial(parent: Path, out: Path) -> None:
    assert not out.exists()
    assert not [p for p in parent.iterdir() if p.name.startswith(".")]


# ------------------------------------------------------------------ 1. atomic, explicit outputs


def test_sigint_ends_with_one_line_and_130(tmp_path, capsys, monkeypatch) -> None:
    """Ctrl-C during the work: exit 130, one line, no --out and no temporary folder."""
    import handeye.pipeline

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(handeye.pipeline, "run_pipeline", interrupted)
    out = tmp_path / "out"
    _fail(
        capsys,
        ["calibrate", str(_native(tmp_path / "d")), "--out", str(out), *FAST],
        r"interrupted; no output written",
        code=130,
    )
    _no_partial(tmp_path, out)


@pytest.mark.slow  # a successful pipeline run end to end
def test_write_failure_leaves_nothing(tmp_path, capsys, monkeypatch) -> None:
    """A full disk while writing: exit 1, one line naming the reason, no --out at all."""
    import handeye.io.ros

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device", "result.yaml")

    monkeypatch.setattr(handeye.io.ros, "write_ros_files", full)
    out = tmp_path / "out"
    _fail(
        capsys,
        ["calibrate", str(_native(tmp_path / "d")), "--out", str(out), *FAST],
        r"writing result\.yaml failed \(No space left on device\); nothing was written",
    )
    _no_partial(tmp_path, out)


@pytest.mark.slow  # a successful pipeline run end to end
def test_existing_out_refused_then_replaced_as_a_whole(tmp_path, capsys) -> None:
    """--out with files is refused without --overwrite; with it, the old files all go (an old
    report.html does not survive a --no-html run)."""
    from handeye.io.output_folder import MARKER, OutputFolder

    data, out = str(_native(tmp_path / "d")), tmp_path / "out"
    with OutputFolder(out) as tmp:  # an earlier run's output
        (tmp / "report.html").write_text("old")
    _fail(
        capsys,
        ["calibrate", data, "--out", str(out), *FAST],
        r"--out: .* already holds files \(\.handeye-output\.json, report\.html\); pass --overw",
    )
    assert main(["calibrate", data, "--out", str(out), "--overwrite", *FAST]) == 0
    assert {p.name for p in out.iterdir()} == OUTPUTS | {MARKER}
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_output_folder_is_written_all_at_once_or_not_at_all(tmp_path) -> None:
    """The quick loop's check of the outputs' atomicity (no pipeline run): a folder with files
    is refused without overwrite; a failure while writing leaves it as it was; a success
    replaces it as a whole; no temporary folder is left either way."""
    from handeye.io.output_folder import MARKER, OutputFolder

    out = tmp_path / "out"
    with OutputFolder(out) as tmp:  # an earlier run's output
        (tmp / "report.html").write_text("old")
    with pytest.raises(InvalidArgumentError, match=r"already holds files \(.*report\.html\); pa"):
        OutputFolder(out, option="--out")
    with pytest.raises(OSError, match="No space left"), OutputFolder(out, overwrite=True) as tmp:
        (tmp / "result.json").write_text("{}")
        raise OSError(errno.ENOSPC, "No space left on device", "result.yaml")
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "report.html"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    with OutputFolder(out, overwrite=True) as tmp:
        (tmp / "result.json").write_text("{}")
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "result.json"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


@pytest.mark.parametrize(
    "out, match",
    [
        ("/proc/x", r"--out: cannot write /proc/x"),
        ("x" * 300, r"--out: cannot write|folder name is 300 bytes long"),
    ],
)
def test_unwritable_out_fails_before_any_work(tmp_path, capsys, monkeypatch, out, match) -> None:
    """An --out that cannot be written fails at once, before the data set is even read."""
    monkeypatch.chdir(tmp_path)
    t0 = time.perf_counter()
    _fail(capsys, ["calibrate", str(tmp_path / "missing"), "--out", out, *FAST], match)
    assert time.perf_counter() - t0 < 5.0


def test_out_that_is_a_file(tmp_path, capsys) -> None:
    """--out naming a file is refused."""
    (tmp_path / "f").write_text("x")
    _fail(
        capsys,
        ["calibrate", str(tmp_path), "--out", str(tmp_path / "f"), *FAST],
        r"--out: .*f exists and is not a folder",
    )


# ------------------------------------------------------------------ 2. one-line errors


@pytest.mark.parametrize(
    "edit, match",
    [
        (lambda c: c.update(camera={"K": "abc"}), r"camera: K: expected numbers, got 'abc'"),
        (
            lambda c: c.update(camera={"K": np.eye(3).tolist(), "image_size": 640}),
            r"camera: image_size must be \(width, height\) in pixels, got 640",
        ),
        (
            lambda c: c.update(camera={"K": np.eye(3).tolist(), "dist": "none"}),
            r"camera: dist: expected numbers, got 'none'",
        ),
        (lambda c: c.update(camera="webcam"), r"camera: expected a mapping, got 'webcam'"),
        (
            lambda c: c.update(target={"type": "charuco", "squares_x": "abc"}),
            r"target: squares_x must be a positive integer, got 'abc'",
        ),
        (lambda c: c.update(target="chessboard"), r"target: expected a mapping, got 'chessboard'"),
        (
            lambda c: c.update(camera={"K": np.eye(3).tolist(), "distortion": [0, 0, 0, 0]}),
            r"camera: unknown key 'distortion'; allowed: K, dist, image_size",
        ),
        (
            lambda c: c.update(camera={"K": np.eye(3).tolist(), "dsit": [0, 0, 0, 0]}),
            r"camera: unknown key 'dsit' \(did you mean 'dist'\?\)",
        ),
        (lambda c: c.update(squre_size=0.02), r"unknown key 'squre_size'; allowed: format"),
        (lambda c: c.update(camra={}), r"unknown key 'camra' \(did you mean 'camera'\?\)"),
        (lambda c: c.update(setpu="x"), r"unknown key 'setpu' \(did you mean 'setup'\?\)"),
        (lambda c: c.update(notes="a note"), r"notes: expected a list of strings"),
        (lambda c: c.update(version=True), r"version: expected 1, got True"),
        (lambda c: c.update(name=5), r"name: expected a string, got 5"),
    ],
)
def test_dataset_yaml_schema(tmp_path, capsys, edit, match) -> None:
    """Wrong types and unknown keys in dataset.yaml: exit 1, one line naming the key."""
    root = _native(tmp_path / "d")
    _edit_yaml(root, edit)
    _fail(capsys, ["calibrate", str(root), "--out", str(tmp_path / "o"), *FAST], match)
    _no_partial(tmp_path, tmp_path / "o")


@pytest.mark.parametrize("name", ["dataset.yaml", "poses.csv"])
def test_non_utf8_files(tmp_path, capsys, name) -> None:
    """A YAML or CSV file in Latin-1: one line naming the file, the line and the byte."""
    root = _native(tmp_path / "d")
    p = root / name
    p.write_bytes(p.read_bytes().replace(b"case" if name.endswith("yaml") else b"v3", b"caf\xe9"))
    _fail(
        capsys,
        ["calibrate", str(root), "--out", str(tmp_path / "o"), *FAST],
        rf"{name}: line \d+: not UTF-8 text \(byte 0xe9 at offset \d+\); save the file as UTF-8",
    )


def test_yaml_alias_bomb_is_refused_quickly(tmp_path, capsys) -> None:
    """A 'billion laughs' YAML is refused at its first anchor, without expanding it."""
    root = _native(tmp_path / "d")
    bomb = 'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n'
    for i, k in enumerate("bcdefghi"):
        prev = "abcdefghi"[i]
        bomb += f"{k}: &{k} [*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev}]\n"
    (root / "dataset.yaml").write_text(bomb)
    t0 = time.perf_counter()
    _fail(
        capsys,
        ["calibrate", str(root), "--out", str(tmp_path / "o"), *FAST],
        r"line 1: YAML anchors and aliases \(&name, \*name\) are not accepted",
    )
    assert time.perf_counter() - t0 < 5.0


def test_oversized_yaml_is_refused(tmp_path, monkeypatch) -> None:
    """A YAML file over the size limit is refused before parsing."""
    import handeye.io._common as common

    root = _native(tmp_path / "d")
    monkeypatch.setattr(common, "YAML_MAX_BYTES", 100)
    with pytest.raises(DatasetError, match=r"dataset\.yaml: \d+ bytes, more than the 100"):
        load_dataset(root)


@pytest.mark.parametrize(
    "argv, match",
    [
        (["calibrate", "D", "--out", "O", "--seed", "-1"], r"--seed: expected 0 or more, got -1"),
        (["demo", "--out", "O", "--seed", "-1"], r"--seed: expected 0 or more, got -1"),
        (["plan", "--seed", "-1"], r"--seed: expected 0 or more, got -1"),
        (["plan", "--distance", "380"], r"--distance: 380.0 m is implausibly far .*millimetres"),
        (["plan", "--radius", "nan"], r"--radius: expected a finite number > 0, got nan"),
        (["plan", "--views", "100000"], r"--views: at most 500 views per plan, got 100000"),
        (
            ["plan", "--views", "400"],
            r"the Monte Carlo would solve 15960000 motion pairs, more "
            r"than the limit 2000000; use --trials 25 or fewer, or --pairs consecutive",
        ),
        (["plan", "-o", "."], r"-o/--out: \. is a folder; give a file name"),
        (["plan", "--csv", "nowhere/x.csv"], r"--csv: folder nowhere does not exist"),
        (
            ["calibrate", "D", "--out", "O", "--max-mount-distance", "0"],
            r"--max-mount-distance: expected metres > 0, got 0",
        ),
    ],
)
def test_argument_validation(tmp_path, capsys, monkeypatch, argv, match) -> None:
    """Each flag out of range: exit 1 and one line naming it, before any work or output."""
    monkeypatch.chdir(tmp_path)
    t0 = time.perf_counter()
    _fail(capsys, argv, match)
    assert time.perf_counter() - t0 < 5.0
    assert list(tmp_path.iterdir()) == []


def test_api_argument_errors() -> None:
    """The API's entry points refuse empty inputs and a negative seed with one-line errors."""
    cap = _capture()
    F, C = cap.T_base_flange, cap.T_cam_target
    with pytest.raises(InvalidPoseError, match=r"R_gripper2base: no views \(an empty list\)"):
        handeye.calibrate_hand_eye([], [], [], [])
    with pytest.raises(InvalidPoseError, match=r"R_world2cam: no views \(an empty list\)"):
        handeye.calibrate_robot_world_hand_eye([], [], [], [])
    with pytest.raises(InvalidArgumentError, match=r"seed: expected None or an integer >= 0"):
        handeye.refine_x(F, C, cap.X_true, seed=-1)
    with pytest.raises(InvalidArgumentError, match=r"methods: expected a non-empty sequence"):
        handeye.calibrate_all(F, C, methods=())
    with pytest.raises(InvalidArgumentError, match=r"methods: expected a non-empty sequence"):
        handeye.calibrate_all(F, C, methods="tsai")


def test_images_of_different_sizes_are_named(tmp_path) -> None:
    """A first image of another size is named instead of failing every view's calibration."""
    root = _image_set(tmp_path / "d", [png_bytes(8, 6)] + [png_bytes(16, 12)] * 3)
    with pytest.raises(DatasetError, match=r"images differ in size: 8x6 \(v0\.png\), 16x12"):
        load_dataset(root)


# ------------------------------------------------------------------ 3. conventions, duplicates


def test_both_tables_inverted_is_named(tmp_path, capsys) -> None:
    """inverse: true on both tables of a good set: refused, naming both tables as inverted."""
    root = _native(tmp_path / "d")

    def flip(c):
        for k in ("robot_poses", "cam_target_poses"):
            c[k]["convention"]["inverse"] = True

    _edit_yaml(root, flip)
    _fail(
        capsys,
        ["calibrate", str(root), "--out", str(tmp_path / "o"), *FAST],
        r"eye_in_hand: the camera would be [\d.]+ m from the flange, more than the 0\.5 m a "
        r"mount allows \(--max-mount-distance\); both pose tables look inverted: inverted, "
        r"the mounted frame is 0\.1\d* m from the flange",
    )
    _no_partial(tmp_path, tmp_path / "o")


@pytest.mark.usefixtures("no_result_checks")  # X and Y are calibrate()'s; its checks only warn
@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
def test_plausibility_on_simulated_captures(setup) -> None:
    """Over 20 simulated captures per setup: the right conventions never trip the check, and
    both tables inverted are always caught and named as such."""
    from handeye.calibration import calibrate
    from handeye.pipeline.checks import check_plausible
    from handeye.pipeline.records import MethodResult
    from handeye.setup import Setup

    for seed in range(20):
        cap = _capture(seed, 12, setup)
        for F, C, bad in (
            (cap.T_base_flange, cap.T_cam_target, False),
            (invert(cap.T_base_flange), invert(cap.T_cam_target), True),
        ):
            r = calibrate(F, C, setup, "park")
            m = MethodResult("park", r.X, r.Y, r.spread_mm, r.spread_deg)
            if not bad:
                check_plausible(F, C, Setup(setup), m)
            else:
                with pytest.raises(DatasetError, match="both pose tables look inverted"):
                    check_plausible(F, C, Setup(setup), m)


def test_api_names_an_outlier_view() -> None:
    """calibrate on a capture with view 3's robot pose 10 cm off: a ResultCheckWarning and
    result.warnings name view 3 and its deviation against the limit; the clean capture has none."""
    cap = _capture()
    F = cap.T_base_flange.copy()
    clean = handeye.calibrate(F, cap.T_cam_target)
    assert not [w for w in clean.warnings if "suspect" in w]
    F[3, :3, 3] += [0.1, 0.0, 0.0]
    with pytest.warns(ResultCheckWarning, match=r"suspect views \(kept\): view 3: translation"):
        res = handeye.calibrate(F, cap.T_cam_target)
    note = next(w for w in res.warnings if w.startswith("suspect views"))
    pattern = r"view 3: translation deviation of the constant transform [\d.]+ mm > this view's"
    assert re.search(pattern, note)
    assert "view 2" not in note and "view 4" not in note


@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
def test_api_inverted_inputs_name_the_inversion(setup) -> None:
    """calibrate(invert(F), invert(C)): a ResultCheckWarning that names both inputs as inverted
    and what to pass; the right inputs give none."""
    cap = _capture(setup=setup)
    F, C = cap.T_base_flange, cap.T_cam_target
    assert not [w for w in handeye.calibrate(F, C, setup).warnings if "implausible" in w]
    with pytest.warns(ResultCheckWarning) as caught:
        res = handeye.calibrate(invert(F), invert(C), setup)
    msg = next(str(w.message) for w in caught if "implausible" in str(w.message))
    assert msg in res.warnings
    assert re.search(
        rf"implausible X for {setup}: the (camera|board) would be [\d.]+ m from the flange, "
        r"more than the 0\.5 m a mount allows; both pose tables look inverted: then the mounted "
        r"frame is [\d.]+ m from the flange and Park's closing spread [\d.]+ mm \(pass "
        r"invert\(T_base_flange\), invert\(T_cam_target\)\)",
        msg,
    ), msg


def test_pipeline_keeps_its_own_checks_not_the_apis() -> None:
    """The API's ResultCheckWarnings never become pipeline notes (the pipeline flags suspects
    and checks plausibility itself, with the user's mount distance)."""
    import warnings

    from handeye.pipeline.checks import warnings_as_notes

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        warnings.warn("suspect views (kept): view 3", ResultCheckWarning, stacklevel=1)
        warnings.warn("only 4 views", handeye.HandEyeWarning, stacklevel=1)
    assert warnings_as_notes(caught) == ["only 4 views"]


def test_duplicated_views_are_named(tmp_path, capsys) -> None:
    """The same 3 poses 5 times: refused, naming the duplicated views."""
    cap = _capture(n=3)
    F, C = np.tile(cap.T_base_flange, (5, 1, 1)), np.tile(cap.T_cam_target, (5, 1, 1))
    root = _native(tmp_path / "d", F, C)
    _fail(
        capsys,
        ["calibrate", str(root), "--out", str(tmp_path / "o"), *FAST],
        r"12 duplicated view\(s\): 'v0' = 'v3' = 'v6' = 'v9' = 'v12'; 'v1' = 'v4'",
    )


def _relabel(root: Path, header: str) -> None:
    """Replace the header line of the robot pose table, keeping its numbers."""
    path = root / "poses.csv"
    lines = path.read_text().splitlines(keepends=True)
    path.write_text(header + "\n" + "".join(lines[1:]))


@pytest.mark.slow  # a successful pipeline run end to end
def test_relabelled_csv_header_is_named(tmp_path, capsys) -> None:
    """A robot table whose header swaps the quaternion labels over unchanged numbers: the run
    names the header's disagreement with the convention in its notes (stdout, result.json)
    with every view kept, and in its refusal when the robust stage's X is implausible."""
    root = _native(tmp_path / "d")
    _relabel(root, "view,x,y,z,qx,qy,qz,qw")
    note = "poses.csv: the header orders the pose columns x, y, z, qx, qy, qz, qw, not as the"
    assert main(["calibrate", str(root), "--out", str(tmp_path / "r"), *FAST[1:]]) == 1
    assert note in capsys.readouterr().err
    args = ["calibrate", str(root), "--out", str(tmp_path / "o"), *FAST[1:], "--robust", "none"]
    assert main(args) == 0
    assert note in capsys.readouterr().out
    assert any(
        note in n for n in json.loads((tmp_path / "o" / "result.json").read_text())["notes"]
    )


def test_positional_csv_header_naming_other_columns_is_refused(tmp_path, capsys) -> None:
    """A header read by position whose names contradict the positions: exit 1, one line."""
    root = _native(tmp_path / "d")
    _relabel(root, "view,tx,ty,tz,qx,qy,qz,qw")
    _fail(
        capsys,
        ["calibrate", str(root), "--out", str(tmp_path / "o"), *FAST],
        r"poses\.csv: line 1: the header names column 5 'qx', but without all of x, y, z, qw, "
        r"qx, qy, qz in the header the columns are read by position and column 5 is 'qw'",
    )
    _no_partial(tmp_path, tmp_path / "o")


def test_refine_start_from_the_other_setup_is_refused() -> None:
    """refine with an X0 of the other setup: refused, with the misfit in degrees."""
    cap, other = _capture(3, 12), _capture(4, 12, "eye_to_hand")
    with pytest.raises(
        InvalidArgumentError,
        match=r"X0: its rotation misfits the eye_in_hand "
        r"motions by [\d.]+ deg .*is X0 from the other setup",
    ):
        handeye.refine_x(cap.T_base_flange, cap.T_cam_target, other.X_true, budget=300)
    handeye.refine_x(cap.T_base_flange, cap.T_cam_target, cap.X_true, budget=300)


# ------------------------------------------------------------------ 4. safe generated files


@pytest.mark.parametrize(
    "frame",
    ['cam", __import__("os").system("touch X"), "', "cam\nera", "cam era", "9cam", "", "a//b"],
)
def test_frame_names_refused(tmp_path, capsys, frame) -> None:
    """A frame name outside the ROS rules is refused before any work: exit 1, one line."""
    _fail(
        capsys,
        ["calibrate", str(tmp_path), "--out", str(tmp_path / "o"), "--camera-frame", frame, *FAST],
        r"camera frame \(--camera-frame\): .* is not a ROS frame name",
    )
    assert not (tmp_path / "X").exists()


def _published(launch: str) -> list[str]:
    """The arguments the launch file hands to static_transform_publisher, by running it."""
    captured: dict = {}
    ns: dict = {}
    code = compile(launch, "handeye_calibration.launch.py", "exec")
    fake = {
        "launch": type("m", (), {"LaunchDescription": lambda nodes: nodes}),
        "launch_ros.actions": type("m", (), {"Node": lambda **kw: captured.update(kw)}),
    }

    def fake_import(name, *a, **k):
        return fake[name] if name in fake else __import__(name, *a, **k)

    ns["__builtins__"] = (
        {**__builtins__, "__import__": fake_import}
        if isinstance(__builtins__, dict)
        else {**vars(__builtins__), "__import__": fake_import}
    )
    exec(code, ns)
    ns["generate_launch_description"]()
    return captured["arguments"]


@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
def test_generated_files_compile_and_read_back(tmp_path, setup) -> None:
    """Each generated file parses (Python, YAML, XML) and gives back the frames and X."""
    cap = _capture(setup=setup)
    frames = RosFrames("robot1/base_link", "_tool0", "cam/optical_frame")
    paths = write_ros_files(cap.X_true, setup, tmp_path, frames, "n")
    args = _published(paths["launch"].read_text())
    values = dict(zip(args[::2], args[1::2], strict=True))
    parent = frames.parent(setup)
    assert values["--frame-id"] == parent and values["--child-frame-id"] == frames.camera
    t = [float(values[k]) for k in ("--x", "--y", "--z")]
    np.testing.assert_allclose(t, cap.X_true[:3, 3], atol=1e-15)
    ast.parse(paths["launch"].read_text())
    y1 = yaml.safe_load(paths["yaml"].read_text())
    assert y1["tracking_base_frame"] == frames.camera
    y2 = yaml.safe_load(paths["yaml2"].read_text())
    assert y2["parameters"]["robot_effector_frame"] == frames.flange
    joint = ET.parse(paths["urdf"]).getroot().find("joint")
    assert joint.find("parent").get("link") == parent
    xyz = [float(v) for v in joint.find("origin").get("xyz").split()]
    np.testing.assert_allclose(xyz, cap.X_true[:3, 3], atol=1e-15)


def test_launch_text_quotes_through_repr() -> None:
    """Frame names reach the launch file only through repr(): the values read back equal them."""
    frames = RosFrames(camera="c_2")
    text = launch_file_text(np.eye(4), "eye_in_hand", frames)
    assert "'c_2'" in text and _published(text)[-1] == "c_2"


# ------------------------------------------------------------------ 5. containment


def _pose_table_outside(tmp_path: Path, kind: str) -> Path:
    """A native data set whose pose table lies outside its folder, reached by '..', an
    absolute path or a symlink (``kind``); its folder."""
    root = _native(tmp_path / "d")
    outside = tmp_path / "elsewhere.csv"
    os.replace(root / "poses.csv", outside)
    if kind == "symlink":
        (root / "poses.csv").symlink_to(outside)
        name = "poses.csv"
    else:
        name = "../elsewhere.csv" if kind == "dotdot" else str(outside)
    _edit_yaml(root, lambda c: c["robot_poses"].update(file=name))
    return root


@pytest.mark.slow  # a successful pipeline run end to end
@pytest.mark.parametrize("kind", ["dotdot", "absolute", "symlink"])
def test_paths_outside_the_data_set(tmp_path, capsys, kind) -> None:
    """A pose table reached by '..', an absolute path or a symlink out of the folder is refused
    unless --allow-outside-paths."""
    root = _pose_table_outside(tmp_path, kind)
    _fail(
        capsys,
        ["calibrate", str(root), "--out", str(tmp_path / "o"), *FAST],
        r"robot_poses: file: .* resolves to .*elsewhere\.csv, outside the data set folder .*"
        r"--allow-outside-paths",
    )
    argv = ["calibrate", str(root), "--out", str(tmp_path / "o"), "--allow-outside-paths", *FAST]
    assert main(argv) == 0


@pytest.mark.parametrize("kind", ["dotdot", "absolute", "symlink"])
def test_paths_outside_the_data_set_refused_by_the_reader(tmp_path, kind) -> None:
    """The quick loop's check of the containment (no pipeline run): the native reader refuses a
    pose table reached by '..', an absolute path or a symlink out of the folder, and reads it
    with allow_outside_paths."""
    root = _pose_table_outside(tmp_path, kind)
    with pytest.raises(DatasetError, match=r"robot_poses: file: .* resolves to .*elsewhere\.csv"):
        load_dataset(root)
    assert load_dataset(root, allow_outside_paths=True).n_views == 10


def test_ros_industrial_pose_outside(tmp_path) -> None:
    """A ROS-Industrial pose entry pointing out of the folder is refused."""
    (tmp_path / "d" / "images").mkdir(parents=True)
    (tmp_path / "d" / "images" / "0.png").write_bytes(png_bytes(4, 4))
    (tmp_path / "d" / "cal_data.yaml").write_text(
        "data:\n  - pose: ../../etc/passwd\n    image: images/0.png\n"
    )
    with pytest.raises(DatasetError, match=r"data\[0\]: pose: \.\./\.\./etc/passwd resolves to"):
        load_dataset(tmp_path / "d")


@pytest.mark.slow  # a successful pipeline run end to end
def test_result_json_is_valid_after_success(tmp_path) -> None:
    """A successful run leaves complete, parseable outputs."""
    out = tmp_path / "o"
    argv = ["calibrate", str(_native(tmp_path / "d")), "--out", str(out), *FAST_REFINED]
    assert main(argv) == 0
    assert json.loads((out / "result.json").read_text())["setup"] == "eye_in_hand"


def test_handeye_error_root() -> None:
    """Every refusal above is a HandEyeError (the CLI's one-line contract)."""
    assert issubclass(InvalidArgumentError, HandEyeError) and issubclass(
        DatasetError, HandEyeError
    )


def test_single_axis_warning_states_the_translation_amplification() -> None:
    """Motions about one axis plus a 0.5 deg tilt: the warning states, with numbers, how much
    worse X's translation along the axis is determined, and it matches the normal matrix."""
    from handeye.geometry.se3 import make_transform
    from handeye.geometry.so3 import matrix_from_rotvec

    rng = np.random.default_rng(0)
    tilt = np.radians(0.5)
    rv = [rng.uniform(-1.2, 1.2) * np.array([np.sin(tilt) * np.cos(i),
          np.sin(tilt) * np.sin(i), np.cos(tilt)]) for i in range(12)]  # fmt: skip
    F = make_transform(matrix_from_rotvec(np.array(rv)), rng.uniform(-0.2, 0.2, (12, 3)))
    cap = _capture(n=12)
    C = invert(cap.X_true) @ invert(F) @ np.eye(4)
    with pytest.warns(handeye.HandEyeWarning) as rec:
        handeye.calibrate(F, C, "eye_in_hand", "park")
    msg = next(str(w.message) for w in rec if "nearly parallel" in str(w.message))
    from handeye.solvers.motions import motions_from_poses

    RA = motions_from_poses(F, C, "eye_in_hand", "all").RA  # calibrate's default pairing
    M = (RA - np.eye(3)).reshape(-1, 3)
    lam = np.linalg.eigvalsh(M.T @ M)
    weak = float(msg.split("determined to ")[1].split(" mm")[0])
    ratio = float(msg.split("mm per mm of error in the motions' translations, ")[1].split(" ")[0])
    assert weak == pytest.approx(1 / np.sqrt(lam[0]), rel=5e-3)
    assert ratio == pytest.approx(np.sqrt(lam[-1] / lam[0]), rel=5e-3) and ratio > 50
