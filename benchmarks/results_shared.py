"""Every method on every shared data set, next to OpenCV's closed forms on the same detections.

Writes docs/results.md. Run from the repository root:

    .venv/bin/python benchmarks/results_shared.py

OpenCV's figures use ``cv2.calibrateHandEye`` (eye-to-hand by passing the inverted flange poses,
as OpenCV documents) on the pipeline's own ``T_cam_target`` (same detections, same intrinsics);
its held-out error re-runs OpenCV on each leave-one-view-out fold, with Y the mean of the
training views' estimates, and projects with the same intrinsics.

Two alternatives for the image sets are measured too (section "Alternatives measured"):
a chain bundle adjustment that also refines the intrinsics (X, Y, fx, fy, cx, cy, k1, k2, p1, p2,
k3 over every corner through the robot chain, then PnP again with the new intrinsics), and a
joint pose cost whose rotation/translation weight is estimated from its own residuals.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from handeye.calibration import calibrate, constant_transform_estimates
from handeye.calibration.evaluation import heldout_errors, spread_mm_deg
from handeye.geometry.averaging import mean_transform
from handeye.geometry.projection import project_pinhole
from handeye.geometry.se3 import exp_se3, invert
from handeye.geometry.so3 import rotvec_from_matrix
from handeye.io import load_dataset
from handeye.pipeline import run_pipeline
from handeye.refine import refine_xy
from handeye.setup import Setup
from handeye.vision.pnp import estimate_pose

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / ".." / "shared" / "datasets"
SETS = {
    "ric_10x10": "ric_10x10",
    "ric_charuco": "ric_charuco",
    "ethz_robot_arm": "ethz_robot_arm",
    "fishros i5": "fishros_aubo/base_aubo_i5_data.csv",
    "fishros i10": "fishros_aubo/base_hand_on_eye_test_data_aubo_i10_test_data.csv",
}


def opencv_fit(method: int, setup: str):
    import cv2

    def fit(F, C, train):
        H = F if setup == "eye_in_hand" else invert(F)
        R, t = cv2.calibrateHandEye(
            H[:, :3, :3], H[:, :3, 3], C[:, :3, :3], C[:, :3, 3], method=method
        )
        X = np.eye(4)
        X[:3, :3], X[:3, 3] = R, t.ravel()
        return X, mean_transform(constant_transform_estimates(F, C, X, setup))

    return fit


def chain_bundle_with_intrinsics(F, setup, X0, Y0, P_views, uv_views, K0, dist0):
    """Bundle adjustment of X, Y, fx, fy, cx, cy and five distortion terms over every corner.

    Residual: detected minus projected corners, the board pose predicted through the robot
    chain ``inv(H_i @ X) @ Y`` (no per-view pose). Returns (X, Y, K, dist).
    """
    H = Setup(setup).hand_poses(F)
    view = np.concatenate([np.full(len(q), i) for i, q in enumerate(uv_views)])
    P = np.concatenate(P_views)
    Q = np.concatenate(uv_views)
    d0 = np.r_[dist0, np.zeros(max(0, 5 - len(dist0)))][:5]

    def unpack(z):
        K = K0.copy()
        K[0, 0] *= np.exp(z[12])
        K[1, 1] *= np.exp(z[13])
        K[0, 2] += z[14]
        K[1, 2] += z[15]
        return X0 @ exp_se3(z[:6]), Y0 @ exp_se3(z[6:12]), K, d0 + z[16:21]

    def residuals(z):
        X, Y, K, d = unpack(z)
        Cv = (invert(H @ X) @ Y)[view]
        p_cam = np.einsum("pij,pj->pi", Cv[:, :3, :3], P) + Cv[:, :3, 3]
        return (Q - project_pinhole(p_cam, K, d)).ravel()

    sol = least_squares(residuals, np.zeros(21), method="trf", x_scale="jac", max_nfev=2000)
    return unpack(sol.x)


def joint_pose_fit(F, C, setup, X0, Y0, iterations=10):
    """Pose consistency with rotation and translation in one cost, weighted by variance components.

    Minimises ``sum |rotvec(E_i)|^2 / s_r^2 + |t(E_i)|^2 / s_t^2`` with ``E_i = inv(Y) H_i X C_i``,
    starting from ``lsq-pose``; ``s_r`` and ``s_t`` are re-estimated from the residuals
    (per-component RMS) after each solve, ``iterations`` times.
    """
    H = Setup(setup).hand_poses(F)
    r = refine_xy(F, C, X0, Y0, setup, "pose")
    X0, Y0 = r.X, r.Y

    def parts(z):
        E = invert(Y0 @ exp_se3(z[6:])) @ H @ (X0 @ exp_se3(z[:6])) @ C
        return rotvec_from_matrix(E[:, :3, :3]).ravel(), E[:, :3, 3].ravel()

    z = np.zeros(12)
    for _ in range(iterations):
        rot, tr = parts(z)
        s_r, s_t = np.sqrt(np.mean(rot**2)), np.sqrt(np.mean(tr**2))

        def weighted(z, s_r=s_r, s_t=s_t):
            rot, tr = parts(z)
            return np.concatenate([rot / s_r, tr / s_t])

        z = least_squares(weighted, z, method="lm").x
    return X0 @ exp_se3(z[:6]), Y0 @ exp_se3(z[6:])


def alternatives(r, cv_methods) -> list[str]:
    """Measured figures of the two alternatives on an image set, as report lines."""
    vs = r.viewset
    F, C, setup = r.T_base_flange, r.T_cam_target, r.setup
    P = [d.object_points for d in vs.detections]
    uv = list(vs.uv)
    n = len(F)
    start_name = r.chosen.refined_from or r.method
    start = r.methods[start_name]
    # (a) chain bundle with intrinsics: held-out px with each fold's own intrinsics.
    sq, npts = 0.0, 0
    for i in range(n):
        tr = np.flatnonzero(np.arange(n) != i)
        s = calibrate(F[tr], C[tr], setup, start_name)
        X, Y, K, d = chain_bundle_with_intrinsics(
            F[tr], setup, s.X, s.Y, [P[k] for k in tr], [uv[k] for k in tr], vs.K, vs.dist
        )
        Cp = invert(Setup(setup).hand_poses(F[i : i + 1]) @ X)[0] @ Y
        e = uv[i] - project_pinhole(P[i] @ Cp[:3, :3].T + Cp[:3, 3], K, d)
        sq, npts = sq + float(np.sum(e**2)), npts + len(e)
    reproj_px = next(m.heldout_px for k, m in r.methods.items() if k.startswith("lsq-reproj"))
    X, Y, K, d = chain_bundle_with_intrinsics(F, setup, start.X, start.Y, P, uv, vs.K, vs.dist)
    C2 = np.array([estimate_pose(det, K, d).T_cam_target for det in vs.detections])
    lp = refine_xy(F, C2, start.X, start.Y, setup, "pose")
    ours = spread_mm_deg(F, C2, lp.X, setup)
    cv = [spread_mm_deg(F, C2, opencv_fit(c, setup)(F, C2, None)[0], setup) for c in cv_methods]
    cv_old = [spread_mm_deg(F, C, opencv_fit(c, setup)(F, C, None)[0], setup) for c in cv_methods]
    lines = [
        f"- Chain bundle with intrinsics (fx {K[0, 0]:.1f}, fy {K[1, 1]:.1f}, cx {K[0, 2]:.1f}, "
        f"cy {K[1, 2]:.1f} on all views): held-out {np.sqrt(sq / npts):.3f} px with each "
        f"fold's own intrinsics, against {reproj_px:.3f} px for `lsq-reproj` with the fixed "
        f"intrinsics; PnP again with these intrinsics: `lsq-pose` spread {ours[0]:.2f} mm / "
        f"{ours[1]:.3f} deg, OpenCV's best {min(c[0] for c in cv):.2f} mm / "
        f"{min(c[1] for c in cv):.3f} deg on the same new poses (with the table's intrinsics: "
        f"{min(c[0] for c in cv_old):.2f} mm / {min(c[1] for c in cv_old):.3f} deg).",
    ]

    def fit_joint(Ft, Ct, train):
        s = calibrate(Ft, Ct, setup, start_name)
        return joint_pose_fit(Ft, Ct, setup, s.X, s.Y)

    Xj, _ = fit_joint(F, C, None)
    mm, deg = spread_mm_deg(F, C, Xj, setup)
    h = heldout_errors(F, C, setup, fit_joint, object_points=P, uv=uv, K=vs.K, dist=vs.dist)
    lines.append(
        f"- Joint pose cost, weight from variance components: spread {mm:.2f} mm / {deg:.3f} deg, "
        f"held-out {h.pooled_rmse_px:.3f} px, {h.trans_rms_mm:.2f} mm."
    )
    return lines


def fmt(v, nd):
    return "n/a" if v is None else f"{v:.{nd}f}"


def detection_section() -> list[str]:
    """Views kept and held-out px against a plain OpenCV pipeline (benchmarks/detection_shared)."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from detection_shared import rows

    return [
        "## Detection: views kept against a plain OpenCV pipeline",
        "",
        "Generated by `benchmarks/detection_shared.py` (its docstring states the plain "
        "pipeline: OpenCV's detector, `solvePnP` with the given intrinsics, `calibrateHandEye` "
        "Park, the same leave-one-view-out pixel error).",
        "",
        *rows(),
        "",
    ]


def main() -> int:
    cv_methods = _cv_methods()
    lines = _intro_lines()
    verdicts = []
    for label, rel in SETS.items():
        section, verdict = _set_section(label, rel, cv_methods)
        lines += section
        verdicts.append(f"- {label}: " + "; ".join(verdict) + ".")
        print(label, "done", file=sys.stderr)
    lines += ["## Verdict", "", *verdicts, ""]
    lines += _reading_lines()
    lines += detection_section()
    (ROOT / "docs" / "results.md").write_text("\n".join(lines), encoding="utf-8")
    print(ROOT / "docs" / "results.md")
    return 0


def _cv_methods() -> dict[str, int]:
    """OpenCV's closed forms by their row name."""
    import cv2

    return {
        "cv2 Tsai": cv2.CALIB_HAND_EYE_TSAI,
        "cv2 Park": cv2.CALIB_HAND_EYE_PARK,
        "cv2 Horaud": cv2.CALIB_HAND_EYE_HORAUD,
        "cv2 Andreff": cv2.CALIB_HAND_EYE_ANDREFF,
        "cv2 Daniilidis": cv2.CALIB_HAND_EYE_DANIILIDIS,
    }


def _intro_lines() -> list[str]:
    """The page's title and the explanation of its tables."""
    return [
        "# Results on the shared real data sets",
        "",
        "Generated by `.venv/bin/python benchmarks/results_shared.py` (which runs the same "
        "pipeline as `handeye calibrate DATASET --out DIR` with its defaults: intrinsics refined "
        "from the given ones by `cv2.calibrateCamera`, closed forms with all view pairs, "
        "refiners `lsq-pose` and `lsq-reproj`, the default chosen by the closing-spread score). "
        "Columns: closing-transform spread (RMS deviation of the per-view estimates of the "
        "constant transform, mm and deg), and leave-one-view-out error: reprojection RMSE of the "
        "held-out view's board points predicted through the robot chain (px, image sets only) "
        "and predicted-vs-measured board pose (mm, deg). **Bold**: the project's default (chosen "
        "method).",
        "",
        "OpenCV rows: `cv2.calibrateHandEye` on the same detections and the same `T_cam_target` "
        "(PnP with the intrinsics stated under each image set; every row of a table, ours and "
        "OpenCV's, uses those intrinsics for its poses and its held-out projection). OpenCV forms "
        "a motion from every pair of views i < j, oriented i -> j in input order; our "
        '`pairs="all"` uses the same pairs but orients each by a canonical order of the views '
        "(`handeye.solvers.motions`), so that the result does not depend on the order of the "
        "views, which is why our Park, Horaud and Tsai differ slightly from OpenCV's under noise. "
        "OpenCV's Tsai (since 4.10) also discards motions whose rotation is below 17.3 deg or "
        "above 116.4 deg; ours keeps every motion.",
        "",
        "The default is chosen by the closing-spread score `spread_mm / best_mm + spread_deg / "
        "best_deg` over the methods on all views, the same rule on every set (also for the "
        "refiners' start, re-chosen inside each held-out fold); the held-out figures take no "
        "part in the choice, so they are an out-of-sample check of it. Caveat of the held-out "
        "figures: intrinsics and board orientation are settled once on all views; only the "
        "hand-eye calibration is held out.",
        "",
    ]


def _set_section(label: str, rel: str, cv_methods: dict[str, int]) -> tuple[list[str], list[str]]:
    """One data set's section (the pipeline's run, the table against OpenCV, the
    alternatives on image sets) and its verdict against OpenCV's best closed form."""
    t0 = time.perf_counter()
    r = run_pipeline(load_dataset(DATA / rel))
    dt = time.perf_counter() - t0
    kw = _image_kwargs(r)
    lines = _run_lines(label, rel, r, dt)
    lines += [
        "",
        "| method | spread mm | spread deg | held-out px | held-out mm | held-out deg |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    rows = []
    for n, m in r.methods.items():
        h = m.heldout
        rows.append((n, m.spread_mm, m.spread_deg, m.heldout_px, h.trans_rms_mm, h.rot_rms_deg))
    cv_rows = _opencv_rows(r, cv_methods, kw)
    for row in rows + cv_rows:
        name = f"**{row[0]}**" if row[0] == r.method else row[0]
        lines.append(
            f"| {name} | {row[1]:.2f} | {row[2]:.3f} | {fmt(row[3], 3)} | "
            f"{row[4]:.2f} | {row[5]:.3f} |"
        )
    lines.append("")
    lines.append(f"Chosen: {r.reason}.")
    verdict = _verdict(next(x for x in rows if x[0] == r.method), cv_rows)
    lines += ["", "Default against OpenCV's best closed form: " + "; ".join(verdict) + ".", ""]
    if r.viewset is not None:
        lines += ["Alternatives measured (not in the table, not selectable by default):", ""]
        lines += alternatives(r, list(cv_methods.values())) + [""]
    return lines, verdict


def _image_kwargs(r) -> dict:
    """The image observations of an image set for the held-out projection (none for poses)."""
    if r.viewset is None:
        return {}
    vs = r.viewset
    return {
        "object_points": [d.object_points for d in vs.detections],
        "uv": vs.uv,
        "K": vs.K,
        "dist": vs.dist,
    }


def _run_lines(label: str, rel: str, r, dt: float) -> list[str]:
    """The section's heading, command, intrinsics and the pipeline's skipped views and notes."""
    lines = [f"## {label}", ""]
    lines.append(
        f"`handeye calibrate ../shared/datasets/{rel} --out out/{label.replace(' ', '_')}`"
        f" ({len(r.view_names)} views, {len(r.skipped)} skipped; {dt:.1f} s)"
    )
    lines.append("")
    if r.intrinsics is not None:
        K = r.intrinsics.K
        lines.append(
            f"Intrinsics {r.intrinsics.mode}: fx {K[0, 0]:.1f}, fy {K[1, 1]:.1f}, "
            f"cx {K[0, 2]:.1f}, cy {K[1, 2]:.1f}; RMSE {r.intrinsics.rmse_px:.3f} px."
        )
        lines.append("")
    for f, why in r.skipped:
        lines.append(f"Skipped {f}: {why}.")
    for f, why in r.suspects:
        lines.append(f"Flagged (kept) {f}: {why}.")
    for note in r.notes:
        lines.append(f"Note: {note}.")
    return lines


def _opencv_rows(r, cv_methods: dict[str, int], kw: dict) -> list[tuple]:
    """Per OpenCV closed form: (name, spread mm, spread deg, held-out px, mm, deg)."""
    cv_rows = []
    for n, code in cv_methods.items():
        fit = opencv_fit(code, r.setup)
        X, _ = fit(r.T_base_flange, r.T_cam_target, None)
        mm, deg = spread_mm_deg(r.T_base_flange, r.T_cam_target, X, r.setup)
        h = heldout_errors(r.T_base_flange, r.T_cam_target, r.setup, fit, **kw)
        cv_rows.append((n, mm, deg, h.pooled_rmse_px, h.trans_rms_mm, h.rot_rms_deg))
    return cv_rows


def _verdict(d: tuple, cv_rows: list[tuple]) -> list[str]:
    """The default's row ``d`` against OpenCV's best on each figure, one phrase per figure."""
    bm = min(cv_rows, key=lambda x: x[1])
    bd = min(cv_rows, key=lambda x: x[2])
    verdict = [
        f"spread mm {d[1]:.2f} vs OpenCV best {bm[1]:.2f} ({bm[0]}): "
        + ("beats" if d[1] < bm[1] else "does NOT beat"),
        f"spread deg {d[2]:.3f} vs {bd[2]:.3f} ({bd[0]}): "
        + ("beats or ties" if d[2] <= bd[2] + 5e-4 else "does NOT beat"),
    ]
    if d[3] is not None:
        bp = min(cv_rows, key=lambda x: x[3])
        verdict.append(
            f"held-out px {d[3]:.3f} vs {bp[3]:.3f} ({bp[0]}): "
            + ("beats" if d[3] < bp[3] else "does NOT beat")
        )
    bh = min(cv_rows, key=lambda x: x[4])
    verdict.append(
        f"held-out mm {d[4]:.2f} vs {bh[4]:.2f} ({bh[0]}): "
        + ("beats" if d[4] < bh[4] else "does NOT beat")
    )
    return verdict


def _reading_lines() -> list[str]:
    """The section that reads the verdict (the spread's trade-off, the two refiners)."""
    return [
        "### Reading the verdict",
        "",
        "The spread has two components and they trade against each other: a rotation of X that "
        "is a little worse for the rotation spread can lower the translation spread. `lsq-pose` "
        "takes them in order (rotation spread minimised first, then the translation spread "
        "exactly for that rotation), so its rotation spread is the minimum any method reaches "
        "(Horaud and Park reach it too: a tie, not a win) and its translation spread is the "
        "lowest among X with that rotation. A closed form that beats it on millimetres, as "
        "OpenCV's Daniilidis can, does so with a larger rotation spread; no X beats it on both. "
        "The joint pose cost above shows the other end of that trade (fewer mm, more deg).",
        "",
        "On the image sets the two refiners answer different questions. `lsq-reproj` is the "
        "maximum-likelihood X if the robot poses were exact: it predicts the held-out view's "
        "corners best by a wide margin, but it is the worst refiner on the PnP-based figures, "
        "because PnP depth is poorly observed and those figures trust it. `lsq-pose` makes the "
        "measured poses most consistent and still predicts held-out corners better than every "
        "OpenCV closed form. The default follows the spread rule; `--method` with the "
        "`lsq-reproj(...)` row gives the pixel-optimal X when image-space prediction is what "
        "matters. Refining the intrinsics through the chain as well does not help: each fold's "
        "own chain-fitted intrinsics predict the held-out corners worse than the fixed ones (the "
        "intrinsics absorb robot pose errors), see the alternatives above.",
        "",
    ]


if __name__ == "__main__":
    sys.exit(main())
