"""handeye calibrate and handeye demo: exit codes, files written, JSON keys, one-line errors."""

from __future__ import annotations

import inspect
import json
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from handeye.cli.main import main
from handeye.io.result_file import SCHEMA_VERSION
from helpers import SHARED_SETS, needs_datasets

I10 = SHARED_SETS["fishros_i10"]
FILES = (
    "result.json",
    "result.yaml",
    "result_easy_handeye2.yaml",
    "handeye_calibration.launch.py",
    "handeye_calibration.urdf",
    "handeye_calibration.urdf.xacro",
    "report.html",
)


@pytest.fixture
def shared_pipeline(monkeypatch, shared_run):
    """``handeye.pipeline.run_pipeline`` answering from ``shared_run`` when called on a shared
    set with every default setting (what ``calibrate --quiet`` passes unless told otherwise),
    so the CLI does not repeat a pipeline run of the session; other calls run as usual. The
    test must have been answered so."""
    import handeye.pipeline

    real = handeye.pipeline.run_pipeline
    defaults = {
        k: p.default
        for k, p in inspect.signature(real).parameters.items()
        if p.kind is inspect.Parameter.KEYWORD_ONLY
    }
    served = []

    def run_pipeline(dataset, **settings):
        # how many processes detect, and through the cache or not, does not change the result
        settings = {k: v for k, v in settings.items() if k not in ("jobs", "cache")}
        if {**defaults, **settings} == defaults:
            source = Path(dataset.source).resolve()
            for name, path in SHARED_SETS.items():
                path = path.resolve()
                if source == path or path in source.parents:  # a folder set's main file
                    cached = shared_run(name)
                    if np.array_equal(cached.dataset.T_base_flange, dataset.T_base_flange):
                        served.append(name)
                        return cached
        return real(dataset, **settings)

    monkeypatch.setattr(handeye.pipeline, "run_pipeline", run_pipeline)
    yield
    assert served, "run_pipeline was not answered from shared_run; see shared_pipeline"


def _check_outputs(out: Path) -> dict:
    """Every output file exists; result.json has its keys and a rigid X; the report embeds its
    plots and no script."""
    for f in FILES:
        assert (out / f).is_file(), f
    d = json.loads((out / "result.json").read_text())
    for key in ("setup", "method", "hand_eye", "methods", "views", "skipped", "suspects"):
        assert key in d, key
    assert "verdict" in d and d["schema_version"] == SCHEMA_VERSION == "1.2"
    u = d["uncertainty"]
    assert np.shape(u["cov_X"]) == (6, 6) and "parametrisation" in u
    assert len(u["sigma_trans_mm"]) == 3 and len(u["sigma_rot_deg"]) == 3
    assert u["trans_mm_95"] > 0 and u["rot_deg_95"] > 0
    assert d["verdict"]["level"] in ("good", "usable", "do not use")
    assert d["method"] in d["methods"]
    for m in d["methods"].values():
        assert {d["hand_eye"], "spread_mm", "spread_deg", "heldout_px"} <= set(m)
    X = np.array(d[d["hand_eye"]]["matrix"])
    assert X.shape == (4, 4) and np.allclose(X[3], [0, 0, 0, 1])
    np.testing.assert_allclose(X[:3, :3] @ X[:3, :3].T, np.eye(3), atol=1e-9)
    html = (out / "report.html").read_text()
    assert html.count("<svg ") >= 2
    assert not re.search(r"(src|href)=\"?https?:", html)
    # The report names every file written beside it and the link the ROS files publish.
    files = html[html.index('id="files"') : html.index("</table>", html.index('id="files"'))]
    for f in FILES[:-1]:
        assert f"<code>{f}</code>" in files, f
    ros = d["ros"]
    assert f"publish <b>{ros['parent_frame']} -&gt; {ros['child_frame']}</b>" in files
    # This run's easy_handeye namespace and easy_handeye2 name, not placeholders.
    assert f"~/.ros/easy_handeye/{ros['easy_handeye_namespace'].strip('/')}.yaml" in files
    assert "&lt;namespace&gt;" not in files and "&lt;name&gt;" not in files
    return d


@needs_datasets
@pytest.mark.slow
def test_calibrate_pose_only_set(tmp_path, capsys, shared_pipeline):
    """A pose-only set: exit 0, every file, held-out px not available, table printed; the
    pixel refiner that cannot run is named in the table footer, result.json and the report."""
    out = tmp_path / "i10"
    assert main(["calibrate", str(I10), "--out", str(out), "--quiet"]) == 0
    d = _check_outputs(out)
    assert all(m["heldout_px"] is None for m in d["methods"].values())
    # 27 pose pairs: the robust default's left-out views are listed in skipped, none is lost.
    robust = [s for s in d["skipped"] if s["reason"].startswith("robust (ransac): left out")]
    assert d["setup"] == "eye_in_hand" and len(d["views"]) + len(robust) == 27
    text = capsys.readouterr().out
    assert "spread_mm" in text and "park" in text and "report:" in text
    note = "refiner lsq-reproj not run: the reprojection cost needs image points"
    assert note in d["notes"] and not any(n.startswith("lsq-reproj") for n in d["methods"])
    # What the reader skipped (the file's trailing 4x4 matrix lines) is reported, not lost.
    skipped_lines = [n for n in d["notes"] if n.startswith("data set: 4 non-data line(s)")]
    assert len(skipped_lines) == 1 and f"note: {skipped_lines[0]}\n" in text
    assert f"note: {note}\n" in text
    assert f"<li>{note}</li>" in (out / "report.html").read_text()
    y = yaml.safe_load((out / "result.yaml").read_text())
    np.testing.assert_allclose(
        [y["transformation"][k] for k in "xyz"], d["T_flange_cam"]["xyz_m"], atol=1e-12
    )


@needs_datasets
@pytest.mark.slow
def test_calibrate_image_set_keeps_the_partial_view(tmp_path, capsys, shared_pipeline):
    """ric_charuco: every view kept by the robust default, image 2 (4 corners) too, and
    15.png (8 corners, 5.8 mm off the others, within its own PnP noise); held-out px per
    method."""
    out = tmp_path / "charuco"
    charuco = SHARED_SETS["ric_charuco"]
    assert main(["calibrate", str(charuco), "--out", str(out), "--quiet"]) == 0
    d = _check_outputs(out)
    # 2.png's 4 corners determine a pose; 15.png's few corners fix its pose loosely.
    assert d["skipped"] == []
    assert {"2.png", "15.png"} <= {Path(v["file"]).name for v in d["views"]}
    assert all(m["heldout_px"] > 0 for m in d["methods"].values())
    assert d["intrinsics"]["mode"] == "refine"
    assert "0 left out" in capsys.readouterr().out


@needs_datasets
@pytest.mark.slow
def test_fail_on_poor_exits_3_unless_good(tmp_path, capsys, shared_pipeline):
    """--fail-on-poor: exit 3 when the verdict is not good, 0 when it is; the outputs are
    written either way and the terminal ends with the verdict."""
    out = tmp_path / "o"
    code = main(["calibrate", str(I10), "--out", str(out), "--quiet", "--fail-on-poor"])
    d = json.loads((out / "result.json").read_text())
    assert code == (0 if d["verdict"]["level"] == "good" else 3)
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert last == f"verdict: {d['verdict']['level']}: {d['verdict']['reason']}"


def test_calibrate_missing_dataset_is_one_line_error(tmp_path, capsys):
    """A missing data set: exit code 1 and one line on stderr."""
    assert main(["calibrate", str(tmp_path / "nope"), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("handeye calibrate: error:") and "\n" not in err


@needs_datasets
def test_calibrate_unknown_refiner_is_error(tmp_path, capsys):
    """An unknown refiner name: exit 1, the message lists the available ones."""
    code = main(["calibrate", str(I10), "--out", str(tmp_path), "--refiner", "magic", "--quiet"])
    assert code == 1
    assert "refiner 'magic' is not available; available:" in capsys.readouterr().err


@pytest.mark.slow
def test_demo_runs_pipeline_end_to_end(demo_eye_to_hand):
    """handeye demo renders a capture, writes it as a native data set with images, calibrates it
    through detection (pixels measured) and ends with the report path."""
    code, out, stdout = demo_eye_to_hand
    assert code == 0
    _check_outputs(out)
    assert (out / "dataset" / "dataset.yaml").is_file()
    assert len(list((out / "dataset" / "images").glob("*.png"))) == 5
    result = json.loads((out / "result.json").read_text(encoding="utf-8"))
    assert result["skipped"] == [] and len(result["views"]) == 5
    assert all(v["pnp_rmse_px"] < 0.5 for v in result["views"])  # rendered corners found
    # Written through a staging folder, the files are named at their final place (relative).
    assert result["dataset"]["folder"] == "dataset"
    assert all((out / "dataset" / v["file"]).is_file() for v in result["views"])
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]
    assert result["methods"][result["method"]]["heldout_px"] is not None
    lines = stdout.strip().splitlines()
    assert lines[-1] == f"report written to {(out / 'report.html').resolve()}"


@needs_datasets
def test_calibrate_refuses_bad_options_before_any_work(tmp_path, capsys):
    """--every on a non-ETH set, an unknown --method and an --out that is a file each fail at
    once with one line naming the option."""
    afile = tmp_path / "afile"
    afile.write_text("x")
    cases = [
        (["--every", "3"], "--every applies to ETH pose streams only"),
        (["--method", "foo"], "method: unknown 'foo'; choose 'auto', a closed form"),
        (["--out", str(afile)], f"--out: {afile} exists and is not a folder"),
    ]
    for extra, message in cases:
        args = ["calibrate", str(I10), "--out", str(tmp_path / "o"), "--quiet", *extra]
        assert main(args) == 1
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err


@needs_datasets
def test_calibrate_refuses_millimetres(tmp_path, capsys):
    """A pose-only set whose translations are millimetres is refused instead of producing a
    result 1000 times off."""
    from handeye.cli.main import main as cli

    text = I10.read_text().splitlines()
    out_lines = []
    for line in text:
        parts = line.split(",")
        if len(parts) > 3 and parts[0].strip() in ("hand", "eye"):
            parts[1:4] = [str(float(v) * 1000) for v in parts[1:4]]
        out_lines.append(",".join(parts))
    mm = tmp_path / I10.name
    mm.write_text("\n".join(out_lines) + "\n")
    assert cli(["calibrate", str(mm), "--out", str(tmp_path / "o"), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "look like millimetres" in err and err.count("\n") == 1


@pytest.mark.slow
def test_camera_of_another_image_size_is_a_note_in_result_and_report(
    demo_eye_to_hand, tmp_path, capsys
):
    """A camera stated for 1920 x 1080 with the demo's 1280 x 1024 images: calibrate (auto
    intrinsics) goes on with the images' size and says so as a note in result.json, the
    report and the terminal, not as a Python warning."""
    import shutil
    import warnings

    from handeye.errors import HandEyeWarning

    _, demo, _ = demo_eye_to_hand
    ds = tmp_path / "ds"
    shutil.copytree(demo / "dataset", ds)
    cfg = yaml.safe_load((ds / "dataset.yaml").read_text(encoding="utf-8"))
    cfg["camera"]["image_size"] = [1920, 1080]
    (ds / "dataset.yaml").write_text(yaml.safe_dump(cfg), encoding="utf-8")
    argv = ["calibrate", str(ds), "--out", str(tmp_path / "out"), "--quiet", "--no-heldout",
            "--refiner", "lsq-pose"]  # fmt: skip
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert main(argv) == 0
    assert not [w for w in caught if issubclass(w.category, HandEyeWarning)]
    note = (
        "camera image_size 1920 x 1080 differs from the images' 1280 x 1024 (view00.png); "
        "intrinsics 'auto' uses the images' size 1280 x 1024"
    )
    result = json.loads((tmp_path / "out" / "result.json").read_text(encoding="utf-8"))
    assert any(note in n for n in result["notes"])
    assert note.replace("'", "&#x27;") in (tmp_path / "out" / "report.html").read_text("utf-8")
    assert note in capsys.readouterr().out


@pytest.mark.slow
def test_demo_without_rosbags_skips_the_bag_step(tmp_path, capsys, monkeypatch):
    """Installed without rosbags (pip --no-deps): the demo calibrates the native data set,
    says that the bag step was skipped and why, and keeps its report (exit 0)."""
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "rosbags" else real(name, *a)
    )
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--quiet", "--views", "5"]) == 0
    text = capsys.readouterr().out
    assert "the ROS 2 bag step skipped: rosbags is missing (pip install rosbags)" in text
    assert "ROS 2 bag" not in text.split("error against the ground truth")[1]
    assert (out / "report.html").is_file() and not (out / "demo_bag").exists()
