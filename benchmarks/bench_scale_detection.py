"""The metric solvers' scale tests against the truth: the warning, Andreff's and Li's repair.

Two decisions read the camera translations' scale (:mod:`handeye.solvers.scale_fit`): the
warning that metric input looks scaled (every metric solve), and, when Andreff's or Li's joint
linear system returns a rotation block off unit scale, whether that is scaled input (keep the
joint solution, whose translation is metric) or a scale the motions leave free (every camera
motion about one common point: re-solve in two steps). This benchmark counts, per design,
noise and input, how often each fires and X's translation error of Andreff and Li:

- designs: 19 and 6 random views (:func:`handeye.simulation.random_camera_poses`, 0.3-0.5 m),
  the star plans of 19 and 10 views (:func:`handeye.planning.plan_star`, every optical axis
  through the board centre), each eye-in-hand;
- noise: Gaussian pose noise (camera 0.05 deg / 0.5 mm, robot 0.01 deg / 0.1 mm per axis),
  the same times 4, camera-only (robot exact), and PnP on noisy corners (0.2 px;
  :func:`handeye.simulation.points.simulate_point_capture`);
- input: metric, or the camera translations divided by a factor drawn log-uniformly from
  [0.2, 0.8] or [1.25, 5].

Run:

    .venv/bin/python benchmarks/bench_scale_detection.py --captures 100
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import itertools  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402

import numpy as np  # noqa: E402

import handeye  # noqa: E402
from handeye.planning import plan_star  # noqa: E402
from handeye.simulation import (  # noqa: E402
    FlangeNoise,
    NoiseModel,
    PnPNoise,
    random_camera_poses,
    simulate_capture,
)
from handeye.simulation.points import simulate_point_capture  # noqa: E402

DESIGNS = {
    "random 19": lambda rng: random_camera_poses(19, rng),
    "random 6": lambda rng: random_camera_poses(6, rng),
    "star 19": lambda rng: plan_star(19, 0.06, 0.38),
    "star 10": lambda rng: plan_star(10, 0.06, 0.38),
}
NOISES = {
    "pose": NoiseModel(),
    "pose x4": NoiseModel().scaled(4.0),
    "camera only": NoiseModel(0.05, 0.5, 0.0, 0.0),
    "pnp 0.2 px": PnPNoise(0.2, robot=FlangeNoise(0.01, 0.1)),
}
METHODS = ("park", "andreff", "li")


def one(args):
    """Per method: (scale warning, two-step repair, X's translation error mm) on one capture."""
    design, noise_name, scaled, seed = args
    rng = np.random.default_rng(seed)
    views, noise = DESIGNS[design](rng), NOISES[noise_name]
    if isinstance(noise, PnPNoise):
        cap = simulate_point_capture(views, rng, "eye_in_hand", noise).capture
    else:
        cap = simulate_capture(views, rng, noise=noise)
    C = cap.T_cam_target.copy()
    if scaled:
        lo, hi = (0.2, 0.8) if rng.random() < 0.5 else (1.25, 5.0)
        C[:, :3, 3] /= np.exp(rng.uniform(np.log(lo), np.log(hi)))
    out = {}
    for m in METHODS:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                X = handeye.calibrate(cap.T_base_flange, C, method=m).X
            except handeye.HandEyeError:
                out[m] = None
                continue
        text = [str(w.message) for w in caught]
        out[m] = (
            any("after scaling them by" in t for t in text),
            any("joint linear system does not fix" in t for t in text),
            1e3 * float(np.linalg.norm(X[:3, 3] - cap.X_true[:3, 3])),
        )
    return design, noise_name, scaled, out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--captures", type=int, default=100, help="captures per cell")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    cells = list(itertools.product(DESIGNS, NOISES, (False, True)))
    jobs = [(d, n, s, seed) for d, n, s in cells for seed in range(args.captures)]
    with ProcessPoolExecutor(args.workers) as ex:
        rows = list(ex.map(one, jobs, chunksize=8))
    print("design | noise | input | method: warned % | repaired % | X error mm median / p90")
    for d, n, s in cells:
        got = [r[3] for r in rows if r[:3] == (d, n, s)]
        for m in METHODS:
            v = [g[m] for g in got if g[m] is not None]
            if not v:
                continue
            warned, repaired, err = (np.array(x, float) for x in zip(*v, strict=True))
            print(
                f"{d:9s} | {n:11s} | {'scaled' if s else 'metric'} | {m:7s}: "
                f"{100 * warned.mean():5.1f} | {100 * repaired.mean():5.1f} | "
                f"{np.median(err):.3g} / {np.percentile(err, 90):.3g}"
                + (f" ({len(got) - len(v)} failed)" if len(v) < len(got) else "")
            )
    print(f"\n{args.captures} captures per cell, {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
