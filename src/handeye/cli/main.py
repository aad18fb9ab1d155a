"""Entry point of the ``handeye`` command.

A :class:`~handeye.errors.HandEyeError` is printed as one line on stderr with exit code 1; an
interrupt (Ctrl-C, SIGINT) as one line with exit code 130; any other exception is a bug and keeps
its traceback. A command line that cannot be parsed exits with 2 (argparse's usage message), and
``handeye calibrate --fail-on-poor`` with 3 when the verdict is not good (:data:`EXIT_CODES`).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence
from typing import NoReturn

# The command's matrices are small (a few hundred unknowns at most), where multi-threaded BLAS
# gains nothing and loses much on a busy machine: the ML refiner on a 68-view set took 113 s
# with OpenBLAS's default threads against 24 s with one, on 2 shared cores. Set before numpy
# loads; a value the user exported wins.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from handeye.errors import HandEyeError  # noqa: E402

#: The exit codes of every subcommand, as ``handeye --help`` prints them.
EXIT_CODES = """exit codes:
  0    success
  1    error: bad input or an unsolvable problem, one line on stderr, nothing written
  2    usage: the command line cannot be parsed, or no command given
  3    handeye calibrate --fail-on-poor: the verdict is not 'good' (outputs still written)
  130  interrupted (Ctrl-C), nothing written"""

#: Subcommand modules under handeye.cli, imported lazily so that --help stays fast.
SUBCOMMANDS = ("demo", "calibrate", "plan", "reproduce", "dataset", "capture")


class _VersionAction(argparse.Action):
    """``--version``: prints the installed version and exits, reading it only when asked."""

    def __init__(self, option_strings: Sequence[str], dest: str) -> None:
        super().__init__(
            option_strings, dest, nargs=0, default=argparse.SUPPRESS, help="show the version"
        )

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: object,
        option_string: str | None = None,
    ) -> NoReturn:
        # importlib.metadata takes longer to import than the whole parser: not for --help.
        from handeye._version import __version__

        print(f"handeye {__version__}")
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand registered."""
    parser = argparse.ArgumentParser(
        prog="handeye",
        description="Robot hand-eye calibration: closed forms, refinement, pose planning.",
        epilog=EXIT_CODES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action=_VersionAction)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in SUBCOMMANDS:
        module = importlib.import_module(f"handeye.cli.{name}")
        p = module.add_parser(sub)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI with ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    try:
        return int(args._run(args) or 0)
    except HandEyeError as exc:
        # One line whatever the message holds (a parser's excerpt may span lines).
        message = " ".join(line.strip() for line in str(exc).splitlines() if line.strip())
        print(f"handeye {args.command}: error: {message}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        # The output folders are written all at once (OutputFolder): nothing was left half-done.
        print(f"handeye {args.command}: interrupted; no output written", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
