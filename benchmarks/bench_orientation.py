"""The robot's orientation tests for symmetric boards validated in simulation (no shared data).

:func:`handeye.vision.orientation.orientations_from_robot` picks each view's orientation of a
180-degree-symmetric board: the rotation-angle test first, then Shah's closed-form consistency
for the views the angles cannot decide. Data: PnP-simulated captures
(:class:`~handeye.simulation.PnPNoise`: Gaussian corner noise, pose by PnP, Gaussian flange
noise), each view's orientation flipped at random (as a detector does: it cannot tell), both
setups, noise regimes the model's defaults (0.2 px, 0.01 deg / 0.1 mm) times 0.5, 1, 2.5, 5.

Measured per regime and setup:

- ``random``: 15 random views (tilt <= 35 deg, any roll): views decided right, wrong, left out,
  and how many needed the closed form.
- ``forced``: the closed-form test alone on every view of those captures (every other view
  decided at the truth): right / undecided / wrong; the tie-break's accuracy when it is used.
- ``quarter``: captures the angle test cannot decide: a hub pose seen at three distances and
  half a turn about the board normal (six views), two views a quarter turn from it (their
  angles to the six match under both flips), and two random views; for the quarter-turn
  views: how many the angle test left undecided, and right / wrong / left out at the end.

``forced`` also gives the scores' spread: the 99th percentile of the true orientation's score
and the 1st percentile of the flipped one's, degrees, against the rule's 2 and 4 deg.

Run from the repository root:

    .venv/bin/python benchmarks/bench_orientation.py [--sets 200] [--setups eye_to_hand]
        [--factors 2.5 5]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from handeye.geometry.se3 import make_transform
from handeye.geometry.so3 import matrix_from_rotvec
from handeye.simulation import PnPNoise, random_camera_poses, simulate_capture
from handeye.vision.orientation import closing_scores, orientations_from_robot

#: The symmetry of the simulated board (origin at its centre): a half turn about its normal.
S = np.array([np.eye(4), make_transform(np.diag([-1.0, -1.0, 1.0]), np.zeros(3))])
FACTORS = (0.5, 1.0, 2.5, 5.0)


def turn(deg: float) -> np.ndarray:
    """A rotation about the board normal, as a transform of the target frame."""
    return make_transform(matrix_from_rotvec([0.0, 0.0, np.radians(deg)]), np.zeros(3))


def capture(T_target_cam, rng, setup, noise):
    """Measured poses with a random flip per view: (C, F, flips); None if a view is unseen."""
    cap = simulate_capture(T_target_cam, rng, setup, noise)
    if cap.n_views != len(T_target_cam):
        return None
    flips = rng.integers(0, 2, cap.n_views)
    C = np.array([c @ np.linalg.inv(S[f]) for c, f in zip(cap.T_cam_target, flips, strict=True)])
    return C, cap.T_base_flange, flips


def judge(res, flips, views) -> tuple[int, int, int]:
    """(right, wrong, left out) over ``views``: right when the choice undoes the flip
    relative to view 0's (the frame view 0 fixes)."""
    right = wrong = out = 0
    for j in views:
        if j not in res.choice:
            out += 1
        elif (res.choice[j] + flips[j]) % 2 == (res.choice[0] + flips[0]) % 2:
            right += 1
        else:
            wrong += 1
    return right, wrong, out


def random_sets(rng, setup, noise, sets):
    """Counts of the ``random`` and ``forced`` studies."""
    tot = np.zeros(4, int)  # right, wrong, out, by closed form
    forced = np.zeros(3, int)  # right, undecided, wrong
    scores = []
    done = 0
    while done < sets:
        got = capture(random_camera_poses(15, rng), rng, setup, noise)
        if got is None:
            continue
        C, F, flips = got
        res = orientations_from_robot(C, S, F, setup)
        tot[:3] += judge(res, flips, range(1, len(C)))
        tot[3] += sum(h == "closed form" for h in res.how.values())
        truth = np.array([c @ S[f] for c, f in zip(C, flips, strict=True)])
        for j in range(len(C)):
            others = [i for i in range(len(C)) if i != j]
            sc = closing_scores(truth[others], F[others], truth[j] @ S, F[j], setup)
            scores.append(sc)
            rank = np.argsort(sc)
            if sc[rank[0]] <= 2.0 and sc[rank[1]] > 4.0:
                forced[0 if rank[0] == 0 else 2] += 1
            else:
                forced[1] += 1
        done += 1
    sc = np.array(scores)
    return tot, forced, (np.percentile(sc[:, 0], 99), np.percentile(sc[:, 1], 1))


def quarter_sets(rng, setup, noise, sets):
    """Counts of the ``quarter`` study: (angle undecided, right, wrong, out) of its views."""
    tot = np.zeros(4, int)
    done = 0
    while done < sets:
        hub = random_camera_poses(1, rng, distance_m=(0.4, 0.45))[0]
        near = hub.copy()
        near[:3, 3] *= 0.8  # the same rotation, closer along the line of sight
        far = hub.copy()
        far[:3, 3] *= 1.2
        group = [T for h in (hub, near, far) for T in (h, turn(180) @ h)]
        quarter = [turn(90) @ hub, turn(-90) @ near]
        views = np.array(group + quarter + list(random_camera_poses(2, rng)))
        order = rng.permutation(len(views))
        got = capture(views[order], rng, setup, noise)
        if got is None:
            continue
        C, F, flips = got
        q = [int(np.flatnonzero(order == k)[0]) for k in (6, 7)]
        q = [j for j in q if j != 0]  # view 0 fixes the frame
        angle_only = orientations_from_robot(C, S, F, None)
        tot[0] += sum(j not in angle_only.choice for j in q)
        tot[1:] += judge(orientations_from_robot(C, S, F, setup), flips, q)
        done += 1
    return tot


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sets", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--setups", nargs="+", default=["eye_in_hand", "eye_to_hand"])
    parser.add_argument("--factors", nargs="+", type=float, default=list(FACTORS))
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    print(f"{args.sets} sets per row; seed {args.seed}")
    print(
        "setup        px   | random: right wrong out (closed form) | forced: right undec "
        "wrong p99-true p1-flip | quarter: angle-undecided right wrong out"
    )
    for setup in args.setups:
        for f in args.factors:
            noise = PnPNoise().scaled(f)
            r, forced, (p_true, p_flip) = random_sets(rng, setup, noise, args.sets)
            qt = quarter_sets(rng, setup, noise, args.sets)
            print(
                f"{setup:12s} {noise.pixel_sigma_px:4.2f} | {r[0]:5d} {r[1]:5d} {r[2]:4d} "
                f"({r[3]:3d}) | {forced[0]:5d} {forced[1]:5d} {forced[2]:5d} {p_true:6.2f} "
                f"{p_flip:6.1f} | {qt[0]:4d} {qt[1]:5d} {qt[2]:5d} {qt[3]:4d}"
            )
            sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
