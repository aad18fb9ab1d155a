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
    "handeye_joint.urdf",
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
