"""Fuzzing ``handeye calibrate`` in-process with mutated valid data sets.

Each example mutates a valid native data set (keys dropped, renamed, retyped; the YAML's text or
encoding changed; CSV rows broken; images truncated) and runs the CLI. The contract: exit 0 with
every output file, or exit 1 with exactly one line on stderr; never a traceback (an exception
other than ``HandEyeError`` fails the test with its traceback), never a partial ``--out``.

``make test`` runs :data:`CI_EXAMPLES` examples (derandomized under ``CI=true``); ``make fuzz``
sets ``HANDEYE_FUZZ_EXAMPLES`` for many more.
"""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from handeye.cli.main import main
from handeye.io import Dataset, save_native
from handeye.io.output_folder import MARKER
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture
from helpers import png_bytes

# End-to-end CLI runs: in make test, not in the quick loop (make test-fast).
pytestmark = pytest.mark.slow

CI_EXAMPLES = 200
EXAMPLES = int(os.environ.get("HANDEYE_FUZZ_EXAMPLES", CI_EXAMPLES))
OUTPUTS = {
    "result.json",
    "result.yaml",
    "result_easy_handeye2.yaml",
    "handeye_calibration.launch.py",
    "handeye_calibration.urdf",
    "handeye_calibration.urdf.xacro",
}


def _write_valid(root: Path, images: bool) -> None:
    """A valid 6-view eye-in-hand native data set: poses only, or 1x1 images with a board."""
    rng = np.random.default_rng(7)
    cap = simulate_capture(
        random_camera_poses(6, rng), rng, "eye_in_hand", NoiseModel(0.05, 0.5, 0.01, 0.1)
    )
    paths = None
    if images:
        (root / "src").mkdir(parents=True)
        paths = [root / "src" / f"v{i}.png" for i in range(6)]
        for p in paths:
            p.write_bytes(png_bytes(8, 6))
    d = Dataset(
        name="fuzz",
        setup="eye_in_hand",
        T_base_flange=cap.T_base_flange,
        T_cam_target=None if images else cap.T_cam_target,
        image_paths=paths,
        view_names=[f"v{i}.png" for i in range(6)],
        camera={"K": [[600, 0, 4], [0, 600, 3], [0, 0, 1]], "dist": [0, 0, 0, 0, 0]},
        target={"type": "chessboard", "rows": 4, "cols": 5, "square_m": 0.02},
        source=root,
        notes=["fuzz base"],
    )
    save_native(d, root / "set")
    if images:
        shutil.rmtree(root / "src")


_VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-3, 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.lists(st.integers(-2, 5), max_size=4),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=2),
    st.sampled_from(["abc", "none", "webcam", "chessboard", "../../etc/passwd", "/etc/hosts"]),
)


def _paths(cfg: dict, prefix: tuple = ()) -> list[tuple]:
    """Key paths of every entry of a nested mapping."""
    out = []
    for k, v in cfg.items():
        out.append((*prefix, k))
        if isinstance(v, dict):
            out.extend(_paths(v, (*prefix, k)))
    return out


def _parent(cfg: dict, path: tuple) -> dict:
    for k in path[:-1]:
        cfg = cfg[k]
    return cfg


@st.composite
def yaml_edit(draw, cfg: dict) -> None:
    """Drop, rename or retype one entry of the parsed dataset.yaml (in place)."""
    path = draw(st.sampled_from(_paths(cfg)))
    parent, key = _parent(cfg, path), path[-1]
    kind = draw(st.sampled_from(["drop", "rename", "retype", "add"]))
    if kind == "drop":
        del parent[key]
    elif kind == "rename":
        new = draw(st.sampled_from([key[:-1], key + "s", key.upper(), "distortion", "camra"]))
        parent[new or "x"] = parent.pop(key)
    elif kind == "retype":
        parent[key] = draw(_VALUES)
    else:
        parent[draw(st.text(min_size=1, max_size=8))] = draw(_VALUES)


@st.composite
def text_edit(draw, data: bytes) -> bytes:
    """A byte-level change: truncation, a replaced byte range, a re-encoding or a BOM."""
    kind = draw(st.sampled_from(["truncate", "splice", "latin1", "utf16", "garbage"]))
    cut = draw(st.integers(0, max(len(data) - 1, 0)))
    if kind == "truncate":
        return data[:cut]
    if kind == "splice":
        return data[:cut] + draw(st.binary(max_size=8)) + data[cut + draw(st.integers(0, 8)) :]
    if kind == "latin1":
        return data.replace(b"fuzz", "fü\xdf".encode("latin-1"))
    if kind == "utf16":
        return data.decode("utf-8").encode("utf-16")
    return data[:cut] + b"\xff\xfe\x00&a [*a, *a]\n" + data[cut:]


@st.composite
def csv_edit(draw, text: str) -> str:
    """Break a CSV row: drop or add a field, non-numbers, a duplicated or removed row."""
    lines = text.splitlines()
    i = draw(st.integers(1, len(lines) - 1))
    fields = lines[i].split(",")
    kind = draw(st.sampled_from(["drop_field", "add_field", "text", "dup_row", "del_row", "head"]))
    if kind == "drop_field":
        fields.pop(draw(st.integers(0, len(fields) - 1)))
    elif kind == "add_field":
        fields.append(draw(st.sampled_from(["1", "nan", "", "x"])))
    elif kind == "text":
        j = draw(st.integers(0, len(fields) - 1))
        fields[j] = draw(st.sampled_from(["abc", "nan", "inf", "1e400", "", "-0", "1,5"]))
    elif kind == "dup_row":
        lines.insert(i, lines[i])
    elif kind == "del_row":
        del lines[i]
        return "\n".join(lines) + "\n"
    else:
        header = lines[0].split(",")
        header[draw(st.integers(0, len(header) - 1))] = draw(st.sampled_from(["qw", "x", "imag"]))
        lines[0] = ",".join(header)
    lines[i] = ",".join(fields)
    return "\n".join(lines) + "\n"


_BASES: dict[bool, Path] = {}


def _base(images: bool) -> Path:
    """The valid data set of each kind, written once per session."""
    if images not in _BASES:
        root = Path(tempfile.mkdtemp(prefix="handeye-fuzz-"))
        _write_valid(root, images)
        _BASES[images] = root / "set"
    return _BASES[images]


def _run(root: Path, out: Path) -> tuple[int, str]:
    err = io.StringIO()
    # The cheap run (what is fuzzed is the reading of the data set): no held-out loop, no
    # report, one refiner, and a closed form reported, whose bootstrap is one batched solve
    # (the refined method's would re-run the refiner on each of its 100 resamples).
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        code = main(
            ["calibrate", str(root), "--out", str(out), "--quiet", "--no-heldout", "--no-html"]
            + ["--refiner", "lsq-pose", "--method", "park"]
        )
    return code, err.getvalue()


def _check_contract(code: int, err: str, out: Path) -> None:
    """Exit 0 with every output and nothing else, or exit 1 with one line and no --out."""
    leftovers = [p.name for p in out.parent.iterdir() if p.name.startswith(".")]
    assert not leftovers, leftovers
    if code == 0:
        assert {p.name for p in out.iterdir()} == OUTPUTS | {MARKER}
    else:
        assert code == 1, (code, err)
        assert err.count("\n") == 1 and err.startswith("handeye calibrate: error: "), err
        assert not out.exists()


@pytest.mark.parametrize("images", [False, True])
@settings(
    max_examples=EXAMPLES // 2,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(data=st.data())
def test_mutated_data_sets_fail_in_one_line(images, data) -> None:
    """A mutated data set either calibrates (every output written) or exits 1 with one line on
    stderr and no --out; never a traceback, never a partial output folder."""
    base = _base(images)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "set"
        shutil.copytree(base, root)
        target = data.draw(st.sampled_from(["yaml", "yaml_text", "csv", "image"]))
        yml = root / "dataset.yaml"
        if target == "yaml":
            cfg = yaml.safe_load(yml.read_text())
            for _ in range(data.draw(st.integers(1, 3))):
                if isinstance(cfg, dict) and cfg:
                    data.draw(yaml_edit(cfg))
            yml.write_text(yaml.safe_dump(cfg, allow_unicode=True))
        elif target == "yaml_text":
            yml.write_bytes(data.draw(text_edit(yml.read_bytes())))
        elif target == "csv" or not images:
            table = root / "poses.csv"
            table.write_text(data.draw(csv_edit(table.read_text())))
        else:
            png = root / "images" / f"v{data.draw(st.integers(0, 5))}.png"
            blob = png.read_bytes()
            png.write_bytes(blob[: data.draw(st.integers(0, len(blob) - 1))])
        out = Path(tmp) / "out"
        code, err = _run(root, out)
        _check_contract(code, err, out)


# ---------------------------------------------------------------- the readers' other inputs
#
# The same contract for the files a run reads besides the data set: every mutated input either
# loads or raises a HandEyeError (any other exception fails the test with its traceback), and
# within READ_SECONDS. The mutations: byte changes, bit flips and zeroed runs
# (_mutate_bytes), and yaml_edit's key changes for the parsed JSON and YAML.

#: Longest a reader may take on one mutated file (seconds; each valid one reads in well under 1).
READ_SECONDS = 10.0
#: Examples per surface under make test (make fuzz: HANDEYE_FUZZ_EXAMPLES // 4 each).
READER_EXAMPLES = max(EXAMPLES // 4, 10)
_READER_SETTINGS = settings(
    max_examples=READER_EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


def _loads_or_refuses(read) -> object | None:
    """``read()``'s value, or None when it raised a HandEyeError; within READ_SECONDS."""
    from handeye.errors import HandEyeError

    start = time.monotonic()
    try:
        return read()
    except HandEyeError:
        return None
    finally:
        assert time.monotonic() - start < READ_SECONDS


def _mutate_bytes(data, blob: bytes) -> bytes:
    """A byte-level change drawn from ``data``: truncation, a replaced range, bits flipped at
    random offsets, a zeroed run, inserted garbage, or (for text) a UTF-16 re-encoding. A plain
    function, not a strategy: hypothesis would print a strategy's arguments (the whole file)."""
    kinds = ["truncate", "splice", "flip", "zero", "garbage"]
    try:
        text = blob.decode("utf-8")
        kinds.append("utf16")
    except UnicodeDecodeError:
        text = None
    kind = data.draw(st.sampled_from(kinds))
    cut = data.draw(st.integers(0, max(len(blob) - 1, 0)))
    if kind == "utf16" and text is not None:
        return text.encode("utf-16")
    if kind == "truncate":
        return blob[:cut]
    if kind == "splice":
        return (
            blob[:cut]
            + data.draw(st.binary(max_size=8))
            + blob[cut + data.draw(st.integers(0, 8)) :]
        )
    if kind == "garbage":
        return blob[:cut] + b"\xff\xfe\x00&a [*a, *a]\n" + blob[cut:]
    out = bytearray(blob)
    if kind == "flip" and out:
        for _ in range(data.draw(st.integers(1, 8))):
            k = data.draw(st.integers(0, len(out) - 1))
            out[k] ^= 1 << data.draw(st.integers(0, 7))
    else:
        n = data.draw(st.integers(1, 64))
        out[cut : cut + n] = bytes(len(out[cut : cut + n]))
    return bytes(out)


_BAGS: dict[str, Path] = {}


def _valid_bag(kind: str) -> Path:
    """A small pose-topic bag of each kind (ROS 1; ROS 2 sqlite3 and mcap), written once."""
    if kind not in _BAGS:
        from handeye.geometry.se3 import invert
        from handeye.io.bag_write import BagContent, write_bag
        from handeye.simulation import default_ground_truth
        from handeye.simulation.streams import stop_and_go

        rng = np.random.default_rng(14)
        X, Y = default_ground_truth("eye_in_hand")
        motion = stop_and_go(Y @ random_camera_poses(4, rng) @ invert(X), 0.4, 0.3)
        t_r = np.arange(0.0, motion.duration_s, 0.05)
        t_c = np.arange(0.02, motion.duration_s - 0.05, 0.1)
        content = BagContent(
            tf=[
                (float(t), "base_link", "tool0", T)
                for t, T in zip(t_r, motion.pose_at(t_r), strict=True)
            ],
            target_poses=list(zip(t_c, invert(motion.pose_at(t_c) @ X) @ Y, strict=True)),
        )
        root = Path(tempfile.mkdtemp(prefix="handeye-fuzz-bag-"))
        name = "cap.bag" if kind == "ros1" else "cap"
        _BAGS[kind] = write_bag(root / name, content, ros1=kind == "ros1", storage=kind)
    return _BAGS[kind]


@pytest.mark.parametrize("kind", ["ros1", "sqlite3", "mcap"])
@_READER_SETTINGS
@given(data=st.data())
def test_mutated_bags_load_or_refuse(kind, data) -> None:
    """A ROS 1 or ROS 2 bag with mutated bytes (its data file; a ROS 2 bag's metadata.yaml
    too) loads or raises a HandEyeError, in bounded time; never another exception."""
    pytest.importorskip("rosbags")
    from handeye.io.bag import load_bag

    base = _valid_bag(kind)
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / base.name
        if base.is_dir():
            shutil.copytree(base, bag)
            files = sorted(p.name for p in bag.iterdir())
            victim = bag / data.draw(st.sampled_from(files))
        else:
            shutil.copy(base, bag)
            victim = bag
        victim.write_bytes(_mutate_bytes(data, victim.read_bytes()))
        _loads_or_refuses(
            lambda: load_bag(bag, target_pose_topic="/target_pose", flange_frame="tool0")
        )


_RESULT: dict[str, bytes] = {}


def _valid_result() -> bytes:
    """The result.json of a cheap run on the pose-only fuzz data set, written once."""
    if not _RESULT:
        out = _base(False).parent / "result-out"
        code, err = _run(_base(False), out)
        assert code == 0, err
        _RESULT["json"] = (out / "result.json").read_bytes()
    return _RESULT["json"]


@_READER_SETTINGS
@given(data=st.data())
def test_mutated_result_files_load_or_refuse(data) -> None:
    """load_result on a mutated result.json (keys dropped, renamed, retyped; bytes changed)
    gives a SavedResult whose verdict and view paths read, or a ResultFileError."""
    import json

    from handeye.errors import HandEyeError
    from handeye.io.result_file import load_result

    raw = _valid_result()
    if data.draw(st.booleans()):
        doc = json.loads(raw)
        for _ in range(data.draw(st.integers(1, 3))):
            if isinstance(doc, dict) and doc:
                data.draw(yaml_edit(doc))
        raw = json.dumps(doc).encode()
    else:
        raw = _mutate_bytes(data, raw)
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "result.json"
        f.write_bytes(raw)
        saved = _loads_or_refuses(lambda: load_result(f))
        if saved is not None:
            assert saved.verdict in (None, "good", "usable", "do not use")
            for view in saved.data.get("views") or []:
                if isinstance(view, dict) and isinstance(view.get("file"), str):
                    with contextlib.suppress(HandEyeError):
                        saved.resolve(view["file"])


_TARGETS = [
    {"type": "chessboard", "rows": 4, "cols": 5, "square_m": 0.02},
    {"type": "charuco", "squares_x": 5, "squares_y": 4, "square_m": 0.03, "marker_m": 0.02,
     "dictionary": "DICT_5X5_100"},
    {"type": "circle_grid", "rows": 4, "cols": 11, "pitch_m": 0.02, "asymmetric": True},
]  # fmt: skip


@_READER_SETTINGS
@given(data=st.data())
def test_mutated_target_files_load_or_refuse(data) -> None:
    """A mutated --target YAML file (keys dropped, renamed, retyped; bytes changed) is read or
    refused with a HandEyeError, as handeye calibrate --target reads it."""
    from handeye.cli.dataset import _target

    cfg = dict(data.draw(st.sampled_from(_TARGETS)))
    if data.draw(st.booleans()):
        for _ in range(data.draw(st.integers(1, 3))):
            if cfg:
                data.draw(yaml_edit(cfg))
        raw = yaml.safe_dump(cfg, allow_unicode=True).encode()
    else:
        raw = _mutate_bytes(data, yaml.safe_dump(cfg).encode())
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "target.yaml"
        f.write_bytes(raw)
        _loads_or_refuses(lambda: _target(str(f)))


_URDF_NUMBERS = ["nan", "inf", "1e400", "0.5_0", "", "1 2", "x", "-0", "1e308 1e308 1e308"]


@st.composite
def xml_edit(draw, text: str) -> str:
    """A change to URDF XML: an attribute's value replaced (numbers with non-numbers,
    non-finite or too few values; names with others), an element dropped, or a byte change."""
    import re

    kind = draw(st.sampled_from(["value", "drop", "bytes"]))
    if kind == "bytes":
        return draw(text_edit(text.encode())).decode("utf-8", "replace")  # a URDF is ~5 kB
    if kind == "value":
        spans = [m.span(1) for m in re.finditer(r'="([^"]*)"', text)]
        a, b = draw(st.sampled_from(spans))
        value = draw(st.sampled_from([*_URDF_NUMBERS, "base_link", "tool0", "fixed", "prismatic"]))
        return text[:a] + value + text[b:]
    elements = [
        m.span() for m in re.finditer(r"<(origin|axis|limit|parent|child|joint)\b[^>]*/>", text)
    ]
    a, b = draw(st.sampled_from(elements))
    return text[:a] + text[b:]


@_READER_SETTINGS
@given(data=st.data())
def test_mutated_urdfs_load_or_refuse(data) -> None:
    """A mutated URDF is read or refused with a HandEyeError both by the camera chain of
    --camera-urdf (link_transform) and by the robot of plan --urdf (load_urdf)."""
    from handeye.io.urdf_chain import link_transform
    from handeye.kinematics import get_robot
    from urdf_samples import model_urdf

    text = data.draw(xml_edit(model_urdf(get_robot("ur5e"))))
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "robot.urdf"
        f.write_text(text, encoding="utf-8")
        _loads_or_refuses(lambda: link_transform(f, "flange", "tool0"))
        from handeye.kinematics.urdf import load_urdf

        _loads_or_refuses(lambda: load_urdf(f, "base_link", "tool0"))
