"""handeye calibrate's result options: --json alone on stdout, --verbose, every exit code, the
camera-link options and their errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from handeye.cli.main import main
from handeye.geometry.se3 import make_transform

ARGS = ["--quiet", "--no-html"]
#: The optical frame in a RealSense-like camera_link: 15 mm along y, rpy (-90, 0, -90) deg.
T_LINK_CAM = make_transform(
    Rotation.from_euler("xyz", [-90, 0, -90], degrees=True).as_matrix(), [0, 0.015, 0]
)
LINK_ARGS = ["0", "0.015", "0", "-0.5", "0.5", "-0.5", "0.5"]  # the same, x y z qx qy qz qw


@pytest.fixture
def served(monkeypatch, small_runs):
    """``served(setup, quality)``: the data set's main file, with ``run_pipeline`` answering
    from ``small_runs`` for that data set (the CLI's wiring is tested, not the pipeline). The
    tests that use it are marked slow: they run the CLI end to end (small_runs is a pipeline run,
    the outputs are written)."""
    import handeye.pipeline

    def serve(setup: str, quality: str = "good"):
        main_file, result = small_runs(setup, quality)

        def run_pipeline(dataset, **settings):
            assert np.array_equal(dataset.T_base_flange, result.dataset.T_base_flange)
            return result

        monkeypatch.setattr(handeye.pipeline, "run_pipeline", run_pipeline)
        return main_file, result

    return serve


@pytest.mark.slow
def test_json_prints_result_json_alone_on_stdout(tmp_path, capsys, served):
    """--json: stdout is result.json's text and nothing else; the summary is on stderr."""
    main_file, result = served("eye_in_hand")
    out = tmp_path / "o"
    assert main(["calibrate", str(main_file), "--out", str(out), "--json", *ARGS]) == 0
    cap = capsys.readouterr()
    assert cap.out == (out / "result.json").read_text(encoding="utf-8")
    assert json.loads(cap.out)["T_flange_cam"]["matrix"] == result.X.tolist()
    assert "verdict: good" in cap.err and "T_flange_cam: xyz" in cap.err


@pytest.mark.slow
def test_verbose_adds_stage_times_and_per_view_table(tmp_path, capsys, served):
    """--verbose prints each stage's time and a row per view; without it neither appears."""
    main_file, result = served("eye_to_hand")
    args = ["calibrate", str(main_file), *ARGS]
    assert main([*args, "--out", str(tmp_path / "a")]) == 0
    quiet = capsys.readouterr().out
    assert main([*args, "--out", str(tmp_path / "b"), "--verbose"]) == 0
    verbose = capsys.readouterr().out
    assert "time per stage:" not in quiet and "time per stage:" in verbose
    lines = verbose.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("view "))
    rows = [line.split()[0] for line in lines[start + 1 : start + 1 + len(result.view_names)]]
    assert rows == result.view_names


@pytest.mark.slow
@pytest.mark.parametrize(
    ("quality", "extra", "code"),
    [("good", ["--fail-on-poor"], 0), ("poor", ["--fail-on-poor"], 3), ("poor", [], 0)],
)
def test_exit_code_follows_the_verdict(tmp_path, capsys, served, quality, extra, code):
    """Exit 0 for a good verdict, 3 for a poor one with --fail-on-poor (0 without); the outputs
    are written either way."""
    main_file, result = served("eye_in_hand", quality)
    assert result.verdict.level == ("good" if quality == "good" else "do not use")
    out = tmp_path / "o"
    assert main(["calibrate", str(main_file), "--out", str(out), *ARGS, *extra]) == code
    assert (out / "result.json").is_file() and (out / "handeye_calibration.urdf").is_file()


def test_exit_codes_1_and_2_and_the_help(tmp_path, capsys):
    """Bad input exits 1 with one line; an unparsable command line exits 2; --help lists every
    exit code."""
    assert main(["calibrate", str(tmp_path / "none"), "--out", str(tmp_path / "o")]) == 1
    assert capsys.readouterr().err.count("\n") == 1
    for argv in (["calibrate"], ["calibrate", "d", "--out", "o", "--no-such-option"]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2
    with pytest.raises(SystemExit):
        main(["calibrate", "--help"])
    text = capsys.readouterr().out
    for line in ("  0    calibrated", "  1    error", "  2    usage", "  3    --fail-on-poor"):
        assert line in text


@pytest.mark.slow
@pytest.mark.parametrize("how", ["quaternion", "urdf"])
def test_camera_link_options_publish_the_link(tmp_path, capsys, served, how):
    """--camera-link-to-optical (or --camera-urdf with the link names) makes every ROS file
    publish camera_link at X @ inv(link -> optical); result.json's ros block says so."""
    main_file, result = served("eye_in_hand")
    if how == "quaternion":
        extra, link = ["--camera-link-to-optical", *LINK_ARGS], "camera_link"
    else:
        urdf = tmp_path / "cam.urdf"
        urdf.write_text(
            '<robot name="c"><link name="cl"/><link name="opt"/><joint name="j" type="fixed">'
            '<parent link="cl"/><child link="opt"/>'
            '<origin xyz="0 0.015 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/></joint>'
            "</robot>"
        )
        extra = ["--camera-urdf", str(urdf), "--camera-link", "cl", "--optical-frame", "opt"]
        link = "cl"
    out = tmp_path / "o"
    assert main(["calibrate", str(main_file), "--out", str(out), *ARGS, *extra]) == 0
    y = yaml.safe_load((out / "result.yaml").read_text())
    t = y["transformation"]
    R = Rotation.from_quat([t["qx"], t["qy"], t["qz"], t["qw"]]).as_matrix()
    published = make_transform(R, [t["x"], t["y"], t["z"]])
    np.testing.assert_allclose(published @ T_LINK_CAM, result.X, atol=1e-12)
    assert y["tracking_base_frame"] == link
    ros = json.loads((out / "result.json").read_text())["ros"]
    assert ros["child_frame"] == link
    np.testing.assert_allclose(ros["T_camlink_cam"]["matrix"], T_LINK_CAM, atol=1e-12)
    text = capsys.readouterr().out
    # The published link's own numbers are printed (they are not X's), for a check against CAD.
    xyz = " ".join(f"{1e3 * v:.2f}" for v in published[:3, 3])
    assert f"publishing tool0 -> {link} at xyz {xyz} mm, rpy " in text
    assert not any("REP 103" in n for n in json.loads((out / "result.json").read_text())["notes"])


@pytest.mark.slow
def test_an_inverted_camera_link_transform_is_noted(tmp_path, served):
    """--camera-link-to-optical typed the other way (optical -> link, as tf2_echo prints with
    its frames swapped): the run says that the optical frame does not look forward along
    camera_link's x (REP 103) and how to fix it."""
    main_file, _ = served("eye_in_hand")
    inverted = ["0", "0.015", "0", "0.5", "-0.5", "0.5", "0.5"]
    out = tmp_path / "o"
    argv = ["calibrate", str(main_file), "--out", str(out), *ARGS]
    assert main([*argv, "--camera-link-to-optical", *inverted]) == 0
    notes = json.loads((out / "result.json").read_text())["notes"]
    note = next(n for n in notes if "REP 103" in n)
    assert "(0, -1, 0) in camera_link" in note and "give its inverse" in note


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--camera-link-to-optical", "0", "0", "0", "0", "0", "0", "0.9"], "has norm 0.9"),
        (["--camera-link", "cl"], "--camera-link applies with --camera-urdf only"),
        (["--camera-urdf", "x.urdf"], "--camera-urdf needs --optical-frame"),
        (
            ["--camera-urdf", "x.urdf", "--camera-link-to-optical", *LINK_ARGS],
            "give one of them",
        ),
        (["--easy-handeye-namespace", "9bad"], "is not a ROS namespace"),
    ],
)
def test_camera_option_errors_before_any_work(tmp_path, capsys, extra, message):
    """Each malformed or conflicting camera option is one line, before the data set is read."""
    argv = ["calibrate", str(tmp_path / "never_read"), "--out", str(tmp_path / "o"), *extra]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err
    assert not (tmp_path / "o").exists()
