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
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any, NoReturn

# The command's matrices are small (a few hundred unknowns at most), where multi-threaded BLAS
# gains nothing and loses much on a busy machine: the ML refiner on a 68-view set took 113 s
# with OpenBLAS's default threads against 24 s with one, on 2 shared cores. Set before numpy
# loads; a value the user exported wins.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from handeye.cli.args import use_help_formatter  # noqa: E402
from handeye.cli.limit_options import limits_of  # noqa: E402
from handeye.errors import HandEyeError  # noqa: E402

#: The exit codes of every subcommand, as ``handeye --help`` prints them.
EXIT_CODES = """exit codes:
  0    success
  1    error: bad input or an unsolvable problem, one line on stderr, nothing written
  2    usage: the command line cannot be parsed, or no command given
  3    handeye calibrate --fail-on-poor: the verdict is not 'good' (outputs still written)
  130  interrupted (Ctrl-C), nothing written"""

#: Longest error line printed, characters: the messages list a few items and "... and N more"
#: (:func:`handeye.errors.listing`); this is the last guard, so no line is ever megabytes.
MAX_MESSAGE_CHARS = 2000

#: Subcommand modules under handeye.cli, imported lazily so that --help stays fast.
SUBCOMMANDS = ("demo", "calibrate", "plan", "reproduce", "dataset", "capture", "completion")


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


def one_line(message: str, most: int = MAX_MESSAGE_CHARS) -> str:
    """``message`` as one line (newlines and runs of blanks become one space: a parser's
    excerpt may span lines) of at most ``most`` characters, cut in the middle where longer."""
    line = " ".join(message.split())
    if len(line) <= most:
        return line
    cut = f" ... [{len(line) - most} characters left out] ... "
    keep = max(most - len(cut), 0)
    return line[: keep - keep // 4] + cut + line[len(line) - keep // 4 :]


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The argument parser with every subcommand registered, or with the subcommand ``only``
    alone: a command line that names its command needs no other command's module."""
    parser = argparse.ArgumentParser(
        prog="handeye",
        description="Robot hand-eye calibration: closed forms, refinement, pose planning.",
        epilog=EXIT_CODES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("-V", "--version", action=_VersionAction)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in SUBCOMMANDS if only is None else (only,):
        module = importlib.import_module(f"handeye.cli.{name}")
        p = module.add_parser(sub)
        p.set_defaults(_run=module.run)
    use_help_formatter(parser)
    return parser


class _PipeSafe:
    """A text stream that, once the reader of its pipe has gone (``handeye plan | head``),
    drops what is written instead of raising BrokenPipeError: the command still finishes and
    writes its files. The pipe's descriptor is pointed at /dev/null then, so that Python's own
    flush at exit is quiet too."""

    def __init__(self, stream: Any) -> None:
        self._stream = stream
        self._gone = False

    def write(self, text: str) -> int:
        if not self._gone:
            try:
                return self._stream.write(text)
            except BrokenPipeError:
                self._close()
        return len(text)

    def flush(self) -> None:
        if not self._gone:
            try:
                self._stream.flush()
            except BrokenPipeError:
                self._close()

    def _close(self) -> None:
        self._gone = True
        try:
            fd = self._stream.fileno()
        except (AttributeError, OSError, ValueError):  # not a file (a test's capture)
            return
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, fd)
        os.close(devnull)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


@contextmanager
def _pipe_safe_stdout() -> Iterator[None]:
    """sys.stdout as a :class:`_PipeSafe` while a command runs."""
    saved = sys.stdout
    sys.stdout = _PipeSafe(saved)  # type: ignore[assignment]
    try:
        yield
    finally:
        sys.stdout = saved


@contextmanager
def _warnings_as_lines(command: str) -> Iterator[None]:
    """The package's warnings (HandEyeWarning) printed as ``handeye CMD: warning: ...``, one
    line each on stderr and each text once, instead of Python's file:line form; others as
    Python prints them."""
    import warnings

    from handeye.errors import HandEyeWarning

    shown, said = warnings.showwarning, set()

    def show(message, category, filename, lineno, file=None, line=None):  # type: ignore[no-untyped-def]
        if not issubclass(category, HandEyeWarning):
            shown(message, category, filename, lineno, file, line)
            return
        text = f"handeye {command}: warning: {one_line(str(message))}"
        if text not in said:
            said.add(text)
            print(text, file=file or sys.stderr)

    warnings.showwarning = show
    try:
        yield
    finally:
        warnings.showwarning = shown


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI with ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    named = argv[0] if argv and argv[0] in SUBCOMMANDS else None
    # Only the named command's parser (and module) is built: its usage and errors are the same.
    parser = build_parser(named)
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    try:
        with limits_of(args), _pipe_safe_stdout(), _warnings_as_lines(args.command):
            return int(args._run(args) or 0)
    except HandEyeError as exc:
        print(f"handeye {args.command}: error: {one_line(str(exc))}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        # The output folders are written all at once (OutputFolder): nothing was left half-done.
        print(f"handeye {args.command}: interrupted; no output written", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
