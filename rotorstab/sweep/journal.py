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

The lock file holds the owner's pid. A second run on the same folder while the owner
lives is refused; the lock of a process that no longer exists is taken over.
"""

from __future__ import annotations

import contextlib
import json
import os
import time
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
]

JOURNAL_NAME = "journal.jsonl"
LOCK_NAME = ".lock"
JOURNAL_FORMAT = "rotorstab-journal"
JOURNAL_VERSION = 1
#: A lock file without a readable pid younger than this is taken to be being written.
_LOCK_GRACE_S = 10.0


class SweepError(RotorstabError):
    """A sweep cannot start or continue (its folder is locked or its journal unusable)."""


class LockError(SweepError):
    """Another live run holds the output folder's lock."""


class JournalError(SweepError):
    """The journal belongs to another case or is damaged beyond a torn last line."""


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
        path = Path(out_dir) / JOURNAL_NAME
        entries: list[dict[str, Any]] = []
        torn = False
        data = path.read_bytes() if path.exists() else b""
        good, lines, torn = _good_prefix(data, path)
        if lines:
            _check_header(lines[0], digest, path)
            entries = lines[1:]
        if good < len(data):
            # Cut the torn tail so that appends start on a fresh line.
            with path.open("r+b") as fh:
                fh.truncate(good)
                fh.flush()
                os.fsync(fh.fileno())
        handle = path.open("ab")
        journal = cls(path, handle, torn)
        if not lines:
            first = {
                "format": JOURNAL_FORMAT,
                "version": JOURNAL_VERSION,
                "digest": digest,
                **header,
            }
            journal._write([first])
            journal.sync()
        return journal, entries

    def append(self, entries: list[dict[str, Any]]) -> None:
        """Append entries (one JSON line each) and flush them to the OS."""
        self._write(entries)

    def _write(self, records: list[dict[str, Any]]) -> None:
        if self._handle is None:
            raise JournalError(f"{self.path} is closed")
        # One write per batch: a kill tears at most the last line.
        blob = b"".join(
            json.dumps(r, separators=(",", ":"), allow_nan=False).encode() + b"\n" for r in records
        )
        self._handle.write(blob)
        self._handle.flush()

    def sync(self) -> None:
        """Flush and fsync, so that what was appended survives a crash."""
        if self._handle is not None:
            self._handle.flush()
            os.fsync(self._handle.fileno())

    def close(self) -> None:
        """Sync and close (idempotent)."""
        if self._handle is not None:
            try:
                self.sync()
            finally:
                self._handle.close()
                self._handle = None


def _good_prefix(data: bytes, path: Path) -> tuple[int, list[dict[str, Any]], bool]:
    """Length of the intact part of the journal, its parsed lines, and whether a tail was torn."""
    good = data.rfind(b"\n") + 1  # everything after the last newline is torn
    torn = good < len(data)
    raw = data[:good].split(b"\n")[:-1]
    lines: list[dict[str, Any]] = []
    offset = 0
    for number, line in enumerate(raw, start=1):
        try:
            record = json.loads(line)
            if not isinstance(record, dict):
                raise ValueError("not an object")
        except ValueError:
            if number == len(raw):
                # A complete but garbled last line: a torn write that happened to end
                # in a newline. Drop it like a torn tail.
                return offset, lines, True
            raise JournalError(
                f"{path}:{number}: not a journal line; move the folder aside or delete it "
                "to start over"
            ) from None
        lines.append(record)
        offset += len(line) + 1
    return good, lines, torn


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
