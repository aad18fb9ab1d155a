"""What every experiment runner shares: the simulated setup, noise models, one trial's metrics,
summaries (median and interquartile range), CSV/markdown writers, and the progress callback.

The setup (eye-in-hand, as in the paper): X = ``T_flange_cam`` is the simulator's default
(:func:`handeye.simulation.default_ground_truth`: camera about 0.1 m off the flange, tilted
10 deg); the board lies on a table 0.45 m in front of and 0.1 m beside a UR5e base, normal up
(:data:`Y_TABLE` = ``T_base_target``), so every plan of the experiments is reachable and joint
noise can be simulated through the arm's kinematics.

Noise models (:func:`make_noise`), all stated per axis as standard deviations:

* ``"pnp"``: :class:`handeye.simulation.PnPNoise` defaults: 0.2 px corner noise on a 5 x 8
  corner, 20 mm chessboard, 1280 x 1024 px camera with f = 1100 px and k1 = -0.12, pose by PnP;
  robot flange noise 0.01 deg / 0.1 mm, independent per view;
* ``"pnp-joint"``: the same camera; robot noise in joint space through UR5e kinematics: joint
  zero offsets of 0.02 deg drawn once per capture (a miscalibrated kinematic model, errors
  correlated between nearby poses) plus 0.005 deg encoder noise per view;
* ``"gaussian"``: :class:`handeye.simulation.NoiseModel` defaults (camera 0.05 deg / 0.5 mm,
  robot 0.01 deg / 0.1 mm on the poses).

Metrics of a calibration (:func:`evaluate`): the paper's e1 and e2 (eq. 7, e2 as norm ratio,
:class:`handeye.refine.objectives.PaperObjective`) over the consecutive motions (the paper's
pairing), and the error of X against the truth: rotation angle (degrees) and translation distance
(mm). The closed forms are solved on the same consecutive motions.
"""

from __future__ import annotations

import csv
import warnings
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from handeye.calibration import calibrate
from handeye.errors import HandEyeWarning, InvalidArgumentError
from handeye.geometry.se3 import make_transform, pose_distance
from handeye.refine.objectives import PaperObjective
from handeye.simulation import (
    FlangeNoise,
    JointNoise,
    NoiseModel,
    PnPNoise,
    SimulatedCapture,
    default_ground_truth,
    simulate_capture,
)
from handeye.solvers.motions import motions_from_poses

__all__ = [
    "METHODS",
    "NOISE_MODELS",
    "PAIRS",
    "Progress",
    "X_TRUE",
    "Y_TABLE",
    "evaluate",
    "fmt_med_iqr",
    "make_noise",
    "quartiles",
    "random_plan",
    "scheme_plan",
    "simulate",
    "write_csv",
]

#: The paper's four closed forms (Table 1), in its column order.
METHODS = ("tsai", "park", "horaud", "daniilidis")
#: The paper's view pairing: consecutive views.
PAIRS = "consecutive"
#: Noise model names accepted by :func:`make_noise`.
NOISE_MODELS = ("pnp", "pnp-joint", "gaussian")
#: Ground truth of the experiments (metres).
X_TRUE = default_ground_truth("eye_in_hand")[0]
Y_TABLE = make_transform(np.eye(3), [0.45, 0.1, 0.0])

#: ``progress(i, n)``: called after each of n units of work.
Progress = Callable[[int, int], None]


def make_noise(name: str, scale: float = 1.0) -> NoiseModel | PnPNoise:
    """The named noise model (module docstring), every standard deviation times ``scale``."""
    model: NoiseModel | PnPNoise
    if name == "pnp":
        model = PnPNoise(robot=FlangeNoise())
    elif name == "pnp-joint":
        model = PnPNoise(robot=JointNoise())
    elif name == "gaussian":
        model = NoiseModel()
    else:
        raise InvalidArgumentError(
            f"noise: unknown model {name!r}; choose one of {', '.join(NOISE_MODELS)}"
        )
    return model if scale == 1.0 else model.scaled(scale)


def scheme_plan(n: int = 19, radius: float = 0.06, distance: float = 0.38) -> NDArray:
    """The paper's star scheme (``handeye.plan_star``, default step), camera poses (n, 4, 4)."""
    from handeye.planning.star import plan_star

    return plan_star(n, radius, distance)


def random_plan(
    n: int, rng: np.random.Generator, distance: float = 0.38, baseline: str = "wide"
) -> NDArray:
    """The paper's scheme one: n random views that see the whole board and that the UR5e can
    reach with the experiments' X and Y.

    Views come from :func:`handeye.planning.random_baseline` at |Pc| = ``distance`` (its
    documented distribution: distance 0.8-1.2 |Pc|, aim point within 2 cm of the centre) with
    the tilt and roll limits of the named ``baseline``
    (:data:`handeye.planning.RANDOM_BASELINES`: ``"wide"`` tilt <= 35 deg and any roll,
    ``"narrow"`` tilt <= 15 deg and no roll, ``"narrow-roll"`` tilt <= 15 deg and roll
    +-15 deg), conditioned by rejection on the robot's reachability, so that every noise model
    sees the same views.
    """
    from handeye.kinematics import solve_ik
    from handeye.planning.baseline import RANDOM_BASELINES, random_baseline

    if baseline not in RANDOM_BASELINES:
        raise InvalidArgumentError(
            f"baseline: unknown random baseline {baseline!r}; choose one of "
            f"{', '.join(RANDOM_BASELINES)}"
        )
    tilt, roll = (RANDOM_BASELINES[baseline][k] for k in ("max_tilt_deg", "max_roll_deg"))
    kept: list[NDArray] = []
    while len(kept) < n:
        for T in random_baseline(n, rng, distance, max_tilt_deg=tilt, max_roll_deg=roll):
            F = Y_TABLE @ T @ np.linalg.inv(X_TRUE)
            if solve_ik("ur5e", F).reachable:
                kept.append(T)
    return np.array(kept[:n])


def simulate(T_target_cam: NDArray, rng: np.random.Generator, noise) -> SimulatedCapture:
    """One eye-in-hand capture of the plan with the experiments' ground truth."""
    return simulate_capture(T_target_cam, rng, "eye_in_hand", noise, X_TRUE, Y_TABLE)


def _metrics(obj: PaperObjective, X: NDArray, X_true: NDArray) -> dict[str, float]:
    e1, e2 = (float(v[0]) for v in obj.terms(X[None]))
    ang, dist = pose_distance(X, X_true)
    return {
        "e1": e1,
        "e2": e2,
        "rot_err_deg": float(np.degrees(ang)),
        "trans_err_mm": float(1e3 * dist),
    }


def evaluate(
    cap: SimulatedCapture, methods: Sequence[str] = METHODS, pairs: str = PAIRS
) -> tuple[dict[str, dict[str, float]], dict[str, NDArray], PaperObjective]:
    """Solve a capture with each closed form; the paper's e1, e2 and the errors against truth.

    ``pairs`` is the solvers' view pairing, ``"consecutive"`` (the paper's, default) or
    ``"all"``; e1 and e2 are always taken over the consecutive motions, as the paper does.

    Returns
    -------
    metrics : dict
        ``{method: {"e1", "e2", "rot_err_deg", "trans_err_mm"}}``.
    X : dict
        ``{method: X (4, 4)}``.
    objective : PaperObjective
        The paper's objective over the capture's consecutive motions.
    """
    motions = motions_from_poses(cap.T_base_flange, cap.T_cam_target, "eye_in_hand", PAIRS)
    obj = PaperObjective(motions)
    out, Xs = {}, {}
    with warnings.catch_warnings():
        # Small rotations between the scheme's views are the experiment, not news.
        warnings.simplefilter("ignore", HandEyeWarning)
        for m in methods:
            X = calibrate(cap.T_base_flange, cap.T_cam_target, "eye_in_hand", m, pairs).X
            Xs[m] = X
            out[m] = _metrics(obj, X, cap.X_true)
    return out, Xs, obj


def quartiles(values: Iterable[float]) -> tuple[float, float, float]:
    """(25th percentile, median, 75th percentile) of the finite values (NaN if none)."""
    a = np.asarray(list(values), dtype=float)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return (float("nan"),) * 3
    q = np.quantile(a, [0.25, 0.5, 0.75])
    return float(q[0]), float(q[1]), float(q[2])


def fmt_med_iqr(values: Iterable[float], scale: float = 1.0, digits: int = 4) -> str:
    """``"median [q25, q75]"`` of ``values * scale``."""
    q1, med, q3 = (scale * v for v in quartiles(values))
    return f"{med:.{digits}f} [{q1:.{digits}f}, {q3:.{digits}f}]"


def write_csv(path: Path, rows: Sequence[dict], columns: Sequence[str]) -> Path:
    """Write ``rows`` (dicts) with the given column order; floats with full precision."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(columns), extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})
    return path


def read_csv(path: Path) -> list[dict]:
    """Rows of a CSV written by :func:`write_csv`, numbers converted back to float/int."""

    def conv(v: str):
        try:
            return int(v)
        except ValueError:
            try:
                return float(v)
            except ValueError:
                return v

    with Path(path).open(newline="") as f:
        return [{k: conv(v) for k, v in r.items()} for r in csv.DictReader(f)]
