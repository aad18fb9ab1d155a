"""`handeye plan --strategy optimal` and `handeye plan --next --dataset`: end to end, tiny."""

from __future__ import annotations

import numpy as np
import pytest

from handeye.cli.main import main
from handeye.geometry.se3 import invert
from handeye.io import Dataset
from handeye.io.native import save_native
from handeye.planning import forward_kinematics, plan_optimal, read_plan_csv, read_plan_json
from handeye.simulation.camera import CameraModel, SimBoard


def test_plan_strategy_optimal_writes_a_reachable_plan(tmp_path, capsys):
    """The optimal plan prints its predicted sigmas and travel and writes JSON and CSV whose
    joints reproduce the flange poses."""
    out, csv = tmp_path / "p.json", tmp_path / "p.csv"
    argv = ["plan", "--strategy", "optimal", "--views", "4", "--pool", "20", "-o", str(out),
            "--csv", str(csv)]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "optimal design of 4 views for ur5e" in text and "predicted std of X" in text
    assert "joint-space travel" in text
    plan = read_plan_json(out)
    assert plan.robot == "ur5e" and plan.parameters["strategy"] == "optimal"
    assert len(plan.prediction["sigma_trans_mm"]) == 3
    np.testing.assert_allclose(forward_kinematics("ur5e", plan.q), plan.T_base_flange, atol=1e-6)
    np.testing.assert_allclose(read_plan_csv(csv).T_base_flange, plan.T_base_flange, atol=1e-12)


def _dataset(tmp_path):
    """A pose-only native data set of 6 exact views with a chessboard and a camera."""
    p = plan_optimal(6, pool_size=20, max_passes=0)
    board, cam = SimBoard(), CameraModel()
    ds = Dataset(
        name="tiny",
        setup="eye_in_hand",
        T_base_flange=p.T_base_flange,
        T_cam_target=invert(p.T_target_cam) @ board.T_target_board,
        image_paths=None,
        view_names=[f"v{i}" for i in range(6)],
        camera={"K": cam.K, "dist": cam.dist_coeffs, "image_size": list(cam.image_size)},
        target={"type": "chessboard", "rows": board.rows, "cols": board.cols, "square_m": 0.02},
        source=tmp_path,
    )
    return save_native(ds, tmp_path / "ds").parent


def test_plan_next_proposes_views_for_a_dataset(tmp_path, capsys):
    """--next reads the data set, prints the sigmas after each proposal and writes them."""
    folder = _dataset(tmp_path)
    out = tmp_path / "next.json"
    argv = ["plan", "--next", "--dataset", str(folder), "--k", "2", "--pool", "20",
            "-o", str(out)]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "6 views of tiny so far, 2 proposals" in text
    assert "+ proposal 2" in text
    plan = read_plan_json(out)
    assert len(plan.T_base_flange) == 2
    vals = plan.prediction["criterion_values"]
    assert len(vals) == 3 and vals[0] > vals[1] > vals[2]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--next"], "--next: give the views captured so far with --dataset DIR"),
        (["--dataset", "x"], "--dataset: only used with --next"),
        (["--strategy", "optimal", "--views", "2"], "--views: expected 3 <= views"),
    ],
)
def test_plan_optimal_options_are_checked(argv, message, capsys):
    """Inconsistent optimal / next options are one-line errors with exit code 1."""
    assert main(["plan", *argv]) == 1
    assert message in capsys.readouterr().err
