"""Atomic file writes: a file is written whole or not at all.

Data goes to a temporary file in the target's folder, is flushed to disk, given the mode the file
would have had (the old file's, or 0o666 less the umask), and renamed over the target. An
interrupted write leaves the old file (or no file) in place, never a partial one. On Linux the
temporary file is anonymous (O_TMPFILE) until the commit, so even a SIGKILL mid-write leaves
nothing behind; elsewhere a named hidden temporary file is used and removed on failure.
"""

from __future__ import annotations

import errno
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
        self._folder = folder
        self._tmp: str | None = None  # a named temporary file (fallback without O_TMPFILE)
        try:
            fd = _anonymous_file(folder)
            if fd is None:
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
            if self._tmp is None:  # give the anonymous file a name, then rename it over the target
                try:
                    self._tmp = _link_anonymous(self.file.fileno(), self._folder, self.path.name)
                except OSError:  # linking through /proc refused here: copy into a named file
                    self._tmp = _copy_anonymous(self.file.fileno(), self._folder, self.path.name)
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
            if self._tmp is not None:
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


def _anonymous_file(folder: Path) -> int | None:
    """An unnamed file in ``folder`` (Linux O_TMPFILE), or None where that is not supported."""
    flag = getattr(os, "O_TMPFILE", None)
    if flag is None or not os.path.isdir("/proc/self/fd"):
        return None
    try:
        return os.open(folder, flag | os.O_RDWR, 0o600)
    except OSError as exc:
        if exc.errno in (errno.EOPNOTSUPP, errno.EISDIR, errno.EINVAL, errno.ENOENT):
            return None  # the filesystem or kernel has no O_TMPFILE
        raise


def _link_anonymous(fd: int, folder: Path, name: str) -> str:
    """Give the O_TMPFILE ``fd`` a fresh hidden name in ``folder``; returns that path."""
    dir_fd = os.open(folder, os.O_RDONLY)
    try:
        for _ in range(100):
            tmp_name = f".{name}.{os.urandom(6).hex()}.tmp"
            try:
                # linkat(AT_SYMLINK_FOLLOW) through /proc: CPython only uses linkat with a dir fd
                os.link(f"/proc/self/fd/{fd}", tmp_name, dst_dir_fd=dir_fd, follow_symlinks=True)
                return str(folder / tmp_name)
            except FileExistsError:
                continue
        raise FileExistsError(f"no free temporary name for {name} in {folder}")
    finally:
        os.close(dir_fd)


def _copy_anonymous(fd: int, folder: Path, name: str) -> str:
    """Copy the anonymous file ``fd`` into a new hidden named file in ``folder``; returns its path."""
    out_fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=folder)
    try:
        offset = 0
        while True:
            chunk = os.pread(fd, 1 << 20, offset)
            if not chunk:
                break
            os.write(out_fd, chunk)
            offset += len(chunk)
        os.fchmod(out_fd, os.fstat(fd).st_mode & 0o7777)
        os.fsync(out_fd)
    except BaseException:
        os.close(out_fd)
        os.unlink(tmp)
        raise
    os.close(out_fd)
    return tmp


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
