"""The output folder of a sweep: checked before any work, locked while a run uses it.

:func:`prepare_output_dir` finds an unusable folder (a path through a file, no
permission, a full disk) before any work starts.

The lock file (``.lock``) holds the owner's pid, and the owner holds an exclusive
``flock`` on it for as long as it runs. A second run on the same folder while the
owner lives is refused; the lock of a process that no longer exists (its ``flock``
gone with it) is taken over, and the temporary output files such a process left are
removed (:func:`remove_stale_temp_files`).
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import stat
import time
from collections.abc import Callable
from pathlib import Path

from rotorstab.errors import RotorstabError

try:
    import fcntl
except ImportError:  # not POSIX: the lock falls back to the pid in the file
    fcntl = None  # type: ignore[assignment]

__all__ = [
    "LOCK_NAME",
    "TEMP_FILE_GRACE_S",
    "LockError",
    "RunLock",
    "SweepError",
    "prepare_output_dir",
    "remove_stale_temp_files",
]

LOCK_NAME = ".lock"
_O_CLOEXEC = getattr(os, "O_CLOEXEC", 0)
_O_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_O_NONBLOCK = getattr(os, "O_NONBLOCK", 0)
#: Size of the probe file :func:`prepare_output_dir` writes (about 8 journal records).
_PROBE_BYTES = 4096

# Indirections, so that tests can simulate an unwritable or full folder (the probe).
_os_open = os.open
_os_write = os.write
_os_fsync = os.fsync


class SweepError(RotorstabError):
    """A sweep cannot start or continue (its folder is locked or its journal unusable)."""


class LockError(SweepError):
    """Another live run holds the output folder's lock."""


# ----------------------------------------------------------------------------- folder
def prepare_output_dir(out_dir: str | os.PathLike[str]) -> Path:
    """Create the output folder if needed and check that files can be written in it.

    A probe file (a few KiB, written, fsynced and deleted) finds, before any work
    starts, the problems that would otherwise stop a sweep at its first result: a
    path through a regular file, a folder without write permission, a read-only or
    full file system.

    Parameters
    ----------
    out_dir : str or PathLike
        The output folder.

    Returns
    -------
    Path
        ``out_dir``.

    Raises
    ------
    OSError
        With ``filename`` set to the path concerned; ``NotADirectoryError`` when
        ``out_dir`` (or a parent) is a file.
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(errno.ENOTDIR, "output path is a file, not a folder", str(out))
    out.mkdir(parents=True, exist_ok=True)
    probe = out / f".probe-{os.getpid()}.tmp"
    try:
        fd = _os_open(probe, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        try:
            _write_all(fd, b"\n" * _PROBE_BYTES, _os_write)
            _os_fsync(fd)
        finally:
            os.close(fd)
    except OSError as exc:
        raise _with_filename(exc, out) from None
    finally:
        with contextlib.suppress(OSError):
            probe.unlink()
    return out


def _write_all(fd: int, data: bytes, write: Callable[[int, memoryview], int]) -> None:
    """Write every byte with ``write`` (``os.write`` may write fewer than asked).

    ``write`` is the caller's own indirection to ``os.write`` (this module's for the
    probe, :mod:`rotorstab.sweep.journal`'s for the journal), so that a test can fail
    the writes of one of them alone.
    """
    view = memoryview(data)
    while view:
        written = write(fd, view)
        if written <= 0:
            raise OSError(errno.EIO, "write made no progress")
        view = view[written:]


def _with_filename(exc: OSError, path: Path) -> OSError:
    """``exc`` with ``filename`` set (for a one-line message naming the file)."""
    if exc.filename:
        return exc
    return type(exc)(exc.errno, exc.strerror or str(exc), str(path))


# ----------------------------------------------------------------------------- lock
def _pid_alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    except OSError:
        return False
    return True


def _try_flock(fd: int) -> bool | None:
    """An exclusive, non-blocking ``flock`` on ``fd``: taken, refused, or None.

    None: the platform or file system has no ``flock`` (then only the pid is checked).
    """
    if fcntl is None:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    except OSError as exc:
        if exc.errno in (errno.EAGAIN, errno.EWOULDBLOCK, errno.EACCES):
            return False
        if exc.errno in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS, errno.EINVAL):
            return None
        raise
    return True


def _read_pid(fd: int) -> int | None:
    """The pid written in a lock file (None when empty or not a number)."""
    os.lseek(fd, 0, os.SEEK_SET)
    text = os.read(fd, 64).decode("ascii", errors="replace").strip()
    try:
        return int(text.split()[0])
    except (ValueError, IndexError):
        return None


class RunLock:
    """Exclusive use of an output folder by one live run.

    Parameters
    ----------
    out_dir : Path
        The folder; the lock is ``out_dir/.lock``, holding the owner's pid.

    Notes
    -----
    The owner holds an exclusive ``flock`` on ``.lock`` for as long as it holds the
    lock; the kernel drops it when the process ends, however it ends (``kill -9``
    included), so among processes that try at once exactly one wins and a dead run's
    lock is simply taken over — no pid is guessed at. The pid written in the file
    names the owner in the refusal; a ``.lock`` that nobody holds is free, whatever
    process now carries the pid in it (pids are reused). A second lock in this very
    process is refused (another sweep in it may hold the folder). Where ``flock`` is
    missing (the platform or file system), a live pid in the file refuses. Taking the
    lock removes the stale temporary files that a killed run left in the folder
    (:func:`remove_stale_temp_files`). On a shared file system with several hosts,
    ``flock`` may not be shared between them; delete a stale ``.lock`` by hand there.
    """

    def __init__(self, out_dir: Path) -> None:
        self.path = Path(out_dir) / LOCK_NAME
        self.held = False
        self._fd: int | None = None

    def __enter__(self) -> RunLock:
        self.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()

    def acquire(self) -> None:
        """Take the lock, or raise :class:`LockError` naming the live owner."""
        if self.held:
            self._refuse(f"process {os.getpid()} (this lock is held already)")
        for _ in range(100):
            fd = self._open()
            try:
                if self._take(fd):
                    self._fd, self.held = fd, True
                    break
            except BaseException:
                os.close(fd)
                raise
            os.close(fd)  # the file was replaced or removed meanwhile: try again
        else:
            self._refuse("another process (the lock changed hands while being taken)")
        with contextlib.suppress(OSError):
            remove_stale_temp_files(self.path.parent)

    def _open(self) -> int:
        """Open (or create) ``.lock``: a regular file, never through a symbolic link.

        A planted link would have this run truncate and write its pid into whatever
        the link names (any file, for a run as root); a FIFO or a device cannot hold
        a lock.
        """
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | _O_CLOEXEC | _O_NOFOLLOW, 0o644)
        except OSError as error:
            if error.errno == errno.ELOOP or self.path.is_symlink():
                raise LockError(
                    f"{self.path} is a symbolic link; allowed: a regular lock file "
                    "(remove the link)"
                ) from None
            raise
        kind = os.fstat(fd).st_mode
        if not stat.S_ISREG(kind):
            os.close(fd)
            what = "a FIFO" if stat.S_ISFIFO(kind) else "not a regular file"
            raise LockError(f"{self.path} is {what}; allowed: a regular lock file (remove it)")
        return fd

    def _take(self, fd: int) -> bool:
        """Lock the open ``.lock``; False when it is no longer the file at the path."""
        locked = _try_flock(fd)
        if locked is False:
            self._refuse(self._holder())
        # A releasing owner unlinks the file while it still holds the flock: we may
        # have locked that unlinked file, then another run may have made a new one.
        try:
            here = os.stat(self.path)
        except FileNotFoundError:
            return False
        mine = os.fstat(fd)
        if (here.st_dev, here.st_ino) != (mine.st_dev, mine.st_ino):
            return False
        if locked is None:
            # No flock here (the platform or file system lacks it): the pid in the file
            # is all there is to go by, and a live one is taken for the owner.
            owner = _read_pid(fd)
            if owner is not None and _pid_alive(owner):
                self._refuse(f"process {owner}")
        # With the flock taken, the pid in the file is history: the kernel dropped the
        # flock of the run that wrote it, so that run is gone, whatever process may
        # carry its pid now (pids are reused, within minutes on a busy machine).
        os.ftruncate(fd, 0)
        os.lseek(fd, 0, os.SEEK_SET)
        me = f"{os.getpid()}\n".encode()
        if os.write(fd, me) != len(me):  # a few bytes: short only on a full disk
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self.path))
        os.fsync(fd)
        return True

    def _holder(self) -> str:
        """Who holds the flock: the pid in the file once the holder has written it."""
        deadline = time.monotonic() + 1.0
        while True:
            with contextlib.suppress(OSError):
                fd = os.open(self.path, os.O_RDONLY | _O_CLOEXEC | _O_NOFOLLOW)
                try:
                    owner = _read_pid(fd)
                finally:
                    os.close(fd)
                if owner is not None and _pid_alive(owner):
                    return f"process {owner}"
            if time.monotonic() > deadline:
                return "another process"
            time.sleep(0.02)  # the new holder has not written its pid yet

    def _refuse(self, owner: str) -> None:
        raise LockError(
            f"{self.path.parent} is in use by {owner} (lock file {self.path}); wait for "
            "that run to finish, choose another --out, or delete the lock file if no "
            "run is active"
        )

    def release(self) -> None:
        """Remove the lock file (still locked, if it is still ours), then unlock."""
        if not self.held:
            return
        self.held = False
        fd, self._fd = self._fd, None
        if fd is None:
            return
        try:
            with contextlib.suppress(OSError):
                here, mine = os.stat(self.path), os.fstat(fd)
                if (here.st_dev, here.st_ino) == (mine.st_dev, mine.st_ino):
                    self.path.unlink()
        finally:
            os.close(fd)  # drops the flock


#: Names :func:`rotorstab.output.atomic.atomic_open` gives its temporary files:
#: ``.<name>.<8 random characters of tempfile>.tmp``.
_TEMP_FILE = re.compile(r"\.(?P<name>.+)\.[a-z0-9_]{8}\.tmp", re.ASCII)
#: A temporary file modified this recently is left alone (it may be being created).
TEMP_FILE_GRACE_S = 10.0


def remove_stale_temp_files(out_dir: str | os.PathLike[str]) -> list[Path]:
    """Delete the temporary output files a killed run left in ``out_dir``.

    Call it holding the folder's :class:`RunLock` (which does). Only regular files
    directly in ``out_dir`` named like :func:`~rotorstab.output.atomic.atomic_open`'s
    temporary files (``.<name>.<random>.tmp``) are removed, and only when no process
    holds their ``flock`` (a live writer does; the kernel drops it when the writer dies)
    and they were not modified in the last :data:`TEMP_FILE_GRACE_S` seconds. Files
    that cannot be examined or removed are skipped.

    Returns
    -------
    list of Path
        The files removed.
    """
    removed = []
    now = time.time()
    folder = Path(out_dir)
    with os.scandir(folder) as entries:
        candidates = [e.name for e in entries if _TEMP_FILE.fullmatch(e.name)]
    for name in candidates:
        path = folder / name
        with contextlib.suppress(OSError):
            if not stat.S_ISREG(os.lstat(path).st_mode):
                continue  # never open a fifo, device or link that happens to match
            fd = os.open(path, os.O_RDONLY | _O_CLOEXEC | _O_NOFOLLOW | _O_NONBLOCK)
            try:
                info = os.fstat(fd)
                if not stat.S_ISREG(info.st_mode) or now - info.st_mtime < TEMP_FILE_GRACE_S:
                    continue
                if _try_flock(fd) is False:
                    continue  # a live writer
                here = os.lstat(path)
                if (here.st_dev, here.st_ino) == (info.st_dev, info.st_ino):
                    path.unlink()
                    removed.append(path)
            finally:
                os.close(fd)
    return removed
