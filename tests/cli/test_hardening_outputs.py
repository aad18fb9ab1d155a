"""Nothing the user owns is ever lost (issue 24, outputs): an --out that is or holds an input,
a foreign folder, the current folder or a link is refused before any work; files are never
replaced without --overwrite; concurrent runs on one --out; default modes; dataset init writes
nothing when its camera is bad."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cli.test_hardening import FAST, _fail, _native
from handeye.cli.main import main
from handeye.errors import DatasetError, InvalidArgumentError
from handeye.io import save_native
from handeye.io.output_folder import MARKER, OutputFiles, OutputFolder, write_file
from helpers import png_bytes

TARGET = "{type: chessboard, rows: 9, cols: 11, square_m: 0.02}"


def _tree(root: Path) -> dict[str, bytes | str | None]:
    """Every entry under ``root``: files with their bytes, links with their target, folders
    as None."""

    def content(p: Path) -> bytes | str | None:
        if p.is_symlink():
            return os.readlink(p)
        return None if p.is_dir() else p.read_bytes()

    return {p.relative_to(root).as_posix(): content(p) for p in sorted(root.rglob("*"))}


@pytest.fixture
def no_work(monkeypatch):
    """The pipeline fails the test if it runs: a refusal must come before any work."""
    import handeye.pipeline

    def work(*a, **k):
        raise AssertionError("the pipeline ran")

    monkeypatch.setattr(handeye.pipeline, "run_pipeline", work)


# ------------------------------------------------------------------ --out against the inputs


@pytest.mark.usefixtures("no_work")
def test_out_that_is_the_data_set_is_refused(tmp_path, capsys) -> None:
    """``calibrate ds --out ds --overwrite`` deleted dataset.yaml and the tables on main."""
    ds = _native(tmp_path / "ds")
    before = _tree(tmp_path)
    _fail(
        capsys,
        ["calibrate", str(ds), "--out", str(ds), "--overwrite", *FAST],
        r"--out: .*ds is the data set .*ds, an input of this run: .*choose a folder outside",
    )
    assert _tree(tmp_path) == before


@pytest.mark.usefixtures("no_work")
def test_out_that_holds_the_data_set_is_refused(tmp_path, capsys) -> None:
    """``calibrate proj/ds --out proj --overwrite`` deleted the whole project on main, an
    unrelated notes.txt included; the data set named by its dataset.yaml alike."""
    ds = _native(tmp_path / "proj" / "ds")
    (tmp_path / "proj" / "notes.txt").write_text("mine")
    before = _tree(tmp_path)
    for data in (ds, ds / "dataset.yaml"):
        _fail(
            capsys,
            ["calibrate", str(data), "--out", str(tmp_path / "proj"), "--overwrite", *FAST],
            r"--out: .*proj holds the data set .*ds.*, an input of this run",
        )
    assert _tree(tmp_path) == before


@pytest.mark.usefixtures("no_work")
def test_out_holding_an_image_named_outside_the_data_set_is_refused(tmp_path, capsys) -> None:
    """With --allow-outside-paths a data set's images may lie anywhere: an --out holding one
    is refused once the data set is read, before the pipeline, and the images are kept."""
    rng = np.random.default_rng(0)
    shots = tmp_path / "shots"
    shots.mkdir()
    for i in range(4):
        (shots / f"{i}.png").write_bytes(png_bytes(64, 48))
    cam = {"K": [[50.0, 0, 32], [0, 50.0, 24], [0, 0, 1]], "dist": [0.0] * 5}
    from handeye.io import Dataset

    F = np.tile(np.eye(4), (4, 1, 1))
    F[:, :3, 3] = rng.normal(size=(4, 3))
    board = {"type": "chessboard", "rows": 9, "cols": 11, "square_m": 0.02}
    images = sorted(shots.iterdir())
    d = Dataset("d", "eye_in_hand", F, None, images, [p.name for p in images], cam, board, shots)
    save_native(d, tmp_path / "ds")
    import shutil

    import yaml

    shutil.rmtree(tmp_path / "ds" / "images")
    cfg = yaml.safe_load((tmp_path / "ds" / "dataset.yaml").read_text())
    cfg["images"] = "../shots"
    (tmp_path / "ds" / "dataset.yaml").write_text(yaml.safe_dump(cfg))
    (shots / MARKER).write_text('{"files": ["0.png", "1.png", "2.png", "3.png"]}')  # a decoy
    before = _tree(tmp_path)
    _fail(
        capsys,
        ["calibrate", str(tmp_path / "ds"), "--out", str(shots), "--overwrite",
         "--allow-outside-paths", *FAST],
        r"--out: .*shots holds the image .*0\.png, an input of this run",
    )  # fmt: skip
    assert _tree(tmp_path) == before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_out_inside_the_data_set_replaces_only_itself(tmp_path) -> None:
    """``--out ds/results``: accepted (nothing the run reads is under it); --overwrite
    replaces that earlier output and nothing else of the data set."""
    ds = _native(tmp_path / "ds")
    inputs = [("the data set", ds)]
    for text in ("first", "second"):
        with OutputFolder(ds / "results", overwrite=True, inputs=inputs) as tmp:
            (tmp / "result.json").write_text(text)
    assert (ds / "results" / "result.json").read_text() == "second"
    assert {p.name for p in ds.iterdir()} == {
        "dataset.yaml",
        "poses.csv",
        "cam_target.csv",
        "results",
    }
    assert not [p for p in ds.iterdir() if p.name.startswith(".")]


# ------------------------------------------------------------------ --overwrite: ours only


@pytest.mark.usefixtures("no_work")
@pytest.mark.parametrize("command", ["calibrate", "demo"])
def test_overwrite_of_a_foreign_folder_is_refused(tmp_path, capsys, command) -> None:
    """--overwrite of a folder no handeye run wrote names its files and deletes none."""
    out = tmp_path / "thesis"
    out.mkdir()
    (out / "chapter1.tex").write_text("mine")
    (out / "result.json").write_text("{}")  # a file of that name is not a mark of ours
    data = [str(_native(tmp_path / "d"))] if command == "calibrate" else []
    before = _tree(tmp_path)
    _fail(
        capsys,
        [command, *data, "--out", str(out), "--overwrite", "--quiet"],
        r"--out: .*thesis holds files no handeye run wrote \(chapter1\.tex, result\.json; an "
        r"earlier run lists what it wrote in \.handeye-output\.json\); --overwrite replaces only "
        r"an earlier output folder",
    )
    assert _tree(tmp_path) == before


def test_overwrite_keeps_a_file_the_user_added_to_an_earlier_output(tmp_path) -> None:
    """A file put into an earlier output folder afterwards is not the run's to delete."""
    out = tmp_path / "out"
    with OutputFolder(out) as tmp:
        (tmp / "result.json").write_text("{}")
        (tmp / "bag_images").mkdir()
        (tmp / "bag_images" / "0.png").write_bytes(b"x")
    (out / "bag_images" / "mine.txt").write_text("notes")
    before = _tree(out)
    with pytest.raises(InvalidArgumentError, match=r"no handeye run wrote \(bag_images/mine\.txt"):
        OutputFolder(out, overwrite=True)
    assert _tree(out) == before
    (out / "bag_images" / "mine.txt").unlink()
    with OutputFolder(out, overwrite=True) as tmp:
        (tmp / "result.json").write_text("new")
    assert sorted(_tree(out)) == [MARKER, "result.json"]


# ------------------------------------------------------------------ --out . and links


@pytest.mark.usefixtures("no_work")
@pytest.mark.parametrize("out", [".", "..", "here"])
def test_out_that_is_or_holds_the_current_folder(tmp_path, capsys, monkeypatch, out) -> None:
    """``--out .`` (and a folder holding the current one) failed after the work on main, when
    stdout had said 'written to result.json'; now before it, and the folder is not moved."""
    data = _native(tmp_path / "d")
    here = tmp_path / "here"
    here.mkdir()
    monkeypatch.chdir(here)
    for contents in ([], ["notes.txt"]):
        for name in contents:
            (here / name).write_text("mine")
        before = _tree(tmp_path)
        arg = str(here) if out == "here" else out
        err = _fail(
            capsys,
            ["calibrate", str(data), "--out", arg, "--overwrite", *FAST],
            r"--out: .* (is|holds) the current folder, which the run cannot replace",
        )
        assert "written" not in capsys.readouterr().out and "Traceback" not in err
        assert _tree(tmp_path) == before


@pytest.mark.usefixtures("no_work")
@pytest.mark.parametrize("dangling", [False, True])
def test_out_that_is_a_symbolic_link(tmp_path, capsys, dangling) -> None:
    """A linked --out failed after the work on main; now it is refused before it, and neither
    the link nor its target changes."""
    target = tmp_path / "real"
    if not dangling:
        with OutputFolder(target) as tmp:  # even an earlier output of ours
            (tmp / "result.json").write_text("{}")
    link = tmp_path / "link"
    link.symlink_to(target, target_is_directory=True)
    data = _native(tmp_path / "d")
    before = _tree(tmp_path)
    _fail(
        capsys,
        ["calibrate", str(data), "--out", str(link), "--overwrite", *FAST],
        r"--out: .*link is a symbolic link \(to .*real\); give the folder itself",
    )
    assert link.is_symlink() and _tree(tmp_path) == before


# ------------------------------------------------------------------ modes, locks


def test_outputs_get_the_default_modes(tmp_path) -> None:
    """Folders 0o777 and files 0o666 less the umask (tempfile's 0o700 / 0o600 on main)."""
    old = os.umask(0o027)
    try:
        with OutputFolder(tmp_path / "out") as tmp:
            (tmp / "result.json").write_text("{}")
        write_file(tmp_path / "plan.json", "{}")
        _native(tmp_path / "ds")  # save_native
    finally:
        os.umask(old)
    assert (tmp_path / "out").stat().st_mode & 0o777 == 0o750
    assert (tmp_path / "plan.json").stat().st_mode & 0o777 == 0o640
    assert (tmp_path / "ds" / "poses.csv").stat().st_mode & 0o777 == 0o640


def _load(root: Path):
    from handeye.io import load_dataset

    return load_dataset(root)


@pytest.mark.usefixtures("no_work")
def test_concurrent_runs_on_one_out(tmp_path, capsys) -> None:
    """A second run on an --out being written is refused in one line before its work (on main
    both exited 0 and the second replaced the first); the lock of a killed run does not count."""
    data, out = str(_native(tmp_path / "d")), tmp_path / "out"
    code = f"from handeye.io.output_folder import OutputFolder as O; f = O({str(out)!r}); " \
        "print('locked', flush=True); import time; time.sleep(60)"  # fmt: skip
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    first = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, env=env)
    try:
        assert first.stdout is not None and first.stdout.readline() == b"locked\n"
        _fail(
            capsys,
            ["calibrate", data, "--out", str(out), *FAST],
            rf"--out: .*out is being written by another handeye run \(process {first.pid}, ",
        )
        assert not out.exists()
    finally:
        first.send_signal(signal.SIGKILL)
        first.wait()
    assert (tmp_path / ".out.lock").exists()  # left by the killed run: stale, ignored
    t0 = time.perf_counter()
    with OutputFolder(out) as tmp:
        (tmp / "result.json").write_text("{}")
    assert time.perf_counter() - t0 < 1.0
    assert not (tmp_path / ".out.lock").exists()


# ------------------------------------------------------------------ files: plan, save_native


def test_plan_does_not_replace_an_existing_file(tmp_path, capsys) -> None:
    """``plan -o FILE`` / ``--csv FILE`` replaced any file on main (a data set's poses.csv);
    now refused before the work unless --overwrite, and never for an input (--dataset)."""
    ds = _native(tmp_path / "ds")
    poses = (ds / "poses.csv").read_bytes()
    base = ["plan", "--views", "5", "--step", "1", "--trials", "0"]
    for flag in ("-o", "--csv"):
        _fail(
            capsys,
            [*base, flag, str(ds / "poses.csv")],
            rf"{'-o/--out' if flag == '-o' else '--csv'}: .*poses\.csv already exists; pass "
            r"--overwrite to replace it",
        )
    _fail(
        capsys,
        ["plan", "--next", "--dataset", str(ds / "poses.csv"), "--overwrite", "-o",
         str(ds / "poses.csv")],
        r"-o/--out: .*poses\.csv is --dataset .*poses\.csv, an input of this run",
    )  # fmt: skip
    assert (ds / "poses.csv").read_bytes() == poses
    out = tmp_path / "plan.json"
    out.write_text("old")
    assert main([*base, "-o", str(out), "--overwrite"]) == 0
    assert out.read_text().startswith("{")
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_a_file_created_while_writing_is_not_replaced(tmp_path) -> None:
    """The placing is a hard link: a file that appears after the check is kept, and the other
    files of the same write are not placed either."""
    a, b = tmp_path / "a.json", tmp_path / "b.csv"
    files = OutputFiles([(a, "-o"), (b, "--csv")])
    with pytest.raises(InvalidArgumentError, match=r"--csv: .*b\.csv was created by someone"):
        with files as (ta, tb):
            ta.write_text("plan")
            tb.write_text("table")
            b.write_text("theirs")
    assert not a.exists() and b.read_text() == "theirs"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.csv"]


def test_save_native_checks_every_file_before_writing(tmp_path) -> None:
    """A folder with a poses.csv but no dataset.yaml: save_native replaced the table on main."""
    d = _load(_native(tmp_path / "src"))
    out = tmp_path / "out"
    out.mkdir()
    (out / "poses.csv").write_text("mine")
    with pytest.raises(DatasetError, match=r"poses\.csv: already exists \(pass overwrite=True"):
        save_native(d, out)
    assert _tree(out) == {"poses.csv": b"mine"}


# ------------------------------------------------------------------ dataset init


@pytest.mark.parametrize(
    "K", [[-500, 0, 320, 0, 500, 240, 0, 0, 1], [0] * 9], ids=["fx<0", "zero"]
)
def test_dataset_init_with_a_bad_camera_writes_nothing(tmp_path, capsys, K) -> None:
    """fx < 0 or an all-zero K: exit 1 naming --camera (on main the message named a temporary
    file), and the folder as it was: no dataset.yaml, no poses.csv, no temporary file."""
    ds = tmp_path / "ds"
    (ds / "images").mkdir(parents=True)
    for i in range(3):
        (ds / "images" / f"{i}.png").write_bytes(png_bytes(640, 480))
        np.savetxt(ds / "images" / f"{i}.txt", np.eye(4))
    cam = tmp_path / "cam.yaml"
    cam.write_text(
        "image_width: 640\nimage_height: 480\n"
        f"camera_matrix: {{rows: 3, cols: 3, data: {K}}}\n"
        "distortion_coefficients: {rows: 1, cols: 5, data: [0, 0, 0, 0, 0]}\n"
    )
    before = _tree(ds)
    _fail(
        capsys,
        ["dataset", "init", str(ds), "--target", TARGET, "--camera", str(cam)],
        r"--camera .*cam\.yaml: camera: K must have fx, fy > 0",
    )
    assert _tree(ds) == before


def test_planted_lock_and_marker_cannot_break_anything(tmp_path) -> None:
    """A link planted as the lock file would have the lock truncate its target, and a FIFO as
    the marker hang the check: the link is refused, the FIFO read as no marker (foreign)."""
    mine = tmp_path / "bashrc"
    mine.write_text("mine")
    (tmp_path / ".out.lock").symlink_to(mine)
    with pytest.raises(InvalidArgumentError, match=r"\.out\.lock is a symbolic link, not a lock"):
        OutputFolder(tmp_path / "out")
    assert mine.read_text() == "mine" and not (tmp_path / "out").exists()
    (tmp_path / ".out.lock").unlink()
    out = tmp_path / "out"
    out.mkdir()
    os.mkfifo(out / MARKER)
    (out / "data.bin").write_bytes(b"mine")
    with pytest.raises(InvalidArgumentError, match=r"no handeye run wrote \(data\.bin; "):
        OutputFolder(out, overwrite=True)
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "data.bin"]
