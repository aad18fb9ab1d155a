"""False-alarm and detection rates of the suspect-view flags, in simulation against the truth.

Clean captures (no outlier) under several noise regimes and view counts: the fraction of views
:func:`handeye.calibration.view_noise.flag_deviations` flags under Park's X, and the fraction of
captures with any view flagged (the family-wise rate; target: at most ``SUSPECT_ALPHA``, 1 %).
Then one view per capture is moved so that its deviation of the constant transform lies 5 robust
standard deviations (1.4826 MAD) above the median of the clean capture's deviations, in translation
or in rotation: the fraction of those views flagged (target: at least 95 %). ``--definition true``
plants instead a shift of 5 of the view's own true standard deviations (the simulated noise model's
covariance of its deviation, in a random direction of the translation or rotation part): the
reading of "5 standard deviations" that a per-view noise model implies, for which an oracle
chi-square test with known covariances flags 92.6 % (alpha 0.5 %) or 95.1 % (1 %). Generators: pose
noise (Gaussian in three regimes, Student-t) with the pose-only camera model, and PnP from 0.2 px
corners (an independent generator whose board-pose errors are PnP's, anisotropic and
view-dependent) with and without the PnP covariance shapes. Run:

    .venv/bin/python benchmarks/bench_flags.py --captures 400
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

import handeye
from handeye.calibration.view_noise import flag_deviations, noise_bases, robot_adjoints
from handeye.geometry.se3 import exp_se3, make_transform
from handeye.geometry.so3 import matrix_from_rotvec
from handeye.setup import Setup
from handeye.simulation import (
    FlangeNoise,
    NoiseModel,
    PnPNoise,
    random_camera_poses,
    simulate_capture,
    student_t_perturb,
)
from handeye.simulation.points import simulate_point_capture

REGIMES = {
    "gauss default": NoiseModel(),
    "gauss camera-heavy": NoiseModel(cam_rot_deg=0.2, cam_trans_mm=2.0),
    "gauss robot-heavy": NoiseModel(robot_rot_deg=0.05, robot_trans_mm=0.5),
}
OTHER = ("student-t", "pnp 0.2 px, PnP shapes", "pnp 0.2 px, no shapes")


def flags_of(F, C, shapes=None):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = handeye.calibrate(F, C, method="park")
    return flag_deviations(F, r.X, C, Setup.EYE_IN_HAND, shapes)


def capture(seed, n, regime):
    """(F, C, PnP shapes or None, rng, true X) of one clean capture."""
    rng = np.random.default_rng(seed)
    if regime == "student-t":
        cap = simulate_capture(random_camera_poses(n, rng), rng, noise=NoiseModel(0, 0, 0, 0))
        F = student_t_perturb(cap.T_base_flange, rng, 0.01, 0.1, dof=5.0)
        C = student_t_perturb(cap.T_cam_target, rng, 0.05, 0.5, dof=5.0)
        return F, C, None, rng, cap.X_true
    if regime.startswith("pnp"):
        noise = PnPNoise(0.2, robot=FlangeNoise(0.01, 0.1))
        pc = simulate_point_capture(random_camera_poses(n, rng), rng, "eye_in_hand", noise)
        c = pc.capture
        shapes = None
        if "no shapes" not in regime:
            shapes = pc.pose_covariances()
        return c.T_base_flange, c.T_cam_target, shapes, rng, c.X_true
    cap = simulate_capture(random_camera_poses(n, rng), rng, noise=REGIMES[regime])
    return cap.T_base_flange, cap.T_cam_target, None, rng, cap.X_true


def true_covariances(F, X, C, regime, shapes):
    """The simulated noise model's covariance (N, 6, 6) of each view's deviation twist."""
    A = robot_adjoints(F, X, C, Setup.EYE_IN_HAND)
    if regime.startswith("pnp"):
        names, bases = noise_bases(A, C, shapes)
        sig = [np.radians(0.01), 1e-4, 0.2]
    else:
        m = REGIMES[regime]
        names, bases = noise_bases(A, C, None)
        ct = 1e-3 * m.cam_trans_mm
        sig = [
            np.radians(m.robot_rot_deg),
            1e-3 * m.robot_trans_mm,
            np.radians(m.cam_rot_deg),
            ct,
            ct,
        ]
        sig += [0.0, 0.0, 0.0]  # the generator's camera noise does not grow with distance
    return np.einsum("k,knij->nij", np.square(sig), bases)


def planted_true(F, C, shapes, rng, which, regime, X):
    """One view's robot pose moved so that its deviation shifts by 5 of its own true standard
    deviations (random direction of one part); its index and the flags."""
    i = int(rng.integers(len(F)))
    S = true_covariances(F, X, C, regime, shapes)[i]
    part = slice(3, 6) if which == "trans" else slice(0, 3)
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    u *= 5.0 / np.sqrt(u @ np.linalg.solve(S[part, part], u))
    shift = np.zeros(6)
    shift[part] = u
    A = robot_adjoints(F, X, C, Setup.EYE_IN_HAND)[i]
    F2 = F.copy()
    F2[i] = F[i] @ exp_se3(np.linalg.solve(A, shift))
    return i, flags_of(F2, C, shapes)


def planted(F, C, shapes, rng, which):
    """One view moved to 5 robust SD above the median deviation; its index and the flags."""
    vals = flags_of(F, C, shapes)
    vals = vals.trans_dev_mm if which == "trans" else vals.rot_dev_deg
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
            F2[i] = make_transform(np.eye(3), 1e-3 * mag * u) @ F[i]
        else:
            F2[i] = F[i] @ make_transform(matrix_from_rotvec(np.radians(mag) * u), np.zeros(3))
        f = flags_of(F2, C, shapes)
        got = f.trans_dev_mm[i] if which == "trans" else f.rot_dev_deg[i]
        mag *= target / max(got, 1e-12)
    return i, flags_of(F2, C, shapes)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--captures", type=int, default=400)
    ap.add_argument("--views", type=int, nargs="+", default=[10, 15, 19, 40])
    ap.add_argument("--regimes", nargs="+", default=list(REGIMES) + list(OTHER))
    ap.add_argument("--definition", choices=("mad", "true"), default="mad")
    ap.add_argument(
        "--detection-captures",
        type=int,
        default=None,
        help="plant a view in the first this many captures only (default: all); the "
        "false-alarm rate needs many more captures than the detection rate",
    )
    args = ap.parse_args(argv)
    print(
        "| regime | N | views flagged | clean captures with any view flagged (family-wise, "
        "target <= SUSPECT_ALPHA) | 5-SD view flagged, translation / rotation (target >= 95 %) |"
    )
    print("|---|---:|---:|---:|---|")
    # At most every capture: the rates below divide by the captures that had a view planted.
    n_det = args.captures if args.detection_captures is None else args.detection_captures
    n_det = min(n_det, args.captures)
    for regime in args.regimes:
        for n in args.views:
            flagged = total = captures_hit = 0
            det = {"trans": 0, "rot": 0}
            for s in range(args.captures):
                F, C, shapes, rng, X = capture(s, n, regime)
                clean = len(flags_of(F, C, shapes).reasons())
                flagged, captures_hit = flagged + clean, captures_hit + (clean > 0)
                total += n
                for which in det if s < n_det else ():
                    if args.definition == "true" and regime != "student-t":
                        i, f = planted_true(F, C, shapes, rng, which, regime, X)
                    else:
                        i, f = planted(F, C, shapes, rng, which)
                    det[which] += i in f.reasons()
            print(
                f"| {regime} | {n} | {100 * flagged / total:.2f} % | "
                f"{100 * captures_hit / args.captures:.1f} % ({captures_hit} / {args.captures}) | "
                f"{100 * det['trans'] / n_det:.1f} % / {100 * det['rot'] / n_det:.1f} % "
                f"({n_det} captures) |",
                flush=True,
            )


if __name__ == "__main__":
    main()
