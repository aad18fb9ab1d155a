"""Malformed non-pose arguments raise InvalidArgumentError (a HandEyeError and a ValueError)."""

from __future__ import annotations

import numpy as np
import pytest

import handeye
from handeye import HandEyeError, InvalidArgumentError, refine_x
from handeye.cli.main import main
from handeye.geometry.se3 import compose
from handeye.optimizers import minimize_de, minimize_dlh_gwo_de, minimize_gwo, minimize_igwo
from handeye.refine.objectives import GeodesicObjective, PaperObjective, make_objective
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture
from handeye.solvers.motions import motions_from_poses
from handeye.vision import Chessboard, target_from_dict
from handeye.vision.detect import detect
from handeye.vision.intrinsics import calibrate_intrinsics
from handeye.vision.pnp import check_intrinsics


def _sphere(X):
    return np.sum(np.asarray(X) ** 2, axis=1)


@pytest.fixture(scope="module")
def capture():
    rng = np.random.default_rng(3)
    return simulate_capture(random_camera_poses(8, rng), rng, "eye_in_hand", NoiseModel())


def test_class_is_exported_and_compatible():
    """InvalidArgumentError is public, a HandEyeError and a ValueError."""
    assert handeye.InvalidArgumentError is InvalidArgumentError
    assert issubclass(InvalidArgumentError, HandEyeError)
    assert issubclass(InvalidArgumentError, ValueError)


@pytest.mark.parametrize(
    "minimize", [minimize_gwo, minimize_igwo, minimize_de, minimize_dlh_gwo_de]
)
def test_optimizer_budget_and_options(minimize):
    """Each minimiser refuses a budget below the initial population and a bad pop or repair."""
    lb, ub = -np.ones(2), np.ones(2)
    with pytest.raises(
        InvalidArgumentError, match="budget: 10 cannot pay for the initial population of 30"
    ):
        minimize(_sphere, lb, ub, budget=10, pop=30)
    with pytest.raises(InvalidArgumentError, match=r"pop: expected an integer >= 3, got 2"):
        minimize(_sphere, lb, ub, budget=100, pop=2)
    with pytest.raises(InvalidArgumentError, match="repair: expected one of"):
        minimize(_sphere, lb, ub, budget=100, repair="wrap")
    with pytest.raises(InvalidArgumentError, match=r"lb, ub: need lb < ub, got lb\[1\] = 1.0"):
        minimize(_sphere, np.array([-1.0, 1.0]), ub, budget=100)


def test_de_rates_and_bounds():
    """F, CR outside [0, 1] and non-finite bounds name the argument and the value."""
    lb, ub = -np.ones(2), np.ones(2)
    with pytest.raises(InvalidArgumentError, match=r"F: expected a value in \[0, 1\], got 1.5"):
        minimize_de(_sphere, lb, ub, budget=100, F=1.5)
    with pytest.raises(InvalidArgumentError, match=r"CR: expected a value in \[0, 1\], got -0.1"):
        minimize_dlh_gwo_de(_sphere, lb, ub, budget=100, CR=-0.1)
    with pytest.raises(InvalidArgumentError, match=r"lb, ub: bounds must be finite, got lb"):
        minimize_gwo(_sphere, lb, np.array([1.0, np.inf]), budget=100)


def test_refine_box_and_options(capture):
    """refine checks box and options itself, before any optimiser runs."""
    F, C, X0 = capture.T_base_flange, capture.T_cam_target, capture.X_true
    with pytest.raises(InvalidArgumentError, match="box: half-widths must be positive"):
        refine_x(F, C, X0, optimizer="gwo", budget=60, box=(0.01, 0.0))
    with pytest.raises(InvalidArgumentError, match="box: expected two half-widths"):
        refine_x(F, C, X0, optimizer="gwo", budget=60, box=0.01)
    with pytest.raises(InvalidArgumentError, match=r"options: optimizer 'gwo' accepts \["):
        refine_x(F, C, X0, optimizer="gwo", budget=60, options={"F": 0.5})
    with pytest.raises(InvalidArgumentError, match=r"F: expected a value in \[0, 1\], got 2"):
        refine_x(F, C, X0, optimizer="de", budget=60, options={"F": 2})
    with pytest.raises(InvalidArgumentError, match=r"options\['CR'\]: expected a number"):
        refine_x(F, C, X0, optimizer="de", budget=60, options={"CR": "high"})
    with pytest.raises(InvalidArgumentError, match="options: optimizer 'lm' takes no options"):
        refine_x(F, C, X0, optimizer="lm", budget=60, options={"F": 0.5})


def test_objectives(capture):
    """Objective options and names are InvalidArgumentError with expected and actual values."""
    m = motions_from_poses(capture.T_base_flange, capture.T_cam_target, "eye_in_hand")
    with pytest.raises(InvalidArgumentError, match="e2_variant: expected one of .* got 'max'"):
        PaperObjective(m, e2_variant="max")
    with pytest.raises(InvalidArgumentError, match="form: expected 'moments' or 'direct'"):
        PaperObjective(m, form="fast")
    with pytest.raises(InvalidArgumentError, match="give either weight or X_ref, got neither"):
        GeodesicObjective(m)
    with pytest.raises(InvalidArgumentError, match="weight: expected a positive finite number"):
        GeodesicObjective(m, weight=-1.0)
    with pytest.raises(InvalidArgumentError, match="objective: expected one of .* got 'l1'"):
        make_objective("l1", m, X_ref=capture.X_true)
    with pytest.raises(InvalidArgumentError, match=r"x: expected candidates of shape \(P, 7\)"):
        PaperObjective(m)(np.zeros((2, 6)))


def test_geometry_and_setup():
    """compose() with nothing to compose and an unknown setup name are argument errors."""
    with pytest.raises(InvalidArgumentError, match="Ts: compose needs at least one transform"):
        compose()
    T = np.tile(np.eye(4), (3, 1, 1))
    with pytest.raises(InvalidArgumentError, match="setup: expected one of"):
        motions_from_poses(T, T, "eye_on_hand")


def test_vision_arguments():
    """Targets, intrinsics and detection options raise InvalidArgumentError naming them."""
    with pytest.raises(InvalidArgumentError, match="square_m: 25.0 m is larger than 1 m"):
        Chessboard(rows=6, cols=9, square_m=25.0)
    with pytest.raises(InvalidArgumentError, match="target type: expected one of"):
        target_from_dict({"type": "hexagon"})
    with pytest.raises(InvalidArgumentError, match=r"K: expected shape \(3, 3\), got \(2, 2\)"):
        check_intrinsics(np.eye(2), None)
    with pytest.raises(InvalidArgumentError, match="dist: coefficients must be finite, got"):
        check_intrinsics(np.eye(3), [0.0, np.nan, 0.0, 0.0, 0.0])
    with pytest.raises(InvalidArgumentError, match="mode: expected one of .* got 'guess'"):
        calibrate_intrinsics([], (640, 480), mode="guess")
    board = Chessboard(rows=6, cols=9, square_m=0.025)
    with pytest.raises(InvalidArgumentError, match=r"image: expected shape \(H, W\)"):
        detect(np.zeros((4, 4, 2), dtype=np.uint8), board)
    with pytest.raises(InvalidArgumentError, match="target: expected a Chessboard, Charuco or"):
        detect(np.zeros((40, 40), dtype=np.uint8), "chessboard")


def test_cli_prints_an_argument_error_as_one_line(tmp_path, capsys):
    """The CLI turns an InvalidArgumentError into one stderr line and exit code 1."""
    code = main(["plan", "--views", "2", "--trials", "0", "-o", str(tmp_path / "p.json")])
    err = capsys.readouterr().err
    assert code == 1
    assert err.count("\n") == 1 and "n: expected an integer number of views >= 3, got 2" in err
