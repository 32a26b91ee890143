"""Atomic file replacement: a reader sees the old file or the new one, never half of one.

Every output file goes through :func:`atomic_open`: the content is written to a temporary
file in the destination's own folder (so that :func:`os.replace` is a rename within one
file system, which POSIX and Windows both make atomic), flushed and fsynced, and only then
renamed over the destination. If anything fails before the rename, the temporary file is
removed and the old file is left as it was. A destination that is a stream (a character
device such as ``/dev/stdout``, or a named pipe) is written into instead, never replaced;
a folder, a block device or a socket is refused.

The temporary file is named ``.<name>.<random>.tmp`` and, while it is being written, its
writer holds an ``flock`` on it. A process killed mid-write (``kill -9``) cannot remove
its file; the next sweep that takes the folder's lock does
(:func:`rotorstab.sweep.folder.remove_stale_temp_files`), skipping any file whose flock
is still held.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

try:
    import fcntl
except ImportError:  # not POSIX: no flock, stale files are told by their age alone
    fcntl = None  # type: ignore[assignment]

__all__ = ["atomic_open", "atomic_write_bytes", "atomic_write_text"]


def _default_mode() -> int:
    """Permission bits a plain ``open(path, "w")`` would give (0o666 less the umask)."""
    # mkstemp creates files 0o600; outputs are meant to be shared like any other file.
    # The umask can only be read by setting it, so set it back at once.
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "w", **kwargs: Any) -> Iterator[IO[Any]]:
    """Open a temporary file that replaces ``path`` when the ``with`` block ends cleanly.

    Parameters
    ----------
    path : str or PathLike
        Destination. Its folder must exist.
    mode : {"w", "wb"}
        Text or binary writing.
    **kwargs
        Passed to :func:`open` (e.g. ``encoding``, ``newline``).

    Yields
    ------
    file object
        Write the complete new content to it.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "a.txt"
    >>> with atomic_open(target) as f:
    ...     _ = f.write("hello")
    >>> target.read_text()
    'hello'
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open supports modes 'w' and 'wb', not {mode!r}")
    path = Path(path)
    if mode == "w":
        kwargs.setdefault("encoding", "utf-8")
    kind = _kind(path)
    if kind is not None and stat.S_ISDIR(kind):
        raise IsADirectoryError(errno.EISDIR, "a folder, not a file", str(path))
    if kind is not None and (stat.S_ISCHR(kind) or stat.S_ISFIFO(kind)):
        # A stream (/dev/stdout, /dev/null, a named pipe): written into, never replaced
        # (a rename over /dev/null would put a regular file in its place).
        with open(path, mode, **kwargs) as handle:
            yield handle
        return
    if kind is not None and not (stat.S_ISREG(kind) or stat.S_ISLNK(kind)):
        raise OSError(errno.EINVAL, "not a regular file (a device or socket)", str(path))
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    tmp = Path(tmp_name)
    if fcntl is not None:
        # Marks the file as live for remove_stale_temp_files until it is closed.
        with contextlib.suppress(OSError):
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    try:
        with open(fd, mode, **kwargs) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, _default_mode())
        os.replace(tmp, path)
    except BaseException as error:
        # BaseException: a Ctrl-C in the middle of a write must not leave a stray temp file.
        with contextlib.suppress(OSError):
            tmp.unlink()
        if isinstance(error, OSError) and error.filename is None:
            # A write to the open file (disk full) names no file: name the destination.
            raise OSError(error.errno, error.strerror or str(error), str(path)) from error
        raise


def _kind(path: Path) -> int | None:
    """``st_mode`` of what is at ``path`` (a link itself, not its target); None if nothing."""
    try:
        return os.lstat(path).st_mode
    except (FileNotFoundError, NotADirectoryError):
        return None


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; return the path."""
    with atomic_open(path, "w", newline="") as handle:
        handle.write(text)
    return Path(path)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; return the path."""
    with atomic_open(path, "wb") as handle:
        handle.write(data)
    return Path(path)
