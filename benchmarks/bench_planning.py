"""Capture plans compared by the error of X against the truth: optimal design vs random views from
the same candidate pool vs the paper's star vs greedy selection by Tsai's bound; the predicted
standard deviations of the optimal plans against their Monte-Carlo scatter; next-best-view
against random additions.

    OPENBLAS_NUM_THREADS=1 PYTHONPATH=src python benchmarks/bench_planning.py [--regime flange]
        [--pools 10] [--per-pool 10] [--screen 20] [--views 8 12 19] [--nbv 100] [--out F.json]
    PYTHONPATH=src python benchmarks/bench_planning.py --tables F1.json F2.json

(one BLAS thread: the ML refiner's small dense solves are several times slower multi-threaded
on a shared machine; run the two regimes as two processes.)

Setup: eye-in-hand, UR5e, the planner's default ground truth (the simulator's camera mount X,
the board flat on the table 0.5 m in front of the base), the simulator's camera (1280 x 1024,
f = 1100 px, distortion) and 5 x 8 chessboard. Captures: corners projected with 0.2 px Gaussian
noise, pose by PnP (:func:`handeye.simulation.points.simulate_point_capture`); robot noise
either a flange twist (0.01 deg / 0.1 mm per axis) or joint-space (UR5e joint offsets 0.02 deg
per capture plus encoder noise 0.005 deg per view, through the forward kinematics).
Calibration: the pipeline's default chosen method, maximum likelihood with image points and
robot noise, scales estimated (:func:`handeye.refine.refine_ml`), started from Park's closed
form (``handeye.calibrate(..., method="park")``, the API's default).

Plans per cell (N views, one noise regime): ``--pools`` candidate pools (300 visible, clear,
reachable poses each, seeds 0, 1, ...), ``--per-pool`` captures per pool:

* optimal: :func:`handeye.planning.plan_optimal` (criterion A) on that pool, its design noise the
  regime's (for joint noise: the flange noise those joint errors cause, treated as independent
  per view);
* random: N poses drawn from the same pool, anew for each capture;
* star: the paper's {N/s} at r = 0.06 m, |Pc| = 0.38 m, reachable; every step screened with
  ``--screen`` captures, the best (lowest median translation error) then run with the full
  count (the pairing of closed forms does not apply: ML uses every view);
* tsai: greedy from the pool by Tsai's translation bound (eq. 5-6, ``NoiseModel()``), starting
  from the pool's pair with the largest relative rotation.

The Monte-Carlo scatter over the prediction is ``sqrt(mean((e_k / sigma_k)^2))`` over the
optimal plans' captures and the three axes (e the error twist of X, sigma the plan's predicted
standard deviation), for rotation and translation (``pred_ratio_*`` in the JSON); the table
prints its inverse, predicted / scatter: 1 when the prediction is exact.

Next-best view: per trial a pool, 6 random views from it captured (simulated), X and Y by Park on
them, :func:`handeye.planning.next_best_views` proposes 5; the 11-view capture with the
proposals against 6 + 5 random views of the same pool, both captured with the same random draws
for the shared 6 views; the figure is the fraction of trials where the proposals give the smaller
translation error of X.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings

import numpy as np

from handeye.calibration.uncertainty import x_error_twist
from handeye.geometry.se3 import invert
from handeye.geometry.so3 import rotation_angle
from handeye.planning import reachable_star_plan, tsai_bound, valid_steps
from handeye.planning.candidates import BoardModel
from handeye.planning.optimal import DesignNoise, plan_optimal
from handeye.simulation import NoiseModel
from handeye.simulation.measure import FlangeNoise, JointNoise, PnPNoise
from handeye.simulation.points import simulate_point_capture

SETUP = "eye_in_hand"
POOL = 300
JOINT = JointNoise("ur5e", encoder_deg=0.005, offset_deg=0.02)
REGIMES = {
    "flange": (
        "PnP 0.2 px + flange 0.01 deg / 0.1 mm",
        PnPNoise(0.2, robot=FlangeNoise(0.01, 0.1)),
    ),
    "joint": (
        "PnP 0.2 px + UR5e joints (offset 0.02 deg, encoder 0.005 deg)",
        PnPNoise(0.2, robot=JOINT),
    ),
}


def ground_truth():
    from handeye.planning import default_plan_ground_truth

    return default_plan_ground_truth(SETUP)


def calibrate_ml(pc):
    """X by the pipeline's default chosen method: ML from Park; None if degenerate."""
    import handeye
    from handeye.refine import refine_ml

    cap = pc.capture
    if cap.n_views < 3:
        return None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r0 = handeye.calibrate(cap.T_base_flange, cap.T_cam_target, SETUP, method="park")
            r = refine_ml(
                cap.T_base_flange, cap.T_cam_target, r0.X, r0.Y, SETUP,
                object_points=pc.object_points, uv=pc.uv, K=pc.K, dist=pc.dist,
            )  # fmt: skip
    except handeye.HandEyeError:
        return None
    return r.X


def error_of(T_target_cam, noise, seed):
    """Error twist of X (6,) for one simulated capture of a plan, or None."""
    X, Y = ground_truth()
    pc = simulate_point_capture(T_target_cam, np.random.default_rng(seed), SETUP, noise, X, Y)
    Xh = calibrate_ml(pc)
    return None if Xh is None else x_error_twist(X, Xh)


def design_noise(noise, q):
    if isinstance(noise.robot, JointNoise):
        j = float(np.hypot(noise.robot.encoder_deg, noise.robot.offset_deg))
        return DesignNoise.from_joint_noise("ur5e", q, j, noise.pixel_sigma_px)
    return DesignNoise(noise.pixel_sigma_px, noise.robot.rot_deg, noise.robot.trans_mm)


def tsai_greedy(T_pool, n):
    """Greedy selection from the pool by Tsai's translation bound."""
    R = T_pool[:, :3, :3]
    ang = rotation_angle(np.swapaxes(R, 1, 2)[:, None] @ R[None])
    i, j = np.unravel_index(np.argmax(ang), ang.shape)
    chosen = [int(i), int(j)]
    X, _ = ground_truth()
    nm = NoiseModel()
    while len(chosen) < n:
        best, best_v = -1, np.inf
        for c in range(len(T_pool)):
            if c in chosen:
                continue
            v = tsai_bound(T_pool[chosen + [c]], nm, X).trans_sigma_m
            if v < best_v:
                best, best_v = c, v
        chosen.append(best)
    return np.array(chosen)


def summary(errs):
    e = np.array([x for x in errs if x is not None])
    t = 1e3 * np.linalg.norm(e[:, 3:], axis=1)
    r = np.degrees(np.linalg.norm(e[:, :3], axis=1))
    return {
        "captures": int(len(e)),
        "failed": int(sum(x is None for x in errs)),
        "trans_median_mm": float(np.median(t)),
        "trans_p90_mm": float(np.quantile(t, 0.9)),
        "rot_median_deg": float(np.median(r)),
        "rot_p90_deg": float(np.quantile(r, 0.9)),
    }


def star_plan_for(n, step):
    X, Y = ground_truth()
    rp = reachable_star_plan("ur5e", n, 0.06, 0.38, X, Y, step=step, setup=SETUP)
    return rp.T_target_cam if rp.reachable else None


def run_cell(n, name, noise, args, log):
    out = {}
    errs = {"optimal": [], "random": [], "tsai": []}
    ratios = []
    for p in range(args.pools):
        plan = plan_optimal(n, criterion="A", rng=p, pool_size=POOL)
        dn = design_noise(noise, plan.pool.q)
        if dn != plan.noise:
            plan = plan_optimal(n, criterion="A", rng=p, pool_size=POOL, noise=dn)
        T_pool = plan.pool.T_target_cam
        sig = np.concatenate([np.radians(plan.sigma_rot_deg), 1e-3 * plan.sigma_trans_mm])
        T_tsai = T_pool[tsai_greedy(T_pool, n)]
        rng = np.random.default_rng(1000 + p)
        for c in range(args.per_pool):
            seed = 10_000 * n + 100 * p + c
            e = error_of(plan.T_target_cam, noise, seed)
            errs["optimal"].append(e)
            if e is not None:
                ratios.append(e / sig)
            errs["random"].append(
                error_of(T_pool[rng.choice(POOL, n, replace=False)], noise, seed)
            )
            errs["tsai"].append(error_of(T_tsai, noise, seed))
        log(f"  pool {p}: {len(errs['optimal'])} captures")
    for k, v in errs.items():
        out[k] = summary(v)
    r = np.array(ratios)
    out["pred_ratio_rot"] = float(np.sqrt(np.mean(r[:, :3] ** 2)))
    out["pred_ratio_trans"] = float(np.sqrt(np.mean(r[:, 3:] ** 2)))
    # Star: screen every step, then the best with the full count.
    screen = {}
    for s in valid_steps(n):
        T = star_plan_for(n, s)
        if T is None:
            continue
        e = [error_of(T, noise, 50_000 + 100 * n + c) for c in range(args.screen)]
        screen[s] = summary(e)["trans_median_mm"]
    best = min(screen, key=screen.get)
    total = args.pools * args.per_pool
    T = star_plan_for(n, best)
    out["star"] = summary([error_of(T, noise, 70_000 + 1000 * n + c) for c in range(total)])
    out["star"]["step"] = int(best)
    out["star"]["screen_trans_median_mm"] = {int(k): v for k, v in screen.items()}
    return out


def run_nbv(noise, trials, log):
    from handeye.planning.next_view import next_best_views

    X, Y = ground_truth()
    board = BoardModel.from_sim_board()
    wins_t = wins_r = done = 0
    for t in range(trials):
        pool_plan = plan_optimal(3, rng=5000 + t, pool_size=POOL, max_passes=0)
        T_pool = pool_plan.pool.T_target_cam
        rng = np.random.default_rng(9000 + t)
        start = rng.choice(POOL, 6, replace=False)
        pc6 = simulate_point_capture(T_pool[start], np.random.default_rng(t), SETUP, noise, X, Y)
        cap = pc6.capture
        if cap.n_views < 6:
            continue
        dn = design_noise(noise, pool_plan.pool.q)
        try:
            nv = next_best_views(
                cap.T_base_flange, cap.T_cam_target @ board.T_target_board, 5, rng=t,
                pool_size=POOL, noise=dn,
            )  # fmt: skip
        except Exception as exc:  # a degenerate start: counted as not done
            log(f"  nbv trial {t}: {exc}")
            continue
        # The camera poses the robot's flange poses really give (the guesses are estimates).
        T_nbv = invert(Y) @ nv.T_base_flange @ X
        others = np.setdiff1d(np.arange(POOL), start)
        T_rand = T_pool[rng.choice(others, 5, replace=False)]
        seed = 20_000 + t
        e_nbv = error_of(np.concatenate([T_pool[start], T_nbv]), noise, seed)
        e_rand = error_of(np.concatenate([T_pool[start], T_rand]), noise, seed)
        if e_nbv is None or e_rand is None:
            continue
        done += 1
        wins_t += np.linalg.norm(e_nbv[3:]) < np.linalg.norm(e_rand[3:])
        wins_r += np.linalg.norm(e_nbv[:3]) < np.linalg.norm(e_rand[:3])
        if (t + 1) % 10 == 0:
            log(f"  nbv {t + 1}/{trials}: translation wins {wins_t}/{done}")
    return {"trials": done, "win_trans": wins_t / done, "win_rot": wins_r / done}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--regime", choices=[*REGIMES, "both"], default="both")
    ap.add_argument("--tables", nargs="+", default=None, help="print the tables of JSON files")
    ap.add_argument("--pools", type=int, default=10)
    ap.add_argument("--per-pool", type=int, default=10)
    ap.add_argument("--screen", type=int, default=20)
    ap.add_argument("--views", type=int, nargs="+", default=[8, 12, 19])
    ap.add_argument("--nbv", type=int, default=100)
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    if args.tables:
        merged = {}
        for f in args.tables:
            with open(f) as fh:
                merged.update(json.load(fh))
        print_tables(merged)
        return 0
    t0 = time.time()

    def log(msg):
        print(f"[{time.time() - t0:7.0f} s] {msg}", file=sys.stderr, flush=True)

    results = {}
    regimes = list(REGIMES) if args.regime == "both" else [args.regime]
    for name, noise in (REGIMES[r] for r in regimes):
        for n in args.views:
            log(f"{name}, N = {n}")
            results[f"{name} | {n}"] = run_cell(n, name, noise, args, log)
            if args.out:
                with open(args.out, "w") as fh:
                    json.dump(results, fh, indent=1)
        if args.nbv:
            log(f"{name}: next-best view, {args.nbv} trials")
            results[f"{name} | nbv"] = run_nbv(noise, args.nbv, log)
            if args.out:
                with open(args.out, "w") as fh:
                    json.dump(results, fh, indent=1)
    print_tables(results)
    log("done")
    return 0


def print_tables(results):
    print(
        "| noise | N | plan | captures | trans median (mm) | trans p90 (mm) | rot median (deg) "
        "| rot p90 (deg) | median / random |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for key, cell in results.items():
        name, n = key.split(" | ")
        if n == "nbv":
            continue
        ref = cell["random"]["trans_median_mm"]
        for plan in ("optimal", "random", "star", "tsai"):
            s = cell[plan]
            label = f"star {{{n}/{s['step']}}}" if plan == "star" else plan
            print(
                f"| {name} | {n} | {label} | {s['captures']} | {s['trans_median_mm']:.3f} | "
                f"{s['trans_p90_mm']:.3f} | {s['rot_median_deg']:.4f} | {s['rot_p90_deg']:.4f} | "
                f"{s['trans_median_mm'] / ref:.2f} |"
            )
    print("\n| noise | N | predicted / MC scatter, rotation | translation |")
    print("|---|---|---|---|")
    for key, cell in results.items():
        name, n = key.split(" | ")
        if n != "nbv":
            # The JSON keeps scatter / predicted (pred_ratio_*); the table its inverse.
            rot, trans = 1.0 / cell["pred_ratio_rot"], 1.0 / cell["pred_ratio_trans"]
            print(f"| {name} | {n} | {rot:.2f} | {trans:.2f} |")
    print("\n| noise | trials | next-best view beats random, translation | rotation |")
    print("|---|---|---|---|")
    for key, cell in results.items():
        name, n = key.split(" | ")
        if n == "nbv":
            print(
                f"| {name} | {cell['trials']} | {cell['win_trans']:.0%} | {cell['win_rot']:.0%} |"
            )


if __name__ == "__main__":
    raise SystemExit(main())
