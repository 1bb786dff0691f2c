"""Atomic file writes: a file is written whole or not at all.

Data goes to a temporary file in the target's folder, is flushed to disk, given the mode the file
would have had (the old file's, or 0o666 less the umask), and renamed over the target. An
interrupted write leaves the old file (or no file) in place, never a partial one.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import BinaryIO

from .errors import InputError


class AtomicFile:
    """A binary file that appears at ``path`` only on :meth:`commit` (streaming writes).

    ``abort()`` (or an exception inside a ``with`` block) removes the temporary file and leaves the
    target untouched. Raises :class:`InputError` when the folder is missing or not writable.
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        folder = self.path.parent if str(self.path.parent) else Path(".")
        if not folder.is_dir():
            raise InputError(f"cannot write {self.path}: folder {folder} does not exist")
        try:
            fd, self._tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".tmp", dir=folder)
        except OSError as exc:
            raise InputError(f"cannot write {self.path}: {exc.strerror or exc}") from exc
        self.file: BinaryIO = os.fdopen(fd, "wb")
        self._done = False

    def write(self, data: bytes) -> int:
        return self.file.write(data)

    def commit(self) -> Path:
        """Flush, fsync and rename into place; returns the path."""
        if self._done:
            return self.path
        try:
            self.file.flush()
            os.fchmod(self.file.fileno(), _mode_for(self.path))
            os.fsync(self.file.fileno())
            self.file.close()
            os.replace(self._tmp, self.path)
        except BaseException:
            self.abort()
            raise
        self._done = True
        return self.path

    def abort(self) -> None:
        """Drop what was written; the target is left as it was."""
        if self._done:
            return
        self._done = True
        try:
            self.file.close()
        finally:
            try:
                os.unlink(self._tmp)
            except OSError:
                pass

    def __enter__(self) -> "AtomicFile":
        return self

    def __exit__(self, exc_type, *exc) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.abort()


def _mode_for(target: Path) -> int:
    """The existing file's mode, or what a plain open() would give (0o666 less the umask)."""
    try:
        return target.stat().st_mode & 0o7777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (see the module docstring)."""
    with AtomicFile(path) as f:
        f.write(data)
    return f.path


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) atomically; see :func:`write_bytes_atomic`."""
    return write_bytes_atomic(path, text.encode("utf-8"))
