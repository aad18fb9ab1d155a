"""Outputs written all at once, never over what the user owns: folders and files.

:class:`OutputFolder` checks the destination before any work: it is a folder or absent, not a
symbolic link, not the current folder (nor one holding it), clear of the run's inputs
(:func:`check_clear_of_inputs`), not being written by another run (a lock file beside it, held by
``fcntl.flock``, so the lock of a dead process does not count), and, when it holds files, an
earlier handeye output folder (its :data:`MARKER` lists every file the run wrote) that
``overwrite`` may replace: a folder holding anything else is refused, naming those files. It then
creates a temporary folder beside it, hands that folder out for writing, and on success writes
the marker and renames it into place (the earlier folder, if any, is moved aside first and
removed after, so it is replaced as a whole: no file of an earlier run survives). On any failure,
an interrupt included, the temporary folder is removed and the destination is left as it was.

:class:`OutputFiles` does the same for single files (``handeye plan -o``, ``dataset init``'s
tables): each checked before any work, staged beside its destination, and placed at the end by a
hard link that cannot replace a file created meanwhile (or, with ``overwrite``, ``os.replace``);
:func:`write_file` writes one file through it. Folders and files get the default modes (0o777
and 0o666 less the umask), as any tool writing into a project folder.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import secrets
import shutil
from collections.abc import Iterator, Sequence
from pathlib import Path
from types import TracebackType

from handeye.errors import InvalidArgumentError

__all__ = ["MARKER", "OutputFiles", "OutputFolder", "check_clear_of_inputs", "write_file"]

#: Longest prefix of the destination's name used in the temporary folder's name (a file name may
#: hold 255 bytes on common file systems; the suffix adds about 20).
_PREFIX_CHARS = 100

#: The file of an output folder listing what the run wrote (what ``overwrite`` may replace).
MARKER = ".handeye-output.json"

#: Largest marker read (a hostile one is not read at all: the folder counts as foreign).
_MARKER_BYTES = 1 << 26

#: Files named in a refusal, at most.
_SHOWN = 5

#: An input of a run: what it is (``"the data set"``, ``"--target"``) and its path.
Input = tuple[str, "str | Path"]


def _listing(names: Sequence[str]) -> str:
    return ", ".join(names[:_SHOWN]) + (", ..." if len(names) > _SHOWN else "")


def _named(path: Path) -> Path:
    """``path`` with its parent resolved and its last part kept (a link stays a link): ``.``,
    ``..`` and a trailing part that is one of them resolved as a whole."""
    if path.name in ("", ".", ".."):
        return path.resolve()
    return path.parent.resolve() / path.name


def check_clear_of_inputs(out: str | Path, inputs: Sequence[Input], option: str = "--out") -> None:
    """Refuse an output that is, or holds, one of the run's inputs (symbolic links followed).

    An output inside an input folder (``--out ds/results``) is accepted: nothing the run reads
    lies under it, and it replaces only itself. No frames or units.

    Raises
    ------
    InvalidArgumentError
        ``out`` is or holds an input; the message names the input.
    """
    real = Path(out).resolve()
    for what, path in inputs:
        p = Path(path).resolve()
        if p == real or p.is_relative_to(real):
            how = "is" if p == real else "holds"
            raise InvalidArgumentError(
                f"{option}: {out} {how} {what} {path}, an input of this run: writing there "
                "would replace it; choose a folder outside the inputs"
            )


def _fresh_name(path: Path, kind: str, suffix: str = "") -> Path:
    """A name beside ``path`` that is not in use, hidden: ``.<name>.<kind>-<random><suffix>``."""
    return path.with_name(f".{path.name[:_PREFIX_CHARS]}.{kind}-{secrets.token_hex(6)}{suffix}")


def is_leftover(entry: str, folder_name: str) -> bool:
    """Whether ``entry`` (a name in the parent of an :class:`OutputFolder` named
    ``folder_name``) is what that writer keeps beside it and a killed run leaves behind: its
    lock file or a staging or old copy (:func:`_fresh_name`)."""
    name = re.escape(folder_name[:_PREFIX_CHARS])
    kept = rf"\.{name}(\.[0-9a-f]{{12}})?\.lock|\.{name}\.(partial|old)-[0-9a-f]{{12}}"
    return re.fullmatch(kept, entry) is not None


class _Lock:
    """An exclusive lock file beside ``path`` (``.<name>.lock``), held until :meth:`release`.

    ``fcntl.flock`` is released by the system when its process ends, so the file a killed run
    leaves behind does not block the next one. Without ``fcntl`` (Windows) nothing is locked.
    """

    def __init__(self, path: Path, option: str) -> None:
        self.file = path.with_name(f".{path.name[:_PREFIX_CHARS]}.lock")
        if len(path.name) > _PREFIX_CHARS:  # two long names of one prefix: two locks
            digest = hashlib.sha256(os.fsencode(path.name)).hexdigest()[:12]
            self.file = path.with_name(f".{path.name[:_PREFIX_CHARS]}.{digest}.lock")
        self.fd: int | None = None
        try:
            import fcntl
        except ImportError:  # pragma: no cover - Windows
            return
        for _ in range(3):  # another run may remove the file between our open and our flock
            fd = self._open(option)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                holder = os.pread(fd, 20, 0).decode("ascii", "replace").strip()
                os.close(fd)
                pid = f"process {holder}, " if holder.isdigit() else ""
                raise InvalidArgumentError(
                    f"{option}: {path} is being written by another handeye run ({pid}lock "
                    f"{self.file}); wait for it to end, or choose another folder"
                ) from None
            if self._same(fd):
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())
                self.fd = fd
                return
            os.close(fd)
        raise InvalidArgumentError(f"{option}: cannot lock {self.file}; try again")

    def _open(self, option: str) -> int:
        """The lock file opened, never through a link nor onto anything but a plain file (a
        planted link would have the lock truncate its target)."""
        import stat

        try:
            fd = os.open(self.file, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK, 0o666)
        except OSError as exc:
            if not self.file.is_symlink():
                raise
            raise InvalidArgumentError(
                f"{option}: {self.file} is a symbolic link, not a lock of handeye; remove it"
            ) from exc
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            os.close(fd)
            raise InvalidArgumentError(
                f"{option}: {self.file} is not a plain file, not a lock of handeye; remove it"
            )
        return fd

    def _same(self, fd: int) -> bool:
        """Whether ``fd`` is still the file at :attr:`file` (not one removed meanwhile)."""
        try:
            st = os.stat(self.file)
        except OSError:
            return False
        return os.path.samestat(st, os.fstat(fd))

    def release(self) -> None:
        if self.fd is not None:
            with contextlib.suppress(OSError):
                self.file.unlink()
            os.close(self.fd)
            self.fd = None


def _written_files(folder: Path) -> list[str]:
    """Every entry under ``folder`` (files, folders, links; not followed), relative, sorted."""
    out = []
    for root, dirs, files in os.walk(folder):
        rel = Path(root).relative_to(folder)
        out += [(rel / n).as_posix() for n in dirs + files]
    return sorted(out)


def _foreign_entries(folder: Path) -> list[str]:
    """The entries of ``folder`` that its :data:`MARKER` does not list as a handeye run's
    (all of them without a readable marker); at most ``_SHOWN + 1``."""
    marker, recorded = folder / MARKER, set()
    try:
        if marker.is_file() and marker.stat().st_size <= _MARKER_BYTES:  # no FIFO, no device
            recorded = set(json.loads(marker.read_bytes()[:_MARKER_BYTES])["files"])
    except (OSError, ValueError, KeyError, TypeError, RecursionError):
        recorded = set()
    recorded.add(MARKER)
    foreign: list[str] = []
    for root, dirs, files in os.walk(folder):
        rel = Path(root).relative_to(folder)
        foreign += [p for p in ((rel / n).as_posix() for n in dirs + files) if p not in recorded]
        if len(foreign) > _SHOWN:
            break
    return foreign


class OutputFolder:
    """A destination folder written through a temporary folder beside it.

    Parameters
    ----------
    path : str or Path
        The destination folder. It may be absent (its parents are created), an empty folder, or,
        with ``overwrite``, a folder an earlier handeye run wrote, which is replaced as a whole.
    overwrite : bool
        Allow replacing an earlier output folder.
    option : str
        The name of the argument in messages (``"--out"``).
    inputs : sequence of (str, path)
        The run's inputs (what, path): ``path`` may not be or hold one.

    Raises
    ------
    InvalidArgumentError
        ``path`` exists and is not a folder; is a symbolic link; is or holds the current folder
        or an input; holds files and ``overwrite`` is False, or files no handeye run wrote;
        another run writes it; its parent cannot be created or written (the message names the
        system's reason).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> root = Path(tempfile.mkdtemp())
    >>> with OutputFolder(root / "run") as tmp:
    ...     _ = (tmp / "a.txt").write_text("x")
    >>> sorted(p.name for p in root.iterdir()), (root / "run" / "a.txt").read_text()
    (['run'], 'x')
    """

    def __init__(
        self,
        path: str | Path,
        overwrite: bool = False,
        option: str = "--out",
        inputs: Sequence[Input] = (),
    ) -> None:
        self.given, self.option = Path(path), option
        self.path = _named(Path(path))
        self._check_place(inputs)
        self._check_entries(overwrite)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.lock = _Lock(self.path, option)
        except OSError as exc:
            raise self._unwritable(exc) from None
        try:
            self._check_entries(overwrite)  # again, under the lock
            self.tmp = _fresh_name(self.path, "partial")
            self.tmp.mkdir()
        except BaseException as exc:
            self.lock.release()
            if isinstance(exc, OSError):
                raise self._unwritable(exc) from None
            raise

    def _unwritable(self, exc: OSError) -> InvalidArgumentError:
        return InvalidArgumentError(
            f"{self.option}: cannot write {self.given} ({exc.strerror or exc}); choose a "
            "writable folder"
        )

    def _check_place(self, inputs: Sequence[Input]) -> None:
        """The name's length, a link, the current folder, the inputs."""
        option, path = self.option, self.path
        if len(os.fsencode(path.name)) > 255:
            raise InvalidArgumentError(
                f"{option}: the folder name is {len(os.fsencode(path.name))} bytes long; "
                "file systems allow 255"
            )
        if path.is_symlink():
            raise InvalidArgumentError(
                f"{option}: {self.given} is a symbolic link (to {os.readlink(path)}); give the "
                "folder itself"
            )
        cwd = Path.cwd().resolve()
        if cwd.is_relative_to(path.resolve()):
            how = "is" if cwd == path.resolve() else "holds"
            raise InvalidArgumentError(
                f"{option}: {self.given} {how} the current folder, which the run cannot replace; "
                "name a new folder, e.g. --out results"
            )
        check_clear_of_inputs(path, inputs, option)

    def _check_entries(self, overwrite: bool) -> None:
        """A folder or absent; without ``overwrite`` empty; with it, an earlier output's."""
        option, path = self.option, self.path
        try:
            is_dir = path.is_dir()
            if path.exists() and not is_dir:
                raise InvalidArgumentError(f"{option}: {self.given} exists and is not a folder")
            entries = sorted(p.name for p in path.iterdir()) if is_dir else []
            foreign = _foreign_entries(path) if entries and overwrite else []
        except OSError as exc:
            raise InvalidArgumentError(
                f"{option}: cannot read {self.given} ({exc.strerror or exc})"
            ) from None
        if entries and not overwrite:
            raise InvalidArgumentError(
                f"{option}: {self.given} already holds files ({_listing(entries)}); pass "
                "--overwrite to replace an earlier output as a whole, or choose another folder"
            )
        if foreign:
            raise InvalidArgumentError(
                f"{option}: {self.given} holds files no handeye run wrote ({_listing(foreign)}; "
                f"an earlier run lists what it wrote in {MARKER}); --overwrite replaces only an "
                "earlier output folder: move them, or choose another folder"
            )

    def __enter__(self) -> Path:
        return self.tmp

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()

    def commit(self) -> Path:
        """Record the files written, move the temporary folder into place (replacing an
        earlier folder) and release the lock; returns the destination."""
        old = None
        try:
            files = _written_files(self.tmp)
            (self.tmp / MARKER).write_text(json.dumps({"files": files}) + "\n", encoding="utf-8")
            if self.path.exists():
                old = _fresh_name(self.path, "old")
                old.mkdir()
                os.replace(self.path, old)  # onto an empty folder: allowed by POSIX rename
            os.replace(self.tmp, self.path)
        except OSError as exc:
            if old is not None and not self.path.exists():
                os.replace(old, self.path)
                old = None
            self.discard()
            raise InvalidArgumentError(
                f"{self.option}: cannot move the results into {self.given} ({exc.strerror or exc})"
            ) from None
        finally:
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
            self.lock.release()
        return self.path

    def discard(self) -> None:
        """Remove the temporary folder and everything in it; release the lock."""
        shutil.rmtree(self.tmp, ignore_errors=True)
        self.lock.release()


def _check_file(path: Path, option: str | None, overwrite: bool) -> None:
    """An output file that can be written: not a folder, in a writable folder, a name of at
    most 255 bytes, absent unless ``overwrite``."""
    name = option or str(path)
    if path.is_dir():
        raise InvalidArgumentError(f"{name}: {path} is a folder; give a file name")
    if len(os.fsencode(path.name)) > 255:
        raise InvalidArgumentError(f"{name}: the file name is longer than 255 bytes")
    if not path.parent.is_dir():
        raise InvalidArgumentError(f"{name}: folder {path.parent} does not exist")
    if not os.access(path.parent, os.W_OK):
        raise InvalidArgumentError(f"{name}: folder {path.parent} is not writable")
    if (path.exists() or path.is_symlink()) and not overwrite:
        if option is None:
            raise InvalidArgumentError(
                f"{path}: already exists (pass overwrite=True to replace it)"
            )
        raise InvalidArgumentError(
            f"{option}: {path} already exists; pass --overwrite to replace it, or choose "
            "another name"
        )


class OutputFiles:
    """Files written all at once: each staged beside its destination, placed at the end.

    Parameters
    ----------
    paths : sequence of (path, option or None)
        The destinations and the argument naming each in messages (None: the path itself).
    overwrite : bool
        Replace existing files (else an existing file is refused, before any work, and a file
        created meanwhile is not replaced: the placing is a hard link).
    inputs : sequence of (str, path)
        The run's inputs: no destination may be one, even with ``overwrite``.

    ``with OutputFiles(...) as staged:`` hands out the staged paths (absent; write each); on
    success every file is placed, else none (and those placed already are removed). No frames
    or units.

    Raises
    ------
    InvalidArgumentError
        A destination is a folder, in a missing or unwritable folder, named twice, an input, or
        exists and ``overwrite`` is False.
    """

    def __init__(
        self,
        paths: Sequence[tuple[str | Path, str | None]],
        overwrite: bool = False,
        inputs: Sequence[Input] = (),
    ) -> None:
        self.paths = [(Path(p), o) for p, o in paths]
        self.overwrite = overwrite
        seen: dict[Path, str] = {}
        for p, o in self.paths:
            _check_file(p, o, overwrite)
            check_clear_of_inputs(p, inputs, o or str(p))
            key = p.resolve()
            if key in seen:
                raise InvalidArgumentError(f"{o or p}: {p} is also {seen[key]}; give two files")
            seen[key] = o or str(p)
        # ".tmp": what a cleaner of stale temporary files (the detection cache's) recognises.
        self.staged = [_fresh_name(p, "partial", ".tmp") for p, _ in self.paths]

    def __enter__(self) -> list[Path]:
        return list(self.staged)

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        try:
            if exc_type is None:
                self.commit()
        finally:
            for tmp in self.staged:
                tmp.unlink(missing_ok=True)

    def commit(self) -> list[Path]:
        """Place every staged file; on a failure none stays placed. Returns the paths."""
        placed: list[Path] = []
        try:
            for tmp, (path, option) in zip(self.staged, self.paths, strict=True):
                _place(tmp, path, option, self.overwrite)
                placed.append(path)
        except BaseException:
            if not self.overwrite:
                for path in placed:
                    path.unlink(missing_ok=True)
            raise
        return [p for p, _ in self.paths]


def _place(tmp: Path, path: Path, option: str | None, overwrite: bool) -> None:
    """``tmp`` renamed onto ``path``; without ``overwrite`` by a hard link, which fails when
    ``path`` exists (a file system without hard links: renamed when ``path`` is absent)."""
    if overwrite:
        os.replace(tmp, path)
        return
    try:
        os.link(tmp, path, follow_symlinks=False)
    except FileExistsError:
        raise InvalidArgumentError(
            f"{option or path}: {path} was created by someone else while this run wrote it; "
            "nothing was written"
        ) from None
    except OSError:
        if path.exists() or path.is_symlink():
            raise
        os.replace(tmp, path)
    else:
        tmp.unlink()


@contextlib.contextmanager
def _one(path: Path, option: str | None, overwrite: bool) -> Iterator[Path]:
    with OutputFiles([(path, option)], overwrite) as (tmp,):
        yield tmp


def write_file(
    path: str | Path, data: str | bytes, overwrite: bool = False, option: str | None = None
) -> Path:
    """Write ``data`` (text as UTF-8) to ``path`` all at once through a file beside it; an
    existing file is replaced only with ``overwrite``. No frames or units.

    Raises
    ------
    InvalidArgumentError
        As :class:`OutputFiles`.
    """
    path = Path(path)
    raw = data.encode("utf-8") if isinstance(data, str) else data
    with _one(path, option, overwrite) as tmp, tmp.open("xb") as fh:
        fh.write(raw)
    return path
