"""The resumable record of a sweep (``journal.jsonl``) and the run lock (``.lock``).

Journal format (JSON Lines, UTF-8)::

    {"format": "rotorstab-journal", "version": 1, "digest": "<case digest>", "points": N, ...}
    {"index": 17, "row": {...}, "exponents": [[real, imag, modulus], ...]}
    ...

The first line is the header; it carries the digest of the results-relevant part of
the case (:meth:`~rotorstab.sweep.case.Case.digest`). Every later line is one finished
grid point, appended and flushed as results arrive (and ``fsync``-ed per batch). A run
killed mid-write leaves at most one torn last line: it is detected (no final newline,
or not JSON) and cut off, so rerunning computes exactly the points that are missing.
A journal with another digest belongs to another case and is refused, never mixed.

A failed write (disk full, I/O error) is undone: the journal is cut back to its last
complete line, the journal refuses further appends, and the :class:`OSError` (naming
the journal) goes to the caller. Everything appended before stays, so rerunning after
freeing space resumes. :func:`prepare_output_dir` finds an unusable folder (a path
through a file, no permission, a full disk) before any work starts.

The lock file holds the owner's pid. A second run on the same folder while the owner
lives is refused; the lock of a process that no longer exists is taken over.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, BinaryIO

from rotorstab.errors import RotorstabError

__all__ = [
    "JOURNAL_FORMAT",
    "JOURNAL_NAME",
    "JOURNAL_VERSION",
    "LOCK_NAME",
    "Journal",
    "JournalError",
    "LockError",
    "RunLock",
    "SweepError",
    "prepare_output_dir",
]

JOURNAL_NAME = "journal.jsonl"
LOCK_NAME = ".lock"
JOURNAL_FORMAT = "rotorstab-journal"
JOURNAL_VERSION = 1
#: A lock file without a readable pid younger than this is taken to be being written.
_LOCK_GRACE_S = 10.0
#: Size of the probe file :func:`prepare_output_dir` writes (about 8 journal lines).
_PROBE_BYTES = 4096

# Indirections, so that tests can simulate a full disk for the journal alone.
_os_open = os.open
_os_write = os.write
_os_fsync = os.fsync


class SweepError(RotorstabError):
    """A sweep cannot start or continue (its folder is locked or its journal unusable)."""


class LockError(SweepError):
    """Another live run holds the output folder's lock."""


class JournalError(SweepError):
    """The journal belongs to another case or is damaged beyond a torn last line."""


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
            _write_all(fd, b"\n" * _PROBE_BYTES)
            _os_fsync(fd)
        finally:
            os.close(fd)
    except OSError as exc:
        raise _with_filename(exc, out) from None
    finally:
        with contextlib.suppress(OSError):
            probe.unlink()
    return out


def _write_all(fd: int, data: bytes) -> None:
    """Write every byte (``os.write`` may write fewer than asked)."""
    view = memoryview(data)
    while view:
        written = _os_write(fd, view)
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


class RunLock:
    """Exclusive use of an output folder by one live run.

    Parameters
    ----------
    out_dir : Path
        The folder; the lock is ``out_dir/.lock``, holding the owner's pid.

    Notes
    -----
    The lock is refused while its pid is alive — including the pid of this very
    process, since another sweep in the same process may hold it. A lock whose pid no
    longer exists is stale and taken over. On a shared file system with several hosts
    the pid test is not meaningful; delete a stale ``.lock`` by hand there.
    """

    def __init__(self, out_dir: Path) -> None:
        self.path = Path(out_dir) / LOCK_NAME
        self.held = False

    def __enter__(self) -> RunLock:
        self.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()

    def acquire(self) -> None:
        """Take the lock, or raise :class:`LockError` naming the live owner."""
        me = str(os.getpid()).encode()
        for _ in range(3):
            try:
                fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
            except FileExistsError:
                pass
            else:
                with os.fdopen(fd, "wb") as fh:
                    fh.write(me + b"\n")
                    fh.flush()
                    os.fsync(fh.fileno())
                self.held = True
                return
            owner = self._owner()
            if owner is None:
                continue  # vanished between the two calls: try again
            if owner == "unreadable":
                self._refuse("an unreadable lock file that is still being written")
            if _pid_alive(owner):
                self._refuse(f"process {owner}")
            # Stale: replace atomically, then check that we, not a rival, won.
            tmp = self.path.with_name(f"{LOCK_NAME}.{os.getpid()}.tmp")
            tmp.write_bytes(me + b"\n")
            os.replace(tmp, self.path)
            if self._owner() == os.getpid():
                self.held = True
                return
        self._refuse("another process (the lock changed hands while being taken)")

    def _owner(self) -> int | str | None:
        try:
            text = self.path.read_text(encoding="ascii", errors="replace").strip()
            age = time.time() - self.path.stat().st_mtime
        except FileNotFoundError:
            return None
        try:
            return int(text.split()[0])
        except (ValueError, IndexError):
            # Empty or garbage: fresh → someone is writing it; old → treat as dead.
            return "unreadable" if age < _LOCK_GRACE_S else -1

    def _refuse(self, owner: str) -> None:
        raise LockError(
            f"{self.path.parent} is in use by {owner} (lock file {self.path}); wait for "
            "that run to finish, choose another --out, or delete the lock file if no "
            "run is active"
        )

    def release(self) -> None:
        """Remove the lock if this process still owns it."""
        if not self.held:
            return
        self.held = False
        with contextlib.suppress(OSError):
            if self._owner() == os.getpid():
                self.path.unlink()


# ----------------------------------------------------------------------------- journal
class Journal:
    """Append-only record of finished points of one case in one output folder.

    Open with :meth:`open`, which also reads back what an earlier run finished.

    Attributes
    ----------
    path : Path
        ``out_dir/journal.jsonl``.
    dropped_torn_line : bool
        Whether a torn last line (from a killed run) was cut off on opening.
    """

    def __init__(self, path: Path, handle: BinaryIO, dropped_torn_line: bool) -> None:
        self.path = path
        self._handle: BinaryIO | None = handle
        self.dropped_torn_line = dropped_torn_line
        #: Length of the complete lines on disk; a failed write is cut back to it.
        self._size = os.fstat(handle.fileno()).st_size
        self._failed = False

    @classmethod
    def open(
        cls, out_dir: Path, digest: str, header: dict[str, Any]
    ) -> tuple[Journal, list[dict[str, Any]]]:
        """Open (or create) the journal of a case and read its finished entries.

        Parameters
        ----------
        out_dir : Path
            The output folder (must exist).
        digest : str
            The case's digest; an existing journal must carry the same.
        header : dict
            Extra header fields for a new journal (e.g. the number of points and the
            results-relevant part of the case, for a human reader).

        Returns
        -------
        journal : Journal
        entries : list of dict
            The finished entries, in file order.

        Raises
        ------
        JournalError
            The journal belongs to another case, or a line other than the last is not
            a journal entry.
        """
        entries: list[dict[str, Any]] = []
        journal = cls.open_streaming(
            out_dir, digest, header, lambda entry, _: entries.append(entry)
        )
        return journal, entries

    @classmethod
    def open_streaming(
        cls,
        out_dir: Path,
        digest: str,
        header: dict[str, Any],
        on_entry: Callable[[dict[str, Any], int], None],
    ) -> Journal:
        """Like :meth:`open`, handing each finished entry to ``on_entry`` as it is read.

        ``on_entry(entry, offset)`` gets every entry in file order with the byte offset
        of its line, so that a sweep of 10⁶ points never holds its journal in memory.
        """
        path = Path(out_dir) / JOURNAL_NAME
        size = path.stat().st_size if path.exists() else 0
        good, torn = _scan(path, digest, on_entry) if size else (0, False)
        if good < size:
            # Cut the torn tail so that appends start on a fresh line.
            with path.open("r+b") as fh:
                fh.truncate(good)
                fh.flush()
                os.fsync(fh.fileno())
        # Unbuffered: every byte is either on its way to the disk or reported as failed.
        journal = cls(path, path.open("ab", buffering=0), torn)
        if good == 0:
            first = {
                "format": JOURNAL_FORMAT,
                "version": JOURNAL_VERSION,
                "digest": digest,
                **header,
            }
            try:
                journal._write([first])
                journal.sync()
            except BaseException:
                journal.close()
                raise
        return journal

    def append(self, entries: list[dict[str, Any]]) -> list[int]:
        """Append entries (one JSON line each) and flush them to the OS.

        Returns the byte offset of each entry's line in the file (for reading an
        entry back by seeking, see :mod:`rotorstab.sweep.store`).
        """
        return self._write(entries)

    def _write(self, records: list[dict[str, Any]]) -> list[int]:
        if self._handle is None:
            raise JournalError(f"{self.path} is closed")
        if self._failed:
            raise JournalError(
                f"{self.path}: an earlier write failed; rerun the same command to resume"
            )
        # One write per batch: a kill tears at most the last line.
        lines = [
            json.dumps(r, separators=(",", ":"), allow_nan=False).encode() + b"\n" for r in records
        ]
        blob = b"".join(lines)
        fd = self._handle.fileno()
        try:
            _write_all(fd, blob)
        except OSError as exc:
            # Disk full or an I/O error: cut the partial batch off, so that the file
            # ends with a complete line, and refuse further appends.
            self._failed = True
            with contextlib.suppress(OSError):
                os.ftruncate(fd, self._size)
            raise _with_filename(exc, self.path) from None
        offsets = []
        for line in lines:
            offsets.append(self._size)
            self._size += len(line)
        return offsets

    def sync(self) -> None:
        """Fsync, so that what was appended survives a crash (writes are unbuffered)."""
        if self._handle is not None:
            try:
                _os_fsync(self._handle.fileno())
            except OSError as exc:
                self._failed = True
                raise _with_filename(exc, self.path) from None

    def close(self) -> None:
        """Sync and close (idempotent).

        After a failed write or sync the file is closed without raising again: the
        caller already has that error.
        """
        if self._handle is not None:
            failed_before = self._failed
            try:
                self.sync()
            except OSError:
                if not failed_before:
                    raise
            finally:
                self._handle.close()
                self._handle = None


def _scan(path: Path, digest: str, on_entry: Callable[[dict, int], None]) -> tuple[int, bool]:
    """Length of the intact part of the journal and whether a tail was torn."""
    offset = good = 0
    bad_line: int | None = None
    with path.open("rb") as fh:
        for number, line in enumerate(fh, start=1):
            if not line.endswith(b"\n"):
                return good, True  # a torn last line
            if bad_line is not None:
                raise JournalError(
                    f"{path}:{bad_line}: not a journal line; move the folder aside or delete "
                    "it to start over"
                )
            try:
                record = json.loads(line)
                if not isinstance(record, dict):
                    raise ValueError("not an object")
            except ValueError:
                # Garbled: fatal unless it is the last line (a torn write ending in "\n").
                bad_line = number
                offset += len(line)
                continue
            if number == 1:
                _check_header(record, digest, path)
            else:
                on_entry(record, offset)
            offset += len(line)
            good = offset
    return good, bad_line is not None


def _check_header(header: dict[str, Any], digest: str, path: Path) -> None:
    if header.get("format") != JOURNAL_FORMAT or header.get("version") != JOURNAL_VERSION:
        raise JournalError(
            f"{path} is not a rotorstab journal (version {JOURNAL_VERSION}); choose another "
            "--out or delete the folder"
        )
    if header.get("digest") != digest:
        raise JournalError(
            f"{path} belongs to a different case (digest {str(header.get('digest'))[:12]}, "
            f"this case {digest[:12]}); choose another --out or delete the folder to start over"
        )
