"""What a free scale costs X's translation: the Cramér-Rao bound against scale='estimate'.

Camera translations known only up to a common factor (structure from motion) leave one more
unknown, the factor s, in the closing equations ``F_i X C_i(s) = Y`` (eye-in-hand,
``C_i(s)`` = the camera pose with its translation times s). This study computes, per simulated
capture, the Fisher information of ``[omega_X, dt_X, omega_Y, dt_Y]`` and of the same plus s
under the capture's own noise model, and compares the bound on X's translation with the errors
of the closed forms (``calibrate(...)`` on metric input, ``calibrate(..., scale="estimate")`` on
the scaled input) and of a maximum-likelihood refinement of the same unknowns.

Noise model and information. Each measured pose is the true one times a right perturbation,
``F~_i = F_i exp(xi_i)``, ``C~_i = C_i exp(eta_i)``, zero-mean with covariances ``S_F``,
``S_C,i`` (twists [omega, v], radians and metres). The view's closing residual
``r_i = [rotvec, t](inv(Y) F~_i X C~_i(s))`` vanishes at the truth without noise; linearised,
``r_i ~ J_theta dtheta + J_xi xi_i + J_eta eta_i``, so with Gaussian noise r_i has covariance
``W_i^-1 = J_xi S_F J_xi^T + J_eta S_C,i J_eta^T`` and the information of theta is
``sum_i J_theta^T W_i J_theta`` (the true flange poses, nuisance parameters, eliminated exactly
in this linear-Gaussian model). Its inverse's dt_X block is the bound on X's translation
covariance. The Jacobians are forward differences (step 1e-7).

Regimes (generator, noise):
- ``pose``: :func:`handeye.simulation.random_camera_poses` (19 views at 0.3-0.5 m, as
  ``bench_robust.py``), Gaussian right perturbations of both poses, per axis: the default
  (camera 0.05 deg / 0.5 mm, robot 0.01 deg / 0.1 mm), camera-heavy (0.2 deg / 2 mm camera),
  robot-heavy (robot 0.05 deg / 0.5 mm); and ``student-t``: the default's standard deviations
  drawn from Student-t with 3 degrees of freedom, ``bench_robust.py``'s noise. For t noise of
  3 dof the Fisher information of each component is 2x that of a Gaussian of the same variance,
  the same factor for every component, so the bound's ratio unknown / known scale is the
  Gaussian one; the table shows the Gaussian bound, which least squares can reach.
- ``pnp``: :func:`handeye.simulation.points.simulate_point_capture` (corners with 0.2 px or
  0.5 px Gaussian noise through the distorting default camera, PnP; flange noise 0.01 deg /
  0.1 mm), the camera translations divided by s after PnP. Each view's camera covariance is
  PnP's, ``sigma_px^2 (J^T J)^-1`` with J the corners' derivative with respect to eta (strongly
  anisotropic: depth is the weak direction).

The camera translations are divided by a random factor in [0.2, 5]; the bound does not depend
on it (the scaled noise is scaled back with the translations). Reported per regime (median,
90th percentile and root mean square of X's translation error, mm, over the captures; the bound
as the error an efficient estimator would make: per capture, draws of a Gaussian of the bound's
covariance, pooled): the ratio of medians unknown / known for the bound and for each estimator,
and each estimator's root mean square against the bound's. Run:

    .venv/bin/python benchmarks/bench_scale_bound.py --captures 200
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402

import numpy as np  # noqa: E402
from scipy.optimize import least_squares  # noqa: E402

import handeye  # noqa: E402
from handeye.geometry.se3 import invert, make_transform, pose_distance  # noqa: E402
from handeye.geometry.so3 import matrix_from_rotvec, project_to_so3, rotvec_from_matrix  # noqa: E402
from handeye.simulation import (  # noqa: E402
    FlangeNoise,
    NoiseModel,
    PnPNoise,
    random_camera_poses,
    simulate_capture,
    student_t_perturb,
)
from handeye.simulation.points import simulate_point_capture  # noqa: E402

N_VIEWS = 19
STEP = 1e-7
DRAWS = 400  # bound draws per capture
REGIMES = {
    "pose default": ("gauss", NoiseModel()),
    "pose camera-heavy": ("gauss", NoiseModel(0.2, 2.0, 0.01, 0.1)),
    "pose robot-heavy": ("gauss", NoiseModel(0.05, 0.5, 0.05, 0.5)),
    "student-t default": ("t", NoiseModel()),
    "pnp 0.2 px": ("pnp", PnPNoise(0.2, robot=FlangeNoise(0.01, 0.1))),
    "pnp 0.5 px": ("pnp", PnPNoise(0.5, robot=FlangeNoise(0.01, 0.1))),
}


def closing_residual(F, X, C, Y, s):
    """Per view (N, 6): rotation vector and translation of ``inv(Y) @ F @ X @ C(s)``."""
    Cs = C.copy()
    Cs[:, :3, 3] *= s
    G = invert(Y) @ F @ X @ Cs
    return np.concatenate([rotvec_from_matrix(G[:, :3, :3]), G[:, :3, 3]], axis=1)


def _update(T, d):
    """``[R exp(omega), t + v]``: the unknowns' parametrisation (d = [omega, v])."""
    return make_transform(T[:3, :3] @ matrix_from_rotvec(d[:3]), T[:3, 3] + d[3:])


def _right(T, d):
    """Per view ``T_i @ exp(d_i)`` to first order: the measurement noise's parametrisation."""
    R = T[:, :3, :3]
    return make_transform(
        R @ matrix_from_rotvec(d[:, :3]), T[:, :3, 3] + np.einsum("nij,nj->ni", R, d[:, 3:])
    )


def noise_jacobians(F, X, C, Y, s=1.0):
    """d r_i / d xi_i and d r_i / d eta_i, each (N, 6, 6)."""
    n = len(F)
    r0 = closing_residual(F, X, C, Y, s)
    Jf, Jc = np.empty((n, 6, 6)), np.empty((n, 6, 6))
    for k in range(6):
        d = np.zeros((n, 6))
        d[:, k] = STEP
        Jf[:, :, k] = (closing_residual(_right(F, d), X, C, Y, s) - r0) / STEP
        Jc[:, :, k] = (closing_residual(F, X, _right(C, d), Y, s) - r0) / STEP
    return Jf, Jc


def residual_weights(F, X, C, Y, cov_F, cov_C, s=1.0):
    """W_i (N, 6, 6): the inverse covariance of each view's closing residual."""
    Jf, Jc = noise_jacobians(F, X, C, Y, s)
    T = np.swapaxes
    return np.linalg.inv(Jf @ cov_F @ T(Jf, 1, 2) + Jc @ cov_C @ T(Jc, 1, 2))


def information(F, X, C, Y, cov_F, cov_C, free_scale):
    """Fisher information (12, 12) of [omega_X, dt_X, omega_Y, dt_Y], or (13, 13) with s."""
    r0 = closing_residual(F, X, C, Y, 1.0)
    cols = []
    for k in range(12):
        d = np.zeros(6)
        d[k % 6] = STEP
        Xp, Yp = (_update(X, d), Y) if k < 6 else (X, _update(Y, d))
        cols.append((closing_residual(F, Xp, C, Yp, 1.0) - r0) / STEP)
    if free_scale:
        cols.append((closing_residual(F, X, C, Y, 1.0 + STEP) - r0) / STEP)
    J = np.stack(cols, axis=2)
    W = residual_weights(F, X, C, Y, cov_F, cov_C)
    return np.einsum("nip,nij,njq->pq", J, W, J)


def translation_bound(F, X, C, Y, cov_F, cov_C, free_scale):
    """The Cramér-Rao bound (3, 3) on X's translation, m^2."""
    return np.linalg.inv(information(F, X, C, Y, cov_F, cov_C, free_scale))[3:6, 3:6]


def twist_cov(rot_deg, trans_mm):
    """Diagonal covariance (6, 6) of a twist with per-axis deviations (degrees, millimetres)."""
    return np.diag([np.radians(rot_deg) ** 2] * 3 + [(1e-3 * trans_mm) ** 2] * 3)


def pnp_covariance(noise: PnPNoise, C):
    """Per view (N, 6, 6): PnP's pose covariance, ``sigma_px^2 (J^T J)^-1``, J = d uv / d eta."""
    n = len(C)
    uv0, _ = noise.project(C)
    J = np.empty((n, uv0.shape[1] * 2, 6))
    for k in range(6):
        d = np.zeros((n, 6))
        d[:, k] = STEP
        J[:, :, k] = ((noise.project(_right(C, d))[0] - uv0) / STEP).reshape(n, -1)
    return noise.pixel_sigma_px**2 * np.linalg.inv(np.swapaxes(J, 1, 2) @ J)


def refine_ml(F, C, X0, s0, cov_F, cov_C, free_scale):
    """X (4, 4) and s maximising the likelihood of the closing residuals under the noise model.

    Weighted least squares of ``r_i`` (:func:`closing_residual`) over X, Y (and s), the weights
    W_i of :func:`residual_weights` evaluated once at the start (from the measurements).
    """
    Cs = C.copy()
    Cs[:, :3, 3] *= s0
    G = F @ X0 @ Cs
    Y0 = make_transform(project_to_so3(G[:, :3, :3].mean(0)), G[:, :3, 3].mean(0))
    L = np.swapaxes(np.linalg.cholesky(residual_weights(F, X0, Cs, Y0, cov_F, cov_C)), 1, 2)

    def fun(p):
        s = 1.0 + p[12] if free_scale else 1.0
        r = closing_residual(F, _update(X0, p[:6]), Cs, _update(Y0, p[6:12]), s)
        return np.einsum("nij,nj->ni", L, r).ravel()

    p = least_squares(fun, np.zeros(13 if free_scale else 12), method="lm").x
    return _update(X0, p[:6]), s0 * (1.0 + p[12] if free_scale else 1.0)


def _capture(regime, seed):
    """(F, C measured, F, C true, X, Y, cov_F, cov_C per view) of one capture."""
    kind, noise = REGIMES[regime]
    rng = np.random.default_rng(seed)
    views = random_camera_poses(N_VIEWS, rng)
    if kind == "pnp":
        cap = simulate_point_capture(views, rng, "eye_in_hand", noise).capture
        r = noise.robot
        cov_F = twist_cov(r.rot_deg, r.trans_mm)
        cov_C = pnp_covariance(noise, cap.T_cam_target_true)
        cov_C_meas = pnp_covariance(noise, cap.T_cam_target)
        F, C = cap.T_base_flange, cap.T_cam_target
    else:
        cap = simulate_capture(views, rng, noise=NoiseModel(0.0, 0.0, 0.0, 0.0))
        if kind == "gauss":
            F = noise.measure_robot(cap.T_base_flange, rng)
            C = noise.measure_camera(cap.T_cam_target, rng).T_cam_target
        else:
            F = student_t_perturb(
                cap.T_base_flange, rng, noise.robot_rot_deg, noise.robot_trans_mm
            )
            C = student_t_perturb(cap.T_cam_target, rng, noise.cam_rot_deg, noise.cam_trans_mm)
        cov_F = twist_cov(noise.robot_rot_deg, noise.robot_trans_mm)
        cov_C = cov_C_meas = twist_cov(noise.cam_rot_deg, noise.cam_trans_mm)
    truth = (cap.T_base_flange_true, cap.T_cam_target_true, cap.X_true, cap.Y_true)
    return F, C, truth, cov_F, cov_C, cov_C_meas, rng


def capture_row(args):
    """X's translation errors (mm) of the estimators and draws from the bounds, one capture."""
    regime, seed, method = args
    F, C, (Ft, Ct, X, Y), cov_F, cov_C, cov_C_meas, rng = _capture(regime, seed)
    s_true = float(np.exp(rng.uniform(np.log(0.2), np.log(5.0))))
    Cs = C.copy()
    Cs[:, :3, 3] /= s_true
    bounds = [translation_bound(Ft, X, Ct, Y, cov_F, cov_C, free) for free in (False, True)]
    z = rng.normal(size=(2, DRAWS, 3))
    draws = [
        1e3 * np.linalg.norm(z[k] @ np.linalg.cholesky(P).T, axis=1) for k, P in enumerate(bounds)
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        Xk = handeye.calibrate(F, C, method=method).X
        res = handeye.calibrate(F, Cs, method=method, scale="estimate")
        Xk_ml, _ = refine_ml(F, C, Xk, 1.0, cov_F, cov_C_meas, False)
        Xu_ml, su_ml = refine_ml(F, Cs, res.X, res.scale, cov_F, cov_C_meas, True)

    def err(A):
        return 1e3 * float(pose_distance(A, X)[1])

    return {
        "known": err(Xk),
        "estimate": err(res.X),
        "known ml": err(Xk_ml),
        "estimate ml": err(Xu_ml),
        "scale %": 100.0 * abs(res.scale / s_true - 1.0),
        "scale ml %": 100.0 * abs(su_ml / s_true - 1.0),
        "bound rms": [1e3 * float(np.sqrt(np.trace(P))) for P in bounds],
        "draws": draws,
    }


def summarise(rows):
    """Per column: median, p90, rms (mm); the bound from the pooled draws."""
    out = {}
    for key in ("known", "estimate", "known ml", "estimate ml", "scale %", "scale ml %"):
        v = np.array([r[key] for r in rows])
        out[key] = (np.median(v), np.percentile(v, 90), np.sqrt(np.mean(v**2)))
    for k, key in enumerate(("bound known", "bound estimate")):
        v = np.concatenate([r["draws"][k] for r in rows])
        rms = np.sqrt(np.mean([r["bound rms"][k] ** 2 for r in rows]))
        out[key] = (np.median(v), np.percentile(v, 90), rms)
    return out


def report(regime, s):
    """The regime's lines: errors and the ratios unknown / known scale."""
    lines = [f"\n{regime}  (X's translation error, mm: median / p90 / rms)"]
    for key in ("bound known", "known", "known ml", "bound estimate", "estimate", "estimate ml"):
        m, p, r = s[key]
        lines.append(f"  {key:15s} {m:8.3f} {p:8.3f} {r:8.3f}")
    for key in ("scale %", "scale ml %"):
        lines.append(f"  {key:15s} {s[key][0]:8.3f} {s[key][1]:8.3f}")
    bm = s["bound estimate"][0] / s["bound known"][0]
    br = s["bound estimate"][2] / s["bound known"][2]
    lines.append(f"  ratio unknown / known: bound median {bm:.2f}, rms {br:.2f}")
    for est in ("", " ml"):
        k, u = s["known" + est], s["estimate" + est]
        lines.append(f"    closed form{est:3s} median {u[0] / k[0]:.2f}, rms {u[2] / k[2]:.2f}")
    ml_over_cf = s["estimate ml"][0] / s["known"][0]
    lines.append(f"    estimate ml / known closed form: median {ml_over_cf:.2f}")
    eff = {
        k: s[k][2] / s["bound " + k.split()[0]][2]
        for k in ("known", "estimate", "known ml", "estimate ml")
    }
    lines.append("  rms / bound rms: " + ", ".join(f"{k} {v:.2f}" for k, v in eff.items()))
    return lines


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--captures", type=int, default=200, help="captures per regime")
    ap.add_argument("--method", default="park", help="closed form (tsai, park, horaud, andreff)")
    ap.add_argument("--regimes", nargs="*", default=list(REGIMES), choices=list(REGIMES))
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as ex:
        for regime in args.regimes:
            jobs = [(regime, seed, args.method) for seed in range(args.captures)]
            rows = list(ex.map(capture_row, jobs, chunksize=4))
            print("\n".join(report(regime, summarise(rows))), flush=True)
    print(
        f"\n{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {platform.machine()} "
        f"{os.cpu_count()} cpu, numpy {np.__version__}, handeye {handeye.__version__}, "
        f"{args.captures} captures per regime, method {args.method}, "
        f"{time.perf_counter() - t0:.0f} s"
    )


if __name__ == "__main__":
    main()
