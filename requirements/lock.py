"""The pinned tool and library versions CI installs, and which of them a new release moved.

``constraints.txt`` (beside this file) pins every package a development install pulls in
(``pip install -c requirements/constraints.txt -e '.[test,reference,docs]'``, as the Makefile
does), so that ``make lint typecheck test`` gives the same result on any day. It is written by
``make lock``: one fresh, unconstrained install per supported Python, each frozen, merged here
into one file with a ``python_version`` marker wherever the Pythons resolved differently.

    python requirements/lock.py write 3.10=freeze310.txt 3.11=freeze311.txt 3.12=freeze312.txt
    python requirements/lock.py moved freeze.txt     # what differs from constraints.txt

``make test-oldest`` installs with ``oldest.txt`` alone as its constraints: the lowest runtime
dependency releases that ``pyproject.toml`` admits, everything else as the resolver finds it
(today's pins of their dependencies would contradict the old releases' own requirements).

``moved`` compares a freeze of the current interpreter's environment (``make test-latest``'s
unconstrained venv) with the pins that apply to this Python, one line per package that moved,
was added or went away.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
CONSTRAINTS = HERE / "constraints.txt"
HEADER = """\
# Every package of a development install, pinned: `make lock` writes this file (see lock.py);
# the Makefile installs with `pip install -c` it. Pythons that resolve differently get a
# python_version marker each; the newest Python's pins also hold for later ones.
"""
#: What a venv brings with it and the project's build installs on its own (setuptools >= 68 in
#: pip's isolated build environment): not pinned, so that a pin cannot contradict the build.
UNPINNED = {"setuptools", "wheel"}
_LINE = re.compile(r"^([A-Za-z0-9._-]+)==([^\s;]+)\s*(?:;\s*(.*))?$")


def canonical(name: str) -> str:
    """A package's canonical name (PEP 503): lower case, runs of ``-_.`` as one ``-``."""
    return re.sub(r"[-_.]+", "-", name).lower()


def read_freeze(path: Path) -> dict[str, str]:
    """``name -> version`` of a ``pip freeze`` file (editable and URL lines skipped)."""
    out = {}
    for line in path.read_text().splitlines():
        m = _LINE.match(line.strip())
        if m and canonical(m.group(1)) not in UNPINNED:
            out[canonical(m.group(1))] = m.group(2)
    return out


def merge(freezes: dict[str, dict[str, str]]) -> str:
    """The constraints text of per-Python freezes (``"3.10" -> {name: version}``)."""
    versions = sorted(freezes, key=lambda v: tuple(int(x) for x in v.split(".")))
    names = sorted(set().union(*freezes.values()))
    lines = [HEADER]
    for name in names:
        pins = {v: freezes[v].get(name) for v in versions}
        if len(set(pins.values())) == 1:
            lines.append(f"{name}=={pins[versions[0]]}")
            continue
        for v, pin in pins.items():
            if pin is None:
                continue
            op = ">=" if v == versions[-1] else "=="
            lines.append(f'{name}=={pin}; python_version {op} "{v}"')
    return "\n".join(lines) + "\n"


def pins_for(python: str, text: str) -> dict[str, str]:
    """The pins of a constraints text that apply to Python ``python`` ("3.11")."""
    want = tuple(int(x) for x in python.split("."))
    out = {}
    for line in text.splitlines():
        m = _LINE.match(line.strip())
        if not m:
            continue
        marker = m.group(3)
        if marker:
            mm = re.fullmatch(r'python_version\s*(==|>=)\s*"([\d.]+)"', marker.strip())
            if mm is None:
                raise SystemExit(f"lock.py: unsupported marker in constraints: {marker!r}")
            v = tuple(int(x) for x in mm.group(2).split("."))
            if not (want == v if mm.group(1) == "==" else want >= v):
                continue
        out[canonical(m.group(1))] = m.group(2)
    return out


def moved(freeze: dict[str, str], pins: dict[str, str]) -> list[str]:
    """One line per package whose installed version differs from its pin."""
    out = []
    for name in sorted(set(freeze) | set(pins)):
        old, new = pins.get(name), freeze.get(name)
        if old == new:
            continue
        if old is None:
            out.append(f"{name}: new, {new}")
        elif new is None:
            out.append(f"{name}: {old}, no longer installed")
        else:
            out.append(f"{name}: {old} -> {new}")
    return out


def main(argv: list[str]) -> int:
    if len(argv) >= 2 and argv[0] == "write":
        freezes = {}
        for arg in argv[1:]:
            version, _, path = arg.partition("=")
            freezes[version] = read_freeze(Path(path))
        CONSTRAINTS.write_text(merge(freezes))
        print(f"wrote {CONSTRAINTS.relative_to(HERE.parent)} for Python {', '.join(freezes)}")
        return 0
    if len(argv) == 2 and argv[0] == "moved":
        python = f"{sys.version_info.major}.{sys.version_info.minor}"
        lines = moved(read_freeze(Path(argv[1])), pins_for(python, CONSTRAINTS.read_text()))
        print(f"against {CONSTRAINTS.name} (Python {python}): ", end="")
        print("nothing moved" if not lines else f"{len(lines)} package(s) moved")
        for line in lines:
            print("  " + line)
        return 0
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
