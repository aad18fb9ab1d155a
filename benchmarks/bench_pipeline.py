"""Wall and CPU time of ``handeye calibrate`` against a plain OpenCV script, on real image sets.

For each shared image set (``../shared/datasets/ric_10x10``, eye-in-hand circle grid, 15 views
of 640x480; ``ric_charuco``, eye-to-hand ChArUco, 16 views of 1600x1200), read in place, three
runs, each its own process started from this interpreter, so interpreter start-up and imports
count for all three:

- ``opencv script``: ``python benchmarks/opencv_script.py DATASET`` (read cal_data.yaml and the
  poses, findCirclesGrid or CharucoDetector, solvePnP with the file's intrinsics,
  calibrateHandEye Park, print X: what a user writes without handeye);
- ``handeye calibrate``: ``python -m handeye calibrate DATASET --out TMP --quiet --overwrite
  --no-cache`` (default options otherwise: detection, intrinsics check, every closed form, the
  refiners, held-out evaluation, uncertainty, report.html), into a fresh temporary folder;
- ``handeye calibrate --no-heldout``: the same without the leave-one-view-out loop.

They run interleaved (A B C A B C ...) ``--repeat`` times; reported are the medians of the wall
time and of the CPU time (user + sys of the process and its reaped children, from ``os.wait4``,
so detection workers count), the largest peak RSS (``ru_maxrss``: the largest single process of
the tree, not their sum), and each run's ratio to the OpenCV script's medians. Targets: at most
3x the OpenCV script (default options) and 1.5x (``--no-heldout``); "met" is judged on wall and
CPU separately. The environment is passed on unchanged: thread variables (OMP_NUM_THREADS,
OPENBLAS_NUM_THREADS, ...) are whatever the caller has, and are named in the header. As a check
of the script, its X is compared with handeye's chosen X and handeye's Park (both from the last
``handeye calibrate`` run). Run from the repository root:

    .venv/bin/python benchmarks/bench_pipeline.py [--repeat 3] [--sets ric_10x10 ric_charuco]
        [--handeye-args="--jobs 1"] [--markdown-into docs/benchmarks.md]
        [--reference /path/to/other/checkout/src]

With ``--reference`` the two handeye runs are also made with another checkout's ``src``
(``PYTHONPATH``), interleaved with the rest: the same machine state for before and after.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

import handeye

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "datasets"
SCRIPT = Path(__file__).resolve().with_name("opencv_script.py")
SETS = ["ric_10x10", "ric_charuco"]
BASE, FULL, FAST = "opencv script", "handeye calibrate", "handeye calibrate --no-heldout"
REF, REF_FAST = f"{FULL} (reference)", f"{FAST} (reference)"
TARGETS = {FULL: 3.0, FAST: 1.5, REF: 3.0, REF_FAST: 1.5}
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS")
START, END = "<!-- bench_pipeline:start -->", "<!-- bench_pipeline:end -->"
SECTION = "### handeye calibrate against a plain OpenCV script (benchmarks/bench_pipeline.py)"


def commands(
    data: Path, out: Path, extra: list[str], reference: Path | None, cache: Path
) -> dict[str, tuple[list[str], dict[str, str] | None]]:
    """The runs' command lines on data set ``data`` (handeye writing into ``out``), each with
    its environment (:func:`bytecode_env` under ``cache``; the reference runs import
    ``reference``'s handeye)."""
    he = [sys.executable, "-m", "handeye", "calibrate", str(data), "--out", str(out)]
    he += ["--quiet", "--overwrite", "--no-cache", *extra]
    env = bytecode_env(cache)
    runs: dict[str, tuple[list[str], dict[str, str] | None]] = {
        BASE: ([sys.executable, str(SCRIPT), str(data)], env),
        FULL: (he, env),
        FAST: ([*he, "--no-heldout"], env),
    }
    if reference is not None:
        ref = {**env, "PYTHONPATH": str(reference)}
        runs[REF], runs[REF_FAST] = (he, ref), ([*he, "--no-heldout"], ref)
    return runs


def bytecode_env(tmp: Path) -> dict[str, str]:
    """This environment with Python's bytecode cached under ``tmp`` (PYTHONPYCACHEPREFIX) and
    PYTHONDONTWRITEBYTECODE dropped: an installed package has its modules compiled (pip does
    it), a source checkout run with that variable set compiles every module at every start
    (about 0.2 s of CPU here), which no user pays. The untimed first round fills the cache."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    return {**env, "PYTHONPYCACHEPREFIX": str(tmp / "pycache")}


def timed(
    argv: list[str], log: Path, env: dict[str, str] | None = None
) -> tuple[float, float, float]:
    """Wall s, CPU s (user + sys, children included) and peak RSS MB of one process."""
    with log.open("w") as f:
        t0 = time.perf_counter()
        proc = subprocess.Popen(argv, stdout=f, stderr=subprocess.STDOUT, cwd=ROOT, env=env)
        _, status, ru = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        tail = log.read_text()[-2000:]
        raise SystemExit(f"{shlex.join(argv)} exited {proc.returncode}:\n{tail}")
    return wall, ru.ru_utime + ru.ru_stime, ru.ru_maxrss / 1024


def bench_set(
    data: Path, repeat: int, extra: list[str], tmp: Path, reference: Path | None = None
) -> tuple[dict, dict]:
    """Per run name, its (wall, cpu, rss) samples; the last script log and handeye out folder."""
    samples: dict[str, list[tuple[float, float, float]]] = {}
    last: dict[str, Path] = {}
    for i in range(-1, repeat):  # round -1: the untimed warm-up that fills the bytecode cache
        for name in commands(data, tmp, extra, reference, tmp):
            out = Path(tempfile.mkdtemp(dir=tmp)) / "out"  # fresh for every run
            log = out.parent / "log.txt"
            argv, env = commands(data, out, extra, reference, tmp)[name]
            s = timed(argv, log, env)
            if i < 0:
                continue
            samples.setdefault(name, []).append(s)
            last[name] = out if name == FULL else log
            note = f"{data.name} {i + 1}/{repeat} {name}: {s[0]:.2f} s wall, {s[1]:.2f} s CPU"
            print(note, file=sys.stderr, flush=True)
    return samples, last


def verdict(ratios: tuple[float, float], target: float) -> str:
    """'met', '**not met**', or which of wall and CPU is met."""
    ok = [r <= target for r in ratios]
    if all(ok) or not any(ok):
        return "met" if all(ok) else "**not met**"
    return "wall met, CPU **not met**" if ok[0] else "CPU met, wall **not met**"


def rows(name: str, samples: dict) -> list[str]:
    """The table rows of one data set."""
    med = {}
    for run, v in samples.items():
        walls, cpus, rss = zip(*v, strict=True)
        med[run] = statistics.median(walls), statistics.median(cpus), max(rss)
    lines = []
    for run, (wall, cpu, rss) in med.items():
        ratios = (wall / med[BASE][0], cpu / med[BASE][1])
        target = TARGETS.get(run)
        goal = f"<= {target:g}x: {verdict(ratios, target)}" if target else "reference"
        lines.append(
            f"| {name} | `{run}` | {wall:.2f} | {cpu:.2f} | {rss:.0f} | {ratios[0]:.2f}x | "
            f"{ratios[1]:.2f}x | {goal} |"
        )
    return lines


def difference(A: np.ndarray, B: np.ndarray) -> str:
    """Translation (mm) and rotation (deg) between two 4x4 transforms."""
    dt = 1000 * np.linalg.norm(A[:3, 3] - B[:3, 3])
    c = np.clip((np.trace(A[:3, :3].T @ B[:3, :3]) - 1) / 2, -1.0, 1.0)
    return f"{dt:.1f} mm / {np.degrees(np.arccos(c)):.2f} deg"


def x_check(name: str, last: dict) -> str:
    """The OpenCV script's X against handeye's chosen X and handeye's Park."""
    text = last[BASE].read_text()
    X = np.array(json.loads(text.split("X =", 1)[1].splitlines()[0]))
    r = json.loads((last[FULL] / "result.json").read_text())
    key = r["hand_eye"]
    park = r["methods"].get("park", {}).get(key)
    park_text = f", handeye's park {difference(X, np.array(park['matrix']))}" if park else ""
    return (
        f"- {name}: script {key} t = {np.round(1000 * X[:3, 3], 1).tolist()} mm; against "
        f"handeye's {r['method']} {difference(X, np.array(r[key]['matrix']))}{park_text} "
        f"(handeye intrinsics: {r['intrinsics']['mode']}; {len(r['views'])} views used)"
    )


def git_commit(root: Path = ROOT) -> str:
    """Short HEAD of the checkout at ``root``, marked when its src/ has uncommitted changes."""

    def git(*a: str) -> str:
        return subprocess.run(["git", *a], cwd=root, capture_output=True, text=True).stdout

    head = git("rev-parse", "--short", "HEAD").strip() or "unknown"
    return head + (" (src modified)" if git("status", "--porcelain", "--", "src").strip() else "")


def header(
    load0: tuple[float, ...], repeat: int, extra: list[str], reference: Path | None = None
) -> list[str]:
    """Date, machine, versions, environment and commands."""
    load1 = os.getloadavg()
    threads = ", ".join(f"{v}={os.environ[v]}" for v in THREAD_VARS if v in os.environ)
    cmd = shlex.join(["--quiet", "--overwrite", "--no-cache", *extra])
    return [
        f"Measured {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} on {platform.platform()}"
        f", {os.cpu_count()} cpu, load average {' '.join(f'{x:.2f}' for x in load0)} (start) "
        f"{' '.join(f'{x:.2f}' for x in load1)} (end); Python {platform.python_version()}, "
        f"numpy {np.__version__}, OpenCV {cv2.__version__}, handeye {handeye.__version__}, "
        f"commit {git_commit()}. Thread variables: {threads or 'none set (library defaults)'}.",
        "",
        f"Runs, interleaved, {repeat} time(s) each, medians: `python benchmarks/opencv_script.py"
        f" DATASET`; `python -m handeye calibrate DATASET --out TMP {cmd}`; the same with "
        "`--no-heldout`, after one untimed round that fills a bytecode cache "
        "(`PYTHONPYCACHEPREFIX`, as an installed package has its modules compiled). "
        "CPU = user + sys of the process and its children; RSS = largest peak."
        + (
            f" The reference runs: the same commands with the handeye of commit "
            f"{git_commit(reference.parent)}."
            if reference is not None
            else ""
        ),
    ]


def write_markdown(page: Path, block: str) -> None:
    """Replace the text between the markers of ``page``, or append the section with them."""
    text = page.read_text() if page.exists() else ""
    if START in text and END in text:
        a, b = text.index(START) + len(START), text.index(END)
        text = text[:a] + "\n" + block + "\n" + text[b:]
    else:
        text = text.rstrip("\n") + f"\n\n{SECTION}\n\n{START}\n{block}\n{END}\n"
    page.write_text(text)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--sets", nargs="+", default=SETS, help="names under ../shared/datasets")
    ap.add_argument("--handeye-args", default="", help='extra, e.g. --handeye-args="--jobs 1"')
    ap.add_argument("--markdown-into", type=Path, default=None)
    ap.add_argument(
        "--reference",
        type=Path,
        default=None,
        help="another checkout's src/ (e.g. a git worktree of main): its handeye calibrate runs "
        "too, interleaved with the others",
    )
    args = ap.parse_args(argv)
    extra = shlex.split(args.handeye_args)
    load0 = os.getloadavg()
    table = ["| set | run | wall s | CPU s | peak RSS MB | wall ratio | CPU ratio | target |"]
    table.append("|---|---|---:|---:|---:|---:|---:|---|")
    checks = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.sets:
            data = Path(name) if Path(name).is_dir() else DATA / name
            samples, last = bench_set(
                data.resolve(), args.repeat, extra, Path(tmp), args.reference
            )
            table += rows(data.name, samples)
            checks.append(x_check(data.name, last))
    head = header(load0, args.repeat, extra, args.reference)
    block = "\n".join([*head, "", *table, "", "X check:", *checks])
    print(block)
    if args.markdown_into is not None:
        write_markdown(args.markdown_into, block)
    return 0


if __name__ == "__main__":
    sys.exit(main())
