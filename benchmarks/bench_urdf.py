"""IK of a URDF arm against the built-in DH model of the same arm, and against ikpy if installed.

The UR5e is written as URDF from its DH table (tests/urdf_samples.py) and read with
handeye.load_urdf twice: matched to the built-in model (the closed form) and with
match_builtin=False (the numerical IK on the URDF chain). Random joint configurations in
+-pi give reachable flange poses; each solver gets the same poses, interleaved pose by pose, and
counts a pose solved when its best solution reproduces it to 1e-6 m and rad. ikpy (if
importable) solves from a zero start, its default, through its own URDF reader.

Run from the repository root:  .venv/bin/python benchmarks/bench_urdf.py --poses 100
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from handeye.geometry.se3 import pose_distance  # noqa: E402
from handeye.kinematics import UR5E, RobotModel, forward_kinematics, load_urdf, solve_ik  # noqa: E402
from urdf_samples import model_urdf  # noqa: E402

TOL = 1e-6


def _ikpy_solver(path: Path):
    """ikpy's IK on the same file, or None when ikpy is not installed."""
    try:
        from ikpy.chain import Chain
    except ImportError:
        return None
    warnings.simplefilter("ignore")
    probe = Chain.from_urdf_file(str(path), base_elements=["base_link_inertia"])
    mask = [link.joint_type == "revolute" for link in probe.links]
    chain = Chain.from_urdf_file(
        str(path), base_elements=["base_link_inertia"], active_links_mask=mask
    )

    def solve(T: np.ndarray) -> bool:
        x = chain.inverse_kinematics_frame(T, initial_position=np.zeros(len(mask)),
                                           orientation_mode="all")  # fmt: skip
        rot, pos = pose_distance(chain.forward_kinematics(x), T)
        return bool(pos <= TOL and rot <= TOL)

    return solve


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--poses", type=int, default=100)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "ur5e.urdf"
        path.write_text(model_urdf(UR5E, "ur5e"))
        t0 = time.perf_counter()
        matched = load_urdf(path, "base_link_inertia", "tool0")
        load_ms = 1e3 * (time.perf_counter() - t0)
        numeric = load_urdf(path, "base_link_inertia", "tool0", match_builtin=False)
        dh_numeric = RobotModel("ur5e-numeric", "standard", UR5E.a, UR5E.alpha, UR5E.d,
                                UR5E.joint_lower, UR5E.joint_upper)  # fmt: skip
        solvers = {
            "URDF chain, closed form (matched)": lambda T: solve_ik(matched, T).reachable,
            "URDF chain, numeric": lambda T: solve_ik(numeric, T).reachable,
            "DH model, closed form": lambda T: solve_ik(UR5E, T).reachable,
            "DH model, numeric": lambda T: solve_ik(dh_numeric, T).reachable,
        }
        ikpy = _ikpy_solver(path)
        if ikpy is not None:
            solvers["ikpy (one start, zero)"] = ikpy
        rng = np.random.default_rng(args.seed)
        T = forward_kinematics(UR5E, rng.uniform(-np.pi, np.pi, (args.poses, 6)))
        solved = dict.fromkeys(solvers, 0)
        spent = dict.fromkeys(solvers, 0.0)
        for Ti in T:
            for name, solve in solvers.items():
                t0 = time.perf_counter()
                solved[name] += bool(solve(Ti))
                spent[name] += time.perf_counter() - t0
    print(f"load_urdf: {load_ms:.1f} ms; {args.poses} random UR5e poses, tolerance {TOL:g}")
    print("| solver | solved | ms per pose | vs DH closed form |")
    print("|---|---:|---:|---:|")
    ref = spent["DH model, closed form"]
    for name in solvers:
        ms = 1e3 * spent[name] / args.poses
        print(f"| {name} | {solved[name]}/{args.poses} | {ms:.1f} | {spent[name] / ref:.1f}x |")


if __name__ == "__main__":
    main()
