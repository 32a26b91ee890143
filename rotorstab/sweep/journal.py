"""The resumable record of a sweep: the journal (``journal.bin``) of its finished points.

Journal format (binary records, :mod:`rotorstab.sweep.records`): a header record
(JSON: ``{"format": "rotorstab-journal", "version": 2, "digest": "<case digest>",
"build": "<build_identity()>", "points": N, ...}``), then one record per finished
grid point (its row and exponents: the floats as their 8 bytes, the rest as a short
JSON list), each with its length and CRC-32. Records are appended and flushed as
results arrive (and ``fsync``-ed per batch).

The header carries the digest of the results-relevant part of the case
(:meth:`~rotorstab.sweep.case.Case.digest`). A run killed mid-write leaves at most one
torn last record: it is detected (cut short, a zero-filled tail, or its CRC fails) and
cut off, so rerunning computes exactly the points that are missing. A damaged record
before the last is refused, never skipped. A journal with another digest belongs to
another case and is refused, never mixed; so is one begun by another build
(:func:`build_identity`: rotorstab's sources, numpy and scipy), whose numbers may differ
in the last digits, and the JSON-lines journal of rotorstab before version 2 of the
format (``journal.jsonl``), which this version does not read.

A failed write (disk full, I/O error) is undone: the journal is cut back to its last
complete record, the journal refuses further appends, and the :class:`OSError` (naming
the journal) goes to the caller. Everything appended before stays, so rerunning after
freeing space resumes.

The output folder itself (its check before any work, its run lock ``.lock``, the
clean-up of a killed run's temporary files) is :mod:`rotorstab.sweep.folder`'s; its
names are re-exported here, where the journal's importers have always found them.
"""

from __future__ import annotations

import contextlib
import errno
import functools
import hashlib
import importlib.metadata
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, BinaryIO

from rotorstab.sweep import records
from rotorstab.sweep.folder import (
    LOCK_NAME,
    LockError,
    RunLock,
    SweepError,
    _with_filename,
    _write_all,
    prepare_output_dir,
    remove_stale_temp_files,
)
from rotorstab.sweep.folder import TEMP_FILE_GRACE_S as TEMP_FILE_GRACE_S  # (not in __all__)

try:
    import fcntl
except ImportError:  # not POSIX: opening a journal is not serialized
    fcntl = None  # type: ignore[assignment]

__all__ = [
    "JOURNAL_FORMAT",
    "JOURNAL_NAME",
    "JOURNAL_VERSION",
    "LEGACY_JOURNAL_NAME",
    "LOCK_NAME",
    "Journal",
    "JournalError",
    "LockError",
    "RunLock",
    "SweepError",
    "prepare_output_dir",
    "read_header",
    "remove_stale_temp_files",
]

JOURNAL_NAME = "journal.bin"
#: The JSON-lines journal of format version 1 (refused, see :meth:`Journal.open`).
LEGACY_JOURNAL_NAME = "journal.jsonl"
JOURNAL_FORMAT = "rotorstab-journal"
JOURNAL_VERSION = 2

# Indirections, so that tests can simulate a full disk for the journal alone.
_os_write = os.write
_os_fsync = os.fsync


class JournalError(SweepError):
    """The journal belongs to another case or is damaged beyond a torn last record."""


# ----------------------------------------------------------------------------- journal
@contextlib.contextmanager
def _flocked(handle: BinaryIO) -> Any:
    """Hold an exclusive ``flock`` on an open file (waiting for it) while the block runs.

    The flock goes when the file is closed (also inside the block).
    """
    if fcntl is None:
        yield
        return
    try:
        fcntl.flock(handle.fileno(), fcntl.LOCK_EX)
    except OSError as exc:
        if exc.errno not in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS, errno.EINVAL):
            raise
        yield  # no flock on this file system
        return
    try:
        yield
    finally:
        if not handle.closed:  # (never unlock a descriptor number reused meanwhile)
            fcntl.flock(handle.fileno(), fcntl.LOCK_UN)


class Journal:
    """Append-only record of finished points of one case in one output folder.

    Open with :meth:`open`, which also reads back what an earlier run finished.

    Attributes
    ----------
    path : Path
        ``out_dir/journal.bin``.
    dropped_torn_line : bool
        Whether a torn last record (from a killed run) was cut off on opening.
    """

    def __init__(self, path: Path, handle: BinaryIO, dropped_torn_line: bool) -> None:
        self.path = path
        self._handle: BinaryIO | None = handle
        self.dropped_torn_line = dropped_torn_line
        #: Length of the complete records on disk; a failed write is cut back to it.
        status = os.fstat(handle.fileno())
        self._size = status.st_size
        #: (device, inode) of the file: the journal, whatever happens to its path.
        self.identity = (status.st_dev, status.st_ino)
        self._failed = False

    @property
    def size(self) -> int:
        """Bytes of complete records in the journal (header included)."""
        return self._size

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
            The journal belongs to another case or build, a record other than the
            last is damaged, or the folder holds a journal of format version 1
            (``journal.jsonl``, JSON lines), which this version does not read.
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
        of its record, so that a sweep of 10⁶ points never holds its journal in memory.
        """
        path = Path(out_dir) / JOURNAL_NAME
        legacy = Path(out_dir) / LEGACY_JOURNAL_NAME
        if legacy.exists() and not path.exists():
            raise JournalError(
                f"{legacy} is a journal of an earlier rotorstab (JSON lines, format version "
                f"1), which this version (format {JOURNAL_VERSION}, {JOURNAL_NAME}) does not "
                "read; finish that run with the earlier version, or delete the journal (or "
                "the folder) to recompute every point"
            )
        # Unbuffered: every byte is either on its way to the disk or reported as failed.
        handle = path.open("ab", buffering=0)
        try:
            # Opening is serialized by a flock on the journal itself (beside the run's
            # RunLock): of two processes opening a fresh journal at once, one writes the
            # header and the other reads it.
            with _flocked(handle):
                size = os.fstat(handle.fileno()).st_size
                good, torn = _scan(path, digest, on_entry) if size else (0, False)
                if good < size:
                    # Cut the torn tail so that appends start with a whole record.
                    os.ftruncate(handle.fileno(), good)
                    os.fsync(handle.fileno())
                journal = cls(path, handle, torn)
                if good == 0:
                    first = {
                        "format": JOURNAL_FORMAT,
                        "version": JOURNAL_VERSION,
                        "digest": digest,
                        "build": build_identity(),
                        **header,
                    }
                    try:
                        journal._write([records.encode_header(first)])
                        journal.sync()
                    except BaseException:
                        journal.close()
                        raise
        except BaseException:
            handle.close()
            raise
        return journal

    def append(self, entries: list[dict[str, Any]]) -> list[int]:
        """Append entries (one record each) and flush them to the OS.

        Returns the byte offset of each entry's record in the file (for reading an
        entry back by seeking, see :mod:`rotorstab.sweep.store`). A batch that carries
        its records (``entries.records``, :class:`rotorstab.sweep.packed.Packed`) is
        written as it is.
        """
        if self._handle is None or self._failed:
            self._write([])  # raises the closed / failed error
        encoded = getattr(entries, "records", None)
        if encoded is None:
            encoded = [records.encode_entry(entry) for entry in entries]
        return self._write(encoded)

    def _write(self, blobs: list[bytes]) -> list[int]:
        if self._handle is None:
            raise JournalError(f"{self.path} is closed")
        if self._failed:
            raise JournalError(
                f"{self.path}: an earlier write failed; rerun the same command to resume"
            )
        # One write per batch: a kill tears at most the last record.
        blob = b"".join(blobs)
        fd = self._handle.fileno()
        try:
            _write_all(fd, blob, _os_write)
        except OSError as exc:
            # Disk full or an I/O error: cut the partial batch off, so that the file
            # ends with a complete record, and refuse further appends.
            self._failed = True
            with contextlib.suppress(OSError):
                os.ftruncate(fd, self._size)
            raise _with_filename(exc, self.path) from None
        offsets = []
        for record in blobs:
            offsets.append(self._size)
            self._size += len(record)
        return offsets

    def sync(self) -> None:
        """Fsync, so that what was appended survives a crash (writes are unbuffered).

        Raises
        ------
        FileNotFoundError
            When the journal was deleted or replaced (its folder removed) since it was
            opened: what is appended would be saved nowhere.
        """
        if self._handle is not None:
            try:
                _os_fsync(self._handle.fileno())
            except OSError as exc:
                self._failed = True
                raise _with_filename(exc, self.path) from None
            try:
                links = os.fstat(self._handle.fileno()).st_nlink
                check_in_place(self.path, self.identity, links=links)
            except FileNotFoundError:
                self._failed = True  # nothing more goes to a file no one will read
                raise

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


def _damaged(path: Path, offset: int) -> JournalError:
    return JournalError(
        f"{path}: damaged record at byte {offset} (not the last); move the folder aside "
        "or delete it to start over"
    )


def _scan(path: Path, digest: str, on_entry: Callable[[dict, int], None]) -> tuple[int, bool]:
    """Length of the intact part of the journal and whether a tail was torn."""

    def on_record(kind: int, payload: bytes, offset: int) -> None:
        if kind == records.KIND_HEADER:
            # The first record; or a second header (two runs once opened a fresh
            # journal at the same time): harmless if it is this case's.
            try:
                header = json.loads(payload)
            except ValueError:
                header = None
            _check_header(header if isinstance(header, dict) else {}, digest, path)
            seen.append(offset)
            return
        if not seen:
            _check_header({}, digest, path)  # no header first: not a journal
        try:
            entry = records.decode_entry(payload)
        except records.RecordError:
            raise _damaged(path, offset) from None
        on_entry(entry, offset)

    seen: list[int] = []
    with path.open("rb") as fh:
        try:
            return records.scan(fh, on_record)
        except records.RecordError as exc:
            offset = exc.args[1] if len(exc.args) > 1 else 0
            if offset == 0:
                _check_header({}, digest, path)  # not a journal of this format
            raise _damaged(path, offset) from None


def read_header(path: Path) -> dict[str, Any] | None:
    """The header of the journal at ``path`` (None when there is no readable one)."""
    try:
        with path.open("rb") as fh:
            kind, payload = records.read_record(fh, 0)
        header = json.loads(payload) if kind == records.KIND_HEADER else None
    except (OSError, ValueError):
        return None
    return header if isinstance(header, dict) else None


def _check_header(header: dict[str, Any], digest: str, path: Path) -> None:
    if header.get("format") != JOURNAL_FORMAT or header.get("version") != JOURNAL_VERSION:
        raise JournalError(
            f"{path} is not a rotorstab journal (format version {JOURNAL_VERSION}); choose "
            "another --out or delete the folder"
        )
    if header.get("digest") != digest:
        raise JournalError(
            f"{path} belongs to a different case (digest {str(header.get('digest'))[:12]}, "
            f"this case {digest[:12]}); choose another --out or delete the folder to start over"
        )
    if header.get("build") != build_identity():
        raise JournalError(
            f"{path} was written by another build of rotorstab or numpy/scipy (build "
            f"{header.get('build')}, this one {build_identity()}): resuming would mix the "
            "numbers of two builds; choose another --out, or delete the journal to "
            "recompute every point"
        )


def check_in_place(
    path: Path, identity: tuple[int, int], here: os.stat_result | None = None, links: int = 1
) -> None:
    """Raise FileNotFoundError unless the file at ``path`` is still the one of ``identity``.

    ``here`` is the status of what stands at ``path`` now (default: stat'ed here; a
    reader passes the fstat of the file it opened there); ``links`` is the link count of
    the file of ``identity`` when open (0 once it was deleted).
    """
    if here is None:
        try:
            here = os.stat(path)
        except FileNotFoundError:
            here = None
    if links == 0 or here is None or (here.st_dev, here.st_ino) != identity:
        raise FileNotFoundError(
            errno.ENOENT,
            "the journal was deleted or replaced during the run (its folder removed?)",
            str(path),
        )


@functools.lru_cache(maxsize=1)
def build_identity() -> str:
    """What computes a journal's entries: a hash of rotorstab's sources and numpy/scipy.

    A journal is resumed only by the build that began it: another (an upgrade, an
    edited checkout) may differ in the last digits, or more, and the resumed rows would
    then not equal an uninterrupted run's. About 2 ms, once per process.

    Returns
    -------
    str
        16 hex digits.
    """
    digest = hashlib.sha256()
    package = Path(__file__).resolve().parents[1]
    for source in sorted(package.rglob("*.py")):
        digest.update(source.relative_to(package).as_posix().encode() + b"\0")
        digest.update(source.read_bytes())
    for library in ("numpy", "scipy"):
        try:
            version = importlib.metadata.version(library)
        except importlib.metadata.PackageNotFoundError:
            version = "?"
        digest.update(f"\0{library}={version}".encode())
    return digest.hexdigest()[:16]
