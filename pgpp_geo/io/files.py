"""Files the package reads and writes: regular files only, whole files replaced atomically.

Reading: :func:`read_regular_file` refuses a FIFO, a device or a socket before reading, so
``pgpp world check`` on a named pipe fails at once instead of waiting forever.

Writing: :func:`atomic_write_bytes` writes a temporary file in the target's folder, flushes
it to disk and renames it over the target, so a reader (or a crash) sees the old file or the
new one, never a torn one.
"""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path

__all__ = ["NotARegularFile", "atomic_write_bytes", "atomic_write_text", "read_regular_file"]


class NotARegularFile(OSError):
    """A path that names a FIFO, a device or a socket: reading it could block or never end."""

    def __init__(self, path: str | os.PathLike[str], kind: str) -> None:
        super().__init__(f"{path}: is {kind}, not a regular file")
        self.kind = kind


def _kind_of(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def read_regular_file(path: str | os.PathLike[str]) -> bytes:
    """The bytes of ``path``, refusing anything but a regular file without blocking.

    The file is opened non-blocking (a FIFO with no writer would block an ordinary open
    forever) and checked with ``fstat`` on the open descriptor, so it cannot be swapped
    between the check and the read.

    Raises
    ------
    IsADirectoryError, NotARegularFile, OSError
    """
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    try:
        mode = os.fstat(fd).st_mode
        if stat.S_ISDIR(mode):
            raise IsADirectoryError(21, "Is a directory", str(path))
        if not stat.S_ISREG(mode):
            raise NotARegularFile(path, _kind_of(mode))
        with os.fdopen(fd, "rb", closefd=True) as f:
            fd = -1
            return f.read()
    finally:
        if fd >= 0:
            os.close(fd)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Replace ``path`` with ``data`` in one rename (a temporary file in the same folder)."""
    target = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """:func:`atomic_write_bytes` of ``text`` in UTF-8."""
    atomic_write_bytes(path, text.encode("utf-8"))


def _umask() -> int:
    # The process umask, read without changing it for long (os.umask sets and returns it).
    mask = os.umask(0o022)
    os.umask(mask)
    return mask
