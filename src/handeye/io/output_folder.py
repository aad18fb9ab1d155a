"""An output folder written all at once: every file of a run, or none.

:class:`OutputFolder` checks the destination before any work (it is a folder or absent; it holds
no earlier files unless ``overwrite``; its parent is writable), creates a temporary folder beside
it, hands that folder out for writing, and on success renames it into place (the earlier folder,
if any, is moved aside first and removed after, so it is replaced as a whole: no file of an
earlier run survives). On any failure, an interrupt included, the temporary folder is removed
and the destination is left as it was.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from types import TracebackType

from handeye.errors import InvalidArgumentError

__all__ = ["OutputFolder"]

#: Longest prefix of the destination's name used in the temporary folder's name (a file name may
#: hold 255 bytes on common file systems; the suffix adds about 20).
_PREFIX_CHARS = 100


class OutputFolder:
    """A destination folder written through a temporary folder beside it.

    Parameters
    ----------
    path : str or Path
        The destination folder. It may be absent (its parents are created), an empty folder, or,
        with ``overwrite``, a folder of an earlier run, which is replaced as a whole.
    overwrite : bool
        Allow replacing a folder that holds files.
    option : str
        The name of the argument in messages (``"--out"``).

    Raises
    ------
    InvalidArgumentError
        ``path`` exists and is not a folder; it holds files and ``overwrite`` is False; its
        parent cannot be created or written (the message names the system's reason).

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

    def __init__(self, path: str | Path, overwrite: bool = False, option: str = "--out") -> None:
        self.path = Path(path)
        self.option = option
        if len(os.fsencode(self.path.name)) > 255:
            raise InvalidArgumentError(
                f"{option}: the folder name is {len(os.fsencode(self.path.name))} bytes long; "
                "file systems allow 255"
            )
        try:
            entries = sorted(p.name for p in self.path.iterdir()) if self.path.is_dir() else []
            is_file = self.path.exists() and not self.path.is_dir()
        except OSError as exc:
            raise InvalidArgumentError(
                f"{option}: cannot read {self.path} ({exc.strerror or exc})"
            ) from None
        if is_file:
            raise InvalidArgumentError(f"{option}: {self.path} exists and is not a folder")
        if entries and not overwrite:
            shown = ", ".join(entries[:5]) + (", ..." if len(entries) > 5 else "")
            raise InvalidArgumentError(
                f"{option}: {self.path} already holds files ({shown}); pass --overwrite to "
                "replace them as a whole, or choose another folder"
            )
        prefix = f".{self.path.name[:_PREFIX_CHARS]}.partial-"
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.tmp = Path(tempfile.mkdtemp(prefix=prefix, dir=self.path.parent))
        except OSError as exc:
            raise InvalidArgumentError(
                f"{option}: cannot write {self.path} ({exc.strerror or exc}); choose a writable "
                "folder"
            ) from None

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
        """Move the temporary folder into place (replacing an earlier folder); returns it."""
        old = None
        try:
            if self.path.exists():
                old = Path(tempfile.mkdtemp(prefix=f".{self.path.name[:_PREFIX_CHARS]}.old-",
                                            dir=self.path.parent))  # fmt: skip
                os.replace(self.path, old)  # onto an empty folder: allowed by POSIX rename
            os.replace(self.tmp, self.path)
        except OSError as exc:
            if old is not None and not self.path.exists():
                os.replace(old, self.path)
                old = None
            self.discard()
            raise InvalidArgumentError(
                f"{self.option}: cannot move the results into {self.path} ({exc.strerror or exc})"
            ) from None
        finally:
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
        return self.path

    def discard(self) -> None:
        """Remove the temporary folder and everything in it."""
        shutil.rmtree(self.tmp, ignore_errors=True)
