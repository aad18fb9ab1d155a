"""False-alarm and detection rates of the suspect-view flags, in simulation against the truth.

Clean captures (no outlier) under several noise regimes and view counts: the fraction of views
:func:`handeye.pipeline.flag_inconsistent_views` flags (target: at most 1 %). Then one view per
capture is moved so that its deviation of the constant transform lies 5 robust standard
deviations (1.4826 MAD) above the median of the clean capture's deviations, in translation or
in rotation: the fraction of those views flagged (target: at least 95 %). Pose-only tests (the
two constant-transform deviations); the pixel test is not simulated here. Run:

    .venv/bin/python benchmarks/bench_flags.py --captures 400
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

import handeye
from handeye.geometry.se3 import make_transform
from handeye.geometry.so3 import matrix_from_rotvec
from handeye.pipeline import ViewResidual, flag_inconsistent_views
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture, student_t_perturb

REGIMES = {
    "gauss default": NoiseModel(),
    "gauss camera-heavy": NoiseModel(cam_rot_deg=0.2, cam_trans_mm=2.0),
    "gauss robot-heavy": NoiseModel(robot_rot_deg=0.05, robot_trans_mm=0.5),
}


def views_of(F, C, method="park"):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = handeye.calibrate(F, C, method=method)
    return [
        ViewResidual(f"v{i}", None, float(a), float(d))
        for i, (a, d) in enumerate(zip(r.rot_err_deg, r.trans_err_mm, strict=True))
    ]


def capture(seed, n, regime):
    rng = np.random.default_rng(seed)
    if regime == "student-t":
        cap = simulate_capture(random_camera_poses(n, rng), rng, noise=NoiseModel(0, 0, 0, 0))
        F = student_t_perturb(cap.T_base_flange, rng, 0.01, 0.1, dof=5.0)
        C = student_t_perturb(cap.T_cam_target, rng, 0.05, 0.5, dof=5.0)
        return F, C, rng
    cap = simulate_capture(random_camera_poses(n, rng), rng, noise=REGIMES[regime])
    return cap.T_base_flange, cap.T_cam_target, rng


def planted(F, C, rng, which):
    """One view moved to 5 robust SD above the median deviation; returns its index and views."""
    views = views_of(F, C)
    key = "spread_trans_mm" if which == "trans" else "spread_rot_deg"
    vals = np.array([getattr(v, key) for v in views])
    med = np.median(vals)
    target = med + 5.0 * 1.4826 * np.median(np.abs(vals - med))
    i = int(rng.integers(len(F)))
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    F2 = F.copy()
    # Iterate the shift so that the recalibrated deviation reaches the target.
    mag = target
    for _ in range(6):
        if which == "trans":
            step = make_transform(np.eye(3), 1e-3 * mag * u)
            F2[i] = step @ F[i]
        else:
            F2[i] = F[i] @ make_transform(matrix_from_rotvec(np.radians(mag) * u), np.zeros(3))
        got = getattr(views_of(F2, C)[i], key)
        mag *= target / max(got, 1e-12)
    return i, views_of(F2, C)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--captures", type=int, default=400)
    args = ap.parse_args(argv)
    for regime in list(REGIMES) + ["student-t"]:
        for n in (10, 15, 19, 40):
            flagged = total = 0
            det = {"trans": 0, "rot": 0}
            for s in range(args.captures):
                F, C, rng = capture(s, n, regime)
                out = flag_inconsistent_views(views_of(F, C), with_px=False)
                flagged += len(out)
                total += n
                for which in det:
                    i, v = planted(F, C, rng, which)
                    det[which] += f"v{i}" in flag_inconsistent_views(v, with_px=False)
            print(
                f"{regime:20s} N={n:3d}: false alarms {100 * flagged / total:.2f} % of views; "
                f"5-sigma view flagged: translation {100 * det['trans'] / args.captures:.1f} %, "
                f"rotation {100 * det['rot'] / args.captures:.1f} %  ({args.captures} captures)"
            )


if __name__ == "__main__":
    main()
