"""``handeye reproduce``: rerun one of the paper's experiments in simulation (Table 1, figures
4-7) and write its CSV of every trial, a markdown table and (for figures) a PNG into --out.

Experiments: table1 (random views vs the star scheme, four closed forms), fig4 / fig5 / fig6 (the
scheme's errors against N, r and |Pc|), fig7 (refinement from the scheme's Tsai solution:
DLH-GWO-DE, IGWO, GWO, DE, LM). Noise models: pnp (pixel noise + PnP, flange noise), pnp-joint
(pixel noise + PnP, UR5e joint offsets and encoder noise), gaussian (pose noise). See
docs/reproduction.md for the results and verdicts."""

from __future__ import annotations

import argparse
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

EXPERIMENTS = ("table1", "fig4", "fig5", "fig6", "fig7")
#: Default trials: each experiment finishes within about a minute on 2 cores.
DEFAULT_TRIALS = {"table1": 300, "fig4": 100, "fig5": 100, "fig6": 100, "fig7": 100}


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "reproduce",
        help="rerun one of the paper's experiments in simulation (table1, fig4-fig7)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("experiment", choices=EXPERIMENTS, help="which table or figure")
    p.add_argument(
        "--trials",
        type=int,
        default=None,
        help="trials per setting and noise model (default: "
        + ", ".join(f"{k} {v}" for k, v in DEFAULT_TRIALS.items())
        + ")",
    )
    p.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    p.add_argument(
        "--out",
        type=Path,
        default=Path("reproduce"),
        help="output folder (default ./reproduce; created; the experiments' files sit side by "
        "side in it)",
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace this experiment's files from an earlier run (else they are refused before "
        "any work)",
    )
    p.add_argument(
        "--noise",
        default="pnp,pnp-joint",
        help="comma-separated noise models: pnp, pnp-joint, gaussian (default pnp,pnp-joint)",
    )
    p.add_argument(
        "--baselines",
        default="wide",
        help="table1: comma-separated random baselines: wide (tilt <= 35 deg, any roll), narrow "
        "(tilt <= 15 deg, no roll), narrow-roll (tilt <= 15 deg, roll +-15 deg) (default wide)",
    )
    p.add_argument(
        "--pairs",
        default="consecutive",
        help="table1: comma-separated view pairings of the solvers: consecutive (the paper's), "
        "all (default consecutive)",
    )
    p.add_argument(
        "--star-steps",
        default="",
        help="table1: comma-separated star steps besides the default {19/6}, e.g. 9",
    )
    p.add_argument(
        "--budget",
        type=int,
        default=12000,
        help="fig7: objective evaluations per optimiser (default 12000)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def run(args: argparse.Namespace) -> int:
    from handeye.errors import InvalidArgumentError
    from handeye.experiments.common import NOISE_MODELS

    noise = tuple(s.strip() for s in args.noise.split(",") if s.strip())
    bad = [n for n in noise if n not in NOISE_MODELS]
    if bad or not noise:
        raise InvalidArgumentError(
            f"--noise: unknown model(s) {', '.join(bad) or '(none)'}; choose from "
            f"{', '.join(NOISE_MODELS)}"
        )
    trials = DEFAULT_TRIALS[args.experiment] if args.trials is None else args.trials
    if trials < 1:
        raise InvalidArgumentError(f"--trials: expected a positive integer, got {trials}")
    if args.experiment == "fig7" and args.budget < 100:
        raise InvalidArgumentError(
            f"--budget: expected at least 100 evaluations, got {args.budget}"
        )
    _check_figures(args.experiment)
    progress = None
    if not args.quiet:
        from handeye.cli.progress import ProgressBar

        progress = ProgressBar(args.experiment)
    out = args.out
    files = _files(args.experiment)
    options = _table1_options(args) if args.experiment == "table1" else {}
    with _staged(out, files, args.overwrite) as tmp:
        _run_experiment(args, trials, noise, progress, tmp, options)
    for f in files:
        print(out / f)
    return 0


def _check_figures(experiment: str) -> None:
    """Refuse, before any trial runs, a figure that cannot be drawn: fig4-fig7 draw their PNG
    with matplotlib, the optional ``figures`` extra."""
    import importlib.util

    from handeye.errors import InvalidArgumentError

    if experiment != "table1" and importlib.util.find_spec("matplotlib") is None:
        raise InvalidArgumentError(
            f"{experiment} draws {experiment}.png with matplotlib, which is not installed: "
            "pip install 'handeye[figures]' (table1 needs nothing more)"
        )


def _files(experiment: str) -> list[str]:
    """The files an experiment writes into --out."""
    if experiment == "table1":
        return ["table1.csv", "table1.md"]
    if experiment == "fig7":
        return ["fig7.csv", "fig7_curves.csv", "fig7.md", "fig7.png"]
    return [f"{experiment}.{ext}" for ext in ("csv", "md", "png")]


@contextmanager
def _staged(out: Path, files: list[str], overwrite: bool) -> Iterator[Path]:
    """A temporary folder in ``out`` for the experiment to write into; its files placed in
    ``out`` all at once at the end (:class:`~handeye.io.output_folder.OutputFiles`: checked
    before any work, an earlier run's files replaced only with ``overwrite``), none on failure."""
    import shutil
    import tempfile

    from handeye.errors import InvalidArgumentError
    from handeye.io.output_folder import OutputFiles

    if out.exists() and not out.is_dir():
        raise InvalidArgumentError(f"--out: {out} exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InvalidArgumentError(f"--out: cannot create {out} ({exc.strerror})") from None
    outputs = OutputFiles([(out / f, "--out") for f in files], overwrite=overwrite)
    with outputs as staged, tempfile.TemporaryDirectory(prefix=".reproduce-", dir=out) as tmp:
        yield Path(tmp)
        for f, dest in zip(files, staged, strict=True):
            shutil.move(Path(tmp) / f, dest)


def _run_experiment(
    args: argparse.Namespace, trials: int, noise, progress, out: Path, options: dict
) -> None:
    """Run the experiment of ``args``, writing its files into ``out``; ``options``: table1's
    (:func:`_table1_options`, checked before)."""
    if args.experiment == "table1":
        from handeye.experiments.table1 import run_table1

        run_table1(trials, args.seed, out, noise, progress, **options)
    elif args.experiment == "fig7":
        from handeye.experiments.fig7 import run_fig7

        run_fig7(trials, args.seed, out, noise, args.budget, progress)
    else:
        from handeye.experiments.sweeps import run_sweep

        run_sweep(args.experiment, trials, args.seed, out, noise, progress)


def _table1_options(args: argparse.Namespace) -> dict:
    """--baselines, --pairs and --star-steps as run_table1's keywords, checked."""
    from handeye.errors import InvalidArgumentError

    def items(text: str) -> tuple[str, ...]:
        return tuple(s.strip() for s in text.split(",") if s.strip())

    try:
        steps = tuple(int(s) for s in items(args.star_steps))
    except ValueError:
        raise InvalidArgumentError(
            f"--star-steps: expected comma-separated integers, got {args.star_steps!r}"
        ) from None
    from handeye.planning.star import valid_steps

    bad = [s for s in steps if s not in valid_steps(19)]
    if bad:
        raise InvalidArgumentError(
            f"--star-steps: {bad[0]} is not a step of the 19-view star (1..9)"
        )
    return {"baselines": items(args.baselines), "pairs": items(args.pairs), "star_steps": steps}
