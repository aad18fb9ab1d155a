"""``result.json`` of the shared sets and of the demo, written and compared: a behaviour check.

A restructuring that must not change results is checked by running this before and after it,
on the same machine and library versions, and comparing every number to 1e-12:

    .venv/bin/python benchmarks/result_snapshots.py run /tmp/before      # on the old commit
    .venv/bin/python benchmarks/result_snapshots.py run /tmp/after       # on the new commit
    .venv/bin/python benchmarks/result_snapshots.py compare /tmp/before /tmp/after

``run`` calls ``handeye calibrate`` with its default options on each shared set (``../shared/
datasets``) and ``handeye demo`` (its native data set and its ROS 2 bag), each into its own
folder under OUT. ``compare`` walks both trees of ``result.json`` files and reports every
number that differs by more than ``--tol`` (relative to max(1, |value|)), every string that
differs and every key present on one side only; the fields that name the run rather than its
result (timings, the library version, the creation time, absolute paths) are left out.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / ".." / "shared" / "datasets"
#: Each shared set by the folder name of its snapshot: the path handeye calibrate reads.
SETS = {
    "ric_10x10": DATA / "ric_10x10",
    "ric_charuco": DATA / "ric_charuco",
    "ethz_robot_arm": DATA / "ethz_robot_arm",
    "fishros_i5": DATA / "fishros_aubo" / "base_aubo_i5_data.csv",
    "fishros_i10": DATA / "fishros_aubo" / "base_hand_on_eye_test_data_aubo_i10_test_data.csv",
}
#: Keys whose values describe the run, not its result.
VOLATILE = {"timings_s", "handeye_version", "created", "created_utc", "time_s"}
#: Keys whose values depend on where the run was made (paths relative to its --out).
LOCATION = {".dataset.folder", ".dataset.path"}


def _handeye(*args: str) -> None:
    cmd = [sys.executable, "-m", "handeye", *args]
    print("$", " ".join(cmd[2:]), flush=True)
    subprocess.run(cmd, check=False, stdout=subprocess.DEVNULL)


def run(out: Path) -> None:
    """Every shared set and the demo, default options, into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    for name, path in SETS.items():
        _handeye("calibrate", str(path), "--out", str(out / name), "--quiet", "--overwrite")
    _handeye("demo", "--out", str(out / "demo"), "--quiet", "--overwrite")


def _diff(a: object, b: object, where: str, tol: float, found: list[str]) -> None:
    """Append to ``found`` every difference between two JSON values below ``where``."""
    if isinstance(a, dict) and isinstance(b, dict):
        _diff_dicts(a, b, where, tol, found)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            found.append(f"{where}: length {len(a)} != {len(b)}")
            return
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _diff(x, y, f"{where}[{i}]", tol, found)
    elif _numbers(a, b):
        assert isinstance(a, int | float) and isinstance(b, int | float)
        if not (math.isnan(a) and math.isnan(b)) and not abs(a - b) <= tol * max(1.0, abs(a)):
            found.append(f"{where}: {a!r} != {b!r} (diff {abs(a - b):.3g})")
    elif a != b and not (isinstance(a, str) and Path(a).is_absolute()):
        found.append(f"{where}: {a!r} != {b!r}")


def _numbers(a: object, b: object) -> bool:
    """Whether both are JSON numbers (bool is not one)."""
    return all(isinstance(x, int | float) and not isinstance(x, bool) for x in (a, b))


def _diff_dicts(a: dict, b: dict, where: str, tol: float, found: list[str]) -> None:
    for k in sorted(set(a) | set(b)):
        if k in VOLATILE or f"{where}.{k}" in LOCATION:
            continue
        if k not in a or k not in b:
            found.append(f"{where}.{k}: only in {'after' if k not in a else 'before'}")
        else:
            _diff(a[k], b[k], f"{where}.{k}", tol, found)


def compare(before: Path, after: Path, tol: float) -> int:
    """Print every difference between the two trees' result.json files; 1 if any."""
    files = sorted(p.relative_to(before) for p in before.rglob("result.json"))
    if not files:
        print(f"no result.json under {before}")
        return 1
    bad = 0
    for rel in files:
        other = after / rel
        if not other.is_file():
            print(f"{rel}: missing after")
            bad += 1
            continue
        found: list[str] = []
        old, new = (json.loads(p.read_text()) for p in (before / rel, other))
        _diff(old, new, "", tol, found)
        print(f"{rel}: {'identical' if not found else f'{len(found)} differences'}")
        for line in found[:20]:
            print("   ", line)
        bad += bool(found)
    return 1 if bad else 0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("out", type=Path)
    c = sub.add_parser("compare")
    c.add_argument("before", type=Path)
    c.add_argument("after", type=Path)
    c.add_argument("--tol", type=float, default=1e-12)
    args = p.parse_args()
    if args.cmd == "run":
        run(args.out)
        return 0
    return compare(args.before, args.after, args.tol)


if __name__ == "__main__":
    sys.exit(main())
