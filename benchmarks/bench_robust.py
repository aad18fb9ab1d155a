"""Robust hand-eye on simulated outlier captures, and unknown-scale captures, against the truth.

Outlier track: 19 random views over the board, Student-t noise (3 dof; camera 0.05 deg / 0.5 mm,
robot 0.01 deg / 0.1 mm per axis) on the good views, and a fraction 0-50 % of views corrupted
by one kind (:mod:`handeye.simulation.outliers`: a random robot pose, a planar-ambiguity flip of
the board pose, gross Gaussian errors of 5 deg / 50 mm). Every closed form runs with
``robust="none"`` and ``robust="ransac"`` (and ``"lmeds"`` for Park), next to OpenCV's
``cv2.calibrateHandEye`` / ``cv2.calibrateRobotWorldHandEye`` of the same method on the same
input, and the same method on the captured views with the outliers removed ("clean"). The
second IPPE solution of each view is passed to the robust runs, as the pipeline does.
Unknown-scale track: the same captures without outliers, camera translations divided by a
random factor in [0.2, 5]; ``scale="estimate"`` against the known-scale error on the same
capture. Figures: median and 90th percentile of X's translation error (mm) and rotation error
(deg) against the truth per cell. Run:

    .venv/bin/python benchmarks/bench_robust.py --captures 200 --json robust.json

(``--captures`` per cell; ``--workers`` processes; ``--track scale`` or ``--track outliers`` runs
one track only.)
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

import handeye  # noqa: E402
from handeye.geometry.se3 import invert, pose_distance  # noqa: E402
from handeye.simulation import (  # noqa: E402
    NoiseModel,
    corrupt_views,
    random_camera_poses,
    simulate_capture,
    student_t_perturb,
)
from handeye.solvers import AXXB_METHODS, CLOSED_FORMS, SOLVERS  # noqa: E402

N_VIEWS = 19
FRACTIONS = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5)
KINDS = ("random", "flip", "gross")


def _capture(seed: int):
    rng = np.random.default_rng(seed)
    zero = NoiseModel(0.0, 0.0, 0.0, 0.0)
    cap = simulate_capture(random_camera_poses(N_VIEWS, rng), rng, noise=zero)
    F = student_t_perturb(cap.T_base_flange, rng, 0.01, 0.1)
    C = student_t_perturb(cap.T_cam_target, rng, 0.05, 0.5)
    return cap, F, C, rng


def _opencv(method: str, F, C):
    code = SOLVERS[method].opencv_constant
    if method in AXXB_METHODS:
        R, t = cv2.calibrateHandEye(
            F[:, :3, :3], F[:, :3, 3], C[:, :3, :3], C[:, :3, 3], method=code
        )
        X = np.eye(4)
        X[:3, :3], X[:3, 3] = R, t.ravel()
        return X
    Fi = invert(F)
    out = cv2.calibrateRobotWorldHandEye(
        list(C[:, :3, :3]),
        [t.reshape(3, 1) for t in C[:, :3, 3]],
        list(Fi[:, :3, :3]),
        [t.reshape(3, 1) for t in Fi[:, :3, 3]],
        method=code,
    )
    V = np.eye(4)
    V[:3, :3], V[:3, 3] = out[2], out[3].ravel()
    return invert(V)  # V = gripper2cam = T_cam_flange


def _err(X, X_true):
    r, d = pose_distance(X, X_true)
    return float(np.degrees(r)), float(1e3 * d)


def _safe(fn):
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return fn()
    except (handeye.HandEyeError, cv2.error, np.linalg.LinAlgError):
        return None


def outlier_cell(args):
    """Errors of every method for one capture of one (fraction, kind) cell."""
    seed, frac, kind = args
    cap, F, C, rng = _capture(seed)
    n_bad = int(round(frac * N_VIEWS))
    bad = np.sort(rng.choice(N_VIEWS, n_bad, replace=False)).astype(np.int64)
    Fc, Cc, alt = corrupt_views(F, C, bad, kind, rng)
    good = np.setdiff1d(np.arange(N_VIEWS), bad)
    out = {}
    for m in CLOSED_FORMS:
        row = {}
        for label, fn in (
            ("none", lambda m=m: handeye.calibrate(Fc, Cc, method=m).X),
            (
                "ransac",
                lambda m=m: (
                    handeye.calibrate(
                        Fc, Cc, method=m, robust="ransac", seed=seed, T_cam_target_alt=alt
                    ).X
                ),
            ),
            ("opencv", lambda m=m: _opencv(m, Fc, Cc)),
            ("clean", lambda m=m: handeye.calibrate(F[good], C[good], method=m).X),
        ):
            X = _safe(fn)
            row[label] = None if X is None else _err(X, cap.X_true)
        if m == "park":
            X = _safe(
                lambda: (
                    handeye.calibrate(
                        Fc, Cc, method="park", robust="lmeds", seed=seed, T_cam_target_alt=alt
                    ).X
                )
            )
            row["lmeds"] = None if X is None else _err(X, cap.X_true)
        out[m] = row
    return frac, kind, out


def scale_cell(seed):
    """Known-scale and estimated-scale errors on one capture with scaled camera translations."""
    cap, F, C, rng = _capture(seed)
    s_true = float(np.exp(rng.uniform(np.log(0.2), np.log(5.0))))
    Cs = C.copy()
    Cs[:, :3, 3] /= s_true
    out = {}
    for m in ("tsai", "park", "horaud", "andreff"):
        known = _safe(lambda m=m: handeye.calibrate(F, C, method=m).X)
        res = _safe(lambda m=m: handeye.calibrate(F, Cs, method=m, scale="estimate"))
        unscaled = _safe(lambda m=m: handeye.calibrate(F, Cs, method=m).X)
        ocv = _safe(lambda m=m: _opencv(m, F, Cs))
        out[m] = {
            "known": None if known is None else _err(known, cap.X_true),
            "estimate": None if res is None else _err(res.X, cap.X_true),
            "scale_err_pct": None if res is None else 100.0 * abs(res.scale / s_true - 1.0),
            "unscaled_input": None if unscaled is None else _err(unscaled, cap.X_true),
            "opencv_unscaled_input": None if ocv is None else _err(ocv, cap.X_true),
        }
    return out


def _stats(values):
    v = np.array([x for x in values if x is not None], dtype=float)
    if v.size == 0:
        return None
    return {
        "median": float(np.median(v)),
        "p90": float(np.percentile(v, 90)),
        "n": int(v.size),
        "failed": len(values) - int(v.size),
    }


def summarise(cells, scale_rows):
    table = {}
    for frac, kind, out in cells:
        key = f"{kind}:{int(round(100 * frac))}"
        for m, row in out.items():
            for label, e in row.items():
                d = (
                    table.setdefault(key, {})
                    .setdefault(m, {})
                    .setdefault(label, {"t": [], "r": []})
                )
                d["t"].append(None if e is None else e[1])
                d["r"].append(None if e is None else e[0])
    summary = {
        key: {
            m: {
                lab: {"trans_mm": _stats(d["t"]), "rot_deg": _stats(d["r"])}
                for lab, d in row.items()
            }
            for m, row in ms.items()
        }
        for key, ms in table.items()
    }
    scale = {}
    for m in ("tsai", "park", "horaud", "andreff"):
        scale[m] = {
            lab: _stats([None if r[m][lab] is None else r[m][lab][1] for r in scale_rows])
            for lab in ("known", "estimate", "unscaled_input", "opencv_unscaled_input")
        }
        scale[m]["scale_err_pct"] = _stats([r[m]["scale_err_pct"] for r in scale_rows])
        ratios = [
            r[m]["estimate"][1] / r[m]["known"][1]
            for r in scale_rows
            if r[m]["estimate"] is not None and r[m]["known"] is not None
        ]
        scale[m]["median_ratio_estimate_over_known"] = float(np.median(ratios)) if ratios else None
    return summary, scale


def print_tables(summary, scale):
    labels = ("opencv", "none", "ransac", "clean")
    for key in sorted(summary, key=lambda k: (k.split(":")[0], int(k.split(":")[1]))):
        print(f"\n{key} %  (translation error of X, mm: median / p90)")
        for m, row in summary[key].items():
            cells = []
            for lab in labels + (("lmeds",) if "lmeds" in row else ()):
                st = row[lab]["trans_mm"]
                cells.append(f"{lab} {st['median']:.3g}/{st['p90']:.3g}" if st else f"{lab} -")
            print(f"  {m:10s} " + " | ".join(cells))
    print("\nunknown scale (translation error of X, mm, median / p90; scale error %)")
    for m, row in scale.items():
        parts = [
            f"{lab} {row[lab]['median']:.3g}/{row[lab]['p90']:.3g}"
            for lab in ("known", "estimate", "unscaled_input", "opencv_unscaled_input")
            if row[lab]
        ]
        se = row["scale_err_pct"]
        if se is None:  # the scale track did not run
            continue
        print(
            f"  {m:8s} "
            + " | ".join(parts)
            + f" | scale err {se['median']:.3g}/{se['p90']:.3g} %"
            + f" | ratio {row['median_ratio_estimate_over_known']:.3g}"
        )


def ratio_table(summary) -> list[str]:
    """The targets' ratios of median translation errors per method: ransac / none at 0 %, the
    worst ransac / clean over the 10-40 % cells (with its cell), and the worst at 50 %."""
    out = [
        "| method | 0 %: ransac / none (target <= 1.02) | worst ransac / clean at 10-40 % "
        "(target <= 1.2), cell | 50 %: worst ransac / clean |",
        "|---|---:|---|---:|",
    ]

    def med(cell, m, lab):
        st = summary[cell][m][lab]["trans_mm"]
        return st["median"] if st else float("nan")

    for m in CLOSED_FORMS:
        r0 = med("random:0", m, "ransac") / med("random:0", m, "none")
        worst, where, w50 = 0.0, "", 0.0
        for cell in summary:
            kind, pct = cell.split(":")
            if pct == "0":
                continue
            r = med(cell, m, "ransac") / med(cell, m, "clean")
            if int(pct) <= 40 and r > worst:
                worst, where = r, f"{kind} {pct} %"
            if pct == "50":
                w50 = max(w50, r)
        out.append(f"| {m} | {r0:.3f} | {worst:.2f} ({where}) | {w50:.2f} |")
    return out


def markdown(summary, scale) -> str:
    """The tables of docs/robustness.md: the targets' ratios, then per kind, rows method x
    variant, columns fractions; cells "median / p90" of X's translation error (mm) and, below,
    rotation error (deg)."""
    out = ratio_table(summary) if summary else []
    for unit, key in (("mm", "trans_mm"), ("deg", "rot_deg")) if summary else ():
        for kind in KINDS:
            cols = [f"{kind}:{int(round(100 * f))}" for f in FRACTIONS]
            cols = [c if c in summary else "random:0" for c in cols]
            out.append(
                f"\n**{kind}**, X's {'translation' if unit == 'mm' else 'rotation'} "
                f"error ({unit}), median / p90\n"
            )
            out.append(
                "| method | " + " | ".join(f"{int(round(100 * f))} %" for f in FRACTIONS) + " |"
            )
            out.append("|---" * (len(FRACTIONS) + 1) + "|")
            for m in CLOSED_FORMS:
                for lab in ("opencv", "none", "ransac", "lmeds", "clean"):
                    if lab not in summary[cols[0]][m]:
                        continue
                    cells = []
                    for c in cols:
                        st = summary[c][m][lab][key]
                        cells.append(f"{st['median']:.3g} / {st['p90']:.3g}" if st else "failed")
                    out.append(f"| {m} {lab} | " + " | ".join(cells) + " |")
    if all(row["scale_err_pct"] is None for row in scale.values()):
        return "\n".join(out)  # the scale track did not run
    out.append("\n**unknown scale** (X's translation error, mm, median / p90)\n")
    out.append(
        "| method | known scale | scale='estimate' | scale error % | ratio (median) "
        "| scaled input, metric solver | OpenCV, scaled input |"
    )
    out.append("|---|---|---|---|---|---|---|")
    for m, row in scale.items():

        def f(st):
            return f"{st['median']:.3g} / {st['p90']:.3g}" if st else "failed"

        out.append(
            f"| {m} | {f(row['known'])} | {f(row['estimate'])} | {f(row['scale_err_pct'])} | "
            f"{row['median_ratio_estimate_over_known']:.3g} | {f(row['unscaled_input'])} | "
            f"{f(row['opencv_unscaled_input'])} |"
        )
    return "\n".join(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--captures", type=int, default=200, help="captures per cell")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", help="write the summary here")
    ap.add_argument("--markdown", help="only render the tables of a --json file")
    ap.add_argument(
        "--track", choices=("all", "outliers", "scale"), default="all", help="which track to run"
    )
    args = ap.parse_args(argv)
    if args.markdown:
        with open(args.markdown) as fh:
            d = json.load(fh)
        print(markdown(d["outliers"], d["scale"]))
        return
    jobs = [(s, 0.0, "random") for s in range(args.captures)]
    jobs += [(s, f, k) for f in FRACTIONS[1:] for k in KINDS for s in range(args.captures)]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as ex:
        cells = list(ex.map(outlier_cell, jobs, chunksize=8)) if args.track != "scale" else []
        scale_rows = (
            list(ex.map(scale_cell, range(args.captures), chunksize=8))
            if args.track != "outliers"
            else []
        )
    summary, scale = summarise(cells, scale_rows)
    print_tables(summary, scale)
    meta = {
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "machine": f"{platform.machine()} {os.cpu_count()} cpu, {platform.python_version()}",
        "versions": {
            "numpy": np.__version__,
            "opencv": cv2.__version__,
            "handeye": handeye.__version__,
        },
        "captures_per_cell": args.captures,
        "seconds": time.perf_counter() - t0,
    }
    print(f"\n{meta}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"meta": meta, "outliers": summary, "scale": scale}, fh, indent=1)


if __name__ == "__main__":
    main()
