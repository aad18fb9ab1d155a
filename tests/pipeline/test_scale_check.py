"""A wrong target size, which the robot's motion measures: ``handeye calibrate`` names the size
the motion says in its output, result.json's notes and verdict, and the report; an exact size
is never named."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from handeye.cli.main import main
from handeye.io import Dataset, save_native
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture

SQUARE_M = 0.025
CHESSBOARD = {"type": "chessboard", "rows": 5, "cols": 8, "square_m": SQUARE_M}


def _calibrate(folder: Path, capsys) -> tuple[str, dict, str]:
    """(stdout, result.json, report.html) of ``handeye calibrate`` on ``folder``."""
    out = folder.parent / f"{folder.name}_out"
    code = main(["calibrate", str(folder), "--out", str(out), "--quiet", "--no-heldout"])
    assert code == 0
    result = json.loads((out / "result.json").read_text(encoding="utf-8"))
    return capsys.readouterr().out, result, (out / "report.html").read_text(encoding="utf-8")


def _pose_only_set(tmp_path: Path, factor: float) -> Path:
    """A native pose-only set of 10 views whose camera translations are ``factor`` times the
    truth: what PnP gives with a target size ``factor`` times the printed one."""
    rng = np.random.default_rng(21)
    cap = simulate_capture(random_camera_poses(10, rng), rng, "eye_in_hand", NoiseModel())
    C = cap.T_cam_target.copy()
    C[:, :3, 3] *= factor
    ds = Dataset(
        name=f"scaled_{factor}",
        setup="eye_in_hand",
        T_base_flange=cap.T_base_flange,
        T_cam_target=C,
        image_paths=None,
        view_names=[f"v{i}" for i in range(10)],
        camera=None,
        target=CHESSBOARD,
        source=".",
    )
    save_native(ds, tmp_path / f"set_{factor}")
    return tmp_path / f"set_{factor}"


def _assert_named(stdout: str, result: dict, report: str, ratio: str, says: str) -> None:
    head = f"square size looks {ratio}x the given 25 mm: the robot's motion says {says} +- "
    assert f"note: {head}" in stdout
    assert "verdict: do not use:" in stdout and head in stdout.split("verdict: ")[1]
    assert any(n.startswith(head) for n in result["notes"])
    assert result["verdict"]["level"] == "do not use" and head in result["verdict"]["reason"]
    assert head.replace("'", "&#x27;") in report or head in report
    assert "check the target's square size (square_m: " in stdout


@pytest.mark.parametrize(
    ("factor", "ratio", "says"), [(1.25, "0.80", "20.0"), (0.8, "1.25", "31.2")]
)
def test_a_wrong_square_size_is_named_everywhere(tmp_path, capsys, factor, ratio, says):
    """Camera translations 1.25x (0.8x) the truth, as from a target described 25 mm when the
    print is 20 mm (31.25 mm): the size the robot's motion says, with its standard error, in
    the CLI's note and verdict, result.json and the report."""
    stdout, result, report = _calibrate(_pose_only_set(tmp_path, factor), capsys)
    _assert_named(stdout, result, report, ratio, says)


def test_an_exact_square_size_is_not_named(tmp_path, capsys):
    """The same capture with metric camera translations: no note, the verdict not capped."""
    stdout, result, report = _calibrate(_pose_only_set(tmp_path, 1.0), capsys)
    assert "square size looks" not in stdout and "scaling them by" not in stdout
    assert not [n for n in result["notes"] if "square size" in n]
    assert result["verdict"]["level"] != "do not use"
    assert "square size looks" not in report


def _rendered_set(tmp_path: Path, square_factor: float) -> Path:
    """A native set of 8 rendered chessboard views (the demo's camera and board, 20 mm squares)
    whose target description gives the squares ``square_factor`` times their printed size."""
    from handeye.cli.demo import _visible_views
    from handeye.geometry.se3 import invert
    from handeye.planning.flange import flange_poses_from_camera
    from handeye.simulation import default_ground_truth
    from handeye.simulation.measure import FlangeNoise, PnPNoise
    from handeye.simulation.render import render_view
    from handeye.vision.imageio import write_image

    rng = np.random.default_rng(3)
    measure = PnPNoise(robot=FlangeNoise(0.01, 0.1))
    cam, board = measure.camera, measure.board
    T_target_cam = _visible_views(8, rng, measure)
    X, Y = default_ground_truth("eye_in_hand")
    F = measure.measure_robot(flange_poses_from_camera(T_target_cam, X, Y, "eye_in_hand"), rng)
    images = tmp_path / "images"
    images.mkdir()
    paths = [
        write_image(
            images / f"view{i:02d}.png",
            render_view(board, cam, T, rng, blur=measure.blur_px, noise_sigma=measure.image_noise),
        )
        for i, T in enumerate(invert(T_target_cam))
    ]
    target = board.chessboard().to_dict()
    target["square_m"] *= square_factor
    ds = Dataset(
        name="rendered",
        setup="eye_in_hand",
        T_base_flange=F,
        T_cam_target=None,
        image_paths=paths,
        view_names=[p.name for p in paths],
        camera={"K": cam.K, "dist": cam.dist_coeffs, "image_size": cam.image_size},
        target=target,
        source=tmp_path,
    )
    save_native(ds, tmp_path / "set")
    return tmp_path / "set"


@pytest.mark.slow
@pytest.mark.parametrize(("square_factor", "ratio"), [(1.25, "0.80"), (0.8, "1.25")])
def test_a_wrong_square_size_is_named_end_to_end(tmp_path, capsys, square_factor, ratio):
    """Rendered images of a 20 mm board described as 25 mm (16 mm): detection, PnP and the
    closed forms run as for any set, and the output names the 20 mm the robot's motion says."""
    stdout, result, report = _calibrate(_rendered_set(tmp_path, square_factor), capsys)
    given = 20.0 * square_factor
    head = f"square size looks {ratio}x the given {given:.4g} mm: the robot's motion says 20.0 +- "
    assert f"note: {head}" in stdout
    assert any(n.startswith(head) for n in result["notes"])
    assert result["verdict"]["level"] == "do not use" and head in result["verdict"]["reason"]
    assert head.replace("'", "&#x27;") in report or head in report


def test_large_sets_test_the_scale_on_spread_pairs(monkeypatch):
    """Above the size where the closed forms stream their moments the scale test reads the
    spread pairs, and names the same factor."""
    import handeye.calibration.moments as moments
    from handeye.calibration import calibrate
    from handeye.pipeline.checks import scale_error

    rng = np.random.default_rng(4)
    cap = simulate_capture(random_camera_poses(30, rng), rng, "eye_in_hand", NoiseModel())
    C = cap.T_cam_target.copy()
    C[:, :3, 3] *= 1.25
    X = calibrate(cap.T_base_flange, C, "eye_in_hand", "park", scale="estimate").X
    small = scale_error(cap.T_base_flange, C, "eye_in_hand", X, CHESSBOARD)
    monkeypatch.setattr(moments, "STREAM_MOTIONS", 100)  # 435 pairs: streamed
    large = scale_error(cap.T_base_flange, C, "eye_in_hand", X, CHESSBOARD)
    assert small is not None and large is not None
    assert small.startswith("square size looks 0.80x") and large.startswith(
        "square size looks 0.80x"
    )
