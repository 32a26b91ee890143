"""The point cache: finished points reused by any later sweep that asks for them again.

A sweep grown step by step — more μ values, a finer range — would otherwise compute
every point again (its journal belongs to the old case). The cache keeps the journal
entry of every point computed, keyed by a SHA-256 of everything its numbers depend on:

- the point's inputs: every parameter of the grid point (all model keys, the model
  options and the inflow model), with their JSON types (``1`` and ``1.0`` differ, as
  they would in points.csv);
- the solver: method, tol, the method's options and ``full_mbc``;
- the build (:func:`~rotorstab.sweep.journal.build_identity`: rotorstab's sources,
  numpy and scipy), so that an upgrade never mixes numbers.

What is stored is the journal entry itself (row and exponents, modes columns
included; in :mod:`marshal` format, exact and fast); a reused entry only gets its new
index, so the output files equal those of a clean run bit for bit (a point's row
depends on the point alone, see :mod:`rotorstab.sweep.batch`). Rows standing in for
a killed worker are not stored.

Storage: one SQLite database (standard library) in write-ahead-log mode,
``points-cache.sqlite`` in the output folder, or in the folder named by
``ROTORSTAB_CACHE_DIR`` (shared by every sweep that uses it). Each batch is one
transaction, committed *before* the batch goes to the journal: a killed run leaves a
database holding whole batches only (SQLite's atomic commit), and every journal entry
of a cached run is in the cache. Concurrent runs (on other folders sharing a cache
directory) take turns at the write lock, waiting up to :data:`BUSY_TIMEOUT_S`.

This is what lets a changed case run in the folder of the old one: a journal whose
header names the cache its run used (``"cache": "<path>"``, the one in use now), of
this build but another case, holds nothing the cache lacks, and is replaced by the
new case's journal (:func:`set_aside_other_case`).
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import marshal
import os
import sqlite3
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from rotorstab.sweep.journal import (
    JOURNAL_FORMAT,
    JOURNAL_NAME,
    JOURNAL_VERSION,
    build_identity,
    read_header,
)
from rotorstab.sweep.store import worker_died

__all__ = [
    "CACHE_DIR_VARIABLE",
    "CACHE_NAME",
    "PointCache",
    "cache_path",
    "cached_batches",
    "encoded_entry",
    "point_key",
    "set_aside_other_case",
]

CACHE_NAME = "points-cache.sqlite"
#: Environment variable naming a cache folder shared by every sweep (default: each
#: output folder has its own cache).
CACHE_DIR_VARIABLE = "ROTORSTAB_CACHE_DIR"
#: Version of the key and of what is stored; part of every key.
CACHE_FORMAT = 1
#: How long a run waits for another run's write transaction (s).
BUSY_TIMEOUT_S = 60.0
#: Points looked up per query (SQLite allows 32766 parameters since 3.32; 999 before).
LOOKUP_CHUNK = 500
#: Bytes per database page, set when the cache is created (SQLite's default is 4096).
#: An entry is ~1.1 kB: 10⁴ of them stored in 16 kB pages took 0.07 s of CPU and four
#: times fewer write-ahead-log checkpoints (each an fsync) against 0.10 s in 4 kB ones.
PAGE_SIZE = 16384

Entry = dict[str, Any]


def cache_path(out_dir: str | os.PathLike[str]) -> Path:
    """The cache database of a sweep into ``out_dir`` (``$ROTORSTAB_CACHE_DIR`` wins)."""
    shared = os.environ.get(CACHE_DIR_VARIABLE)
    return Path(shared) / CACHE_NAME if shared else Path(out_dir) / CACHE_NAME


class PointCache:
    """The cached journal entries of one solver setting, in a SQLite database.

    Parameters
    ----------
    path : Path
        The database (created with its folder if missing).
    method : str
    tol : float
    options : dict
        The method's options.
    full_mbc : bool

    Attributes
    ----------
    hits : int
        Entries this run took from the cache.

    Raises
    ------
    OSError
        The database cannot be opened or created (``filename`` is its path).
    """

    def __init__(
        self, path: Path, method: str, tol: float, options: dict[str, Any], full_mbc: bool
    ) -> None:
        self.path = Path(path)
        solver = {
            "format": CACHE_FORMAT, "marshal": marshal.version, "build": build_identity(),
            "method": method,
            "tol": tol, "options": options, "full_mbc": bool(full_mbc),
        }  # fmt: skip
        self._prefix = _canonical(solver) + b"\0"
        #: Names the solver setting and build in the ``settings`` table, which lists
        #: those with stored points: a first run at a setting looks nothing up.
        self._setting = hashlib.sha256(self._prefix).digest()[:16]
        self.hits = 0
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            # Autocommit mode: transactions are opened and committed explicitly.
            self._db: sqlite3.Connection | None = sqlite3.connect(
                self.path, timeout=BUSY_TIMEOUT_S, isolation_level=None
            )
            self._db.execute(f"PRAGMA page_size={PAGE_SIZE}")  # (a new database only)
            self._db.execute("PRAGMA journal_mode=WAL")
            # In WAL mode NORMAL never corrupts the database; a power loss may lose the
            # last transactions, which are then computed again.
            self._db.execute("PRAGMA synchronous=NORMAL")
            self._db.execute(
                # A rowid table: entries of ~1 kB would crowd a WITHOUT ROWID key tree.
                "CREATE TABLE IF NOT EXISTS points (key BLOB PRIMARY KEY, entry BLOB NOT NULL)"
            )
            self._db.execute("CREATE TABLE IF NOT EXISTS settings (setting BLOB PRIMARY KEY)")
        except sqlite3.Error as exc:
            self.close()
            raise _os_error(exc, self.path) from None

    def key(self, point: dict[str, Any]) -> bytes:
        """The 32-byte key of a point (its parameters) under this solver and build.

        The parameters are hashed as canonical JSON (sorted by name; a float by its
        shortest exact repr, ``1`` and ``1.0`` apart). Not marshal: its bytes for equal
        values depend on reference counts and string interning.
        """
        return point_key(self._prefix, point)

    @property
    def prefix(self) -> bytes:
        """What every key hashes before the point: the solver setting and build."""
        return self._prefix

    def empty(self) -> bool:
        """Whether no point of this solver setting and build is stored (yet)."""
        query = "SELECT 1 FROM settings WHERE setting = ?"
        try:
            return self._connection().execute(query, (self._setting,)).fetchone() is None
        except sqlite3.Error as exc:
            raise _os_error(exc, self.path) from None

    def lookup(self, keys: list[bytes]) -> dict[bytes, bytes]:
        """The stored entries (encoded, see :func:`encoded_entry`) of the ``keys`` cached."""
        found: dict[bytes, str] = {}
        db = self._connection()
        try:
            for start in range(0, len(keys), LOOKUP_CHUNK):
                part = keys[start : start + LOOKUP_CHUNK]
                marks = ",".join("?" * len(part))
                query = f"SELECT key, entry FROM points WHERE key IN ({marks})"
                found.update(db.execute(query, part).fetchall())
        except sqlite3.Error as exc:
            raise _os_error(exc, self.path) from None
        return found

    def store(self, pairs: Iterable[tuple[bytes, Entry]]) -> None:
        """Store entries under their keys in one transaction.

        Rows standing in for a killed worker (``worker died``) are not stored: they say
        nothing about the point.
        """
        rows = [
            (key, encoded_entry(entry)) for key, entry in pairs if not worker_died(entry["row"])
        ]
        self.store_encoded(rows)

    def store_encoded(self, rows: list[tuple[bytes, bytes]]) -> None:
        """Store ``(key, blob)`` rows in one transaction.

        The keys of :func:`point_key`, the blobs of :func:`encoded_entry` (made where
        the points were computed, :mod:`rotorstab.sweep.packed`).
        """
        if not rows:
            return
        db = self._connection()
        try:
            db.execute("BEGIN IMMEDIATE")
            try:
                # Equal keys hold equal entries: replacing repairs an unreadable one.
                db.executemany("INSERT OR REPLACE INTO points (key, entry) VALUES (?, ?)", rows)
                db.execute("INSERT OR IGNORE INTO settings VALUES (?)", (self._setting,))
            except BaseException:
                db.execute("ROLLBACK")
                raise
            db.execute("COMMIT")
        except sqlite3.Error as exc:
            raise _os_error(exc, self.path) from None

    def __len__(self) -> int:
        return int(self._connection().execute("SELECT count(*) FROM points").fetchone()[0])

    def close(self) -> None:
        """Close the database (idempotent); the last connection also removes the WAL."""
        db, self._db = getattr(self, "_db", None), None
        if db is not None:
            with contextlib.suppress(sqlite3.Error):
                db.close()

    def __enter__(self) -> PointCache:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _connection(self) -> sqlite3.Connection:
        if self._db is None:
            raise OSError(errno.EBADF, "the point cache is closed", str(self.path))
        return self._db


def cached_batches(
    cache: PointCache | None,
    indices: np.ndarray,
    point_of: Callable[[int], dict[str, Any]],
    compute: Callable[[np.ndarray], Iterable[list[Entry]]],
    chunk: int = 4096,
) -> Iterator[list[Entry]]:
    """The entries of the points ``indices``: the cached ones first, then computed ones.

    Parameters
    ----------
    cache : PointCache or None
        None: everything is computed (``--no-cache``).
    indices : ndarray of int
        The points wanted (grid indices, or the indices of refined points).
    point_of : callable
        ``point_of(index)`` → the point's parameter dict (what :meth:`PointCache.key`
        hashes).
    compute : callable
        ``compute(indices)`` → batches of entries of those points, in any order.
    chunk : int
        Points looked up at a time (bounds memory on large grids).

    Yields
    ------
    list of dict
        Journal entries: cached ones with their index set to the wanted one (a batch
        per ``chunk`` with hits), then each computed batch, stored in the cache before
        it is yielded (so that it is in the cache before it is in the journal).
    """
    if cache is None:
        yield from compute(np.asarray(indices, dtype=np.int64))
        return
    misses: list[np.ndarray] = []
    # The keys of the misses, kept for their store (32 bytes a point, not recomputed).
    miss_keys: list[np.ndarray] = []
    # A first run at a setting (the common case for a large map) skips the lookups.
    for start in range(0, 0 if cache.empty() else len(indices), chunk):
        part = [int(i) for i in indices[start : start + chunk]]
        keys = [cache.key(point_of(i)) for i in part]
        found = cache.lookup(keys)
        hits = []
        missed = np.ones(len(part), dtype=bool)
        for k, (index, key) in enumerate(zip(part, keys, strict=True)):
            blob = found.get(key)
            entry = _reused(blob, index) if blob is not None else None
            if entry is not None:
                hits.append(entry)
                missed[k] = False
        misses.append(np.asarray(part, dtype=np.int64)[missed])
        miss_keys.append(np.frombuffer(b"".join(keys), dtype=np.uint8).reshape(-1, 32)[missed])
        if hits:
            cache.hits += len(hits)
            yield hits
    if misses:
        todo = np.concatenate(misses)
        known = _KnownKeys(todo, np.concatenate(miss_keys))
    else:
        todo = np.asarray(indices, dtype=np.int64)
        known = None
    if not len(todo):
        return

    def key_of(index: int) -> bytes:
        key = known.get(index) if known is not None else None
        return key if key is not None else cache.key(point_of(index))

    for batch in compute(todo):
        rows = getattr(batch, "cache", None)  # encoded by the worker (rotorstab.sweep.packed)
        if rows is not None:
            cache.store_encoded(rows)
        else:
            cache.store((key_of(entry["index"]), entry) for entry in batch)
        yield batch


class _KnownKeys:
    """Keys of the points ``indices`` (rows of ``keys``), found by index."""

    def __init__(self, indices: np.ndarray, keys: np.ndarray) -> None:
        self._sorted = bool(np.all(np.diff(indices) > 0))
        if self._sorted:
            self._indices = indices
        else:  # the refinement's requests: few
            self._where = {int(i): k for k, i in enumerate(indices)}
        self._keys = keys

    def get(self, index: int) -> bytes | None:
        if self._sorted:
            k = int(np.searchsorted(self._indices, index))
            if k == len(self._indices) or self._indices[k] != index:
                return None
        else:
            k = self._where.get(index, -1)
            if k < 0:
                return None
        return self._keys[k].tobytes()


def set_aside_other_case(out_dir: Path, digest: str, cache: str) -> bool:
    """Remove a journal of another case whose points are all in the cache.

    Only a journal whose header has the format, version and build of this rotorstab,
    another case digest, and ``"cache": <this cache's path>`` (every entry it holds was
    stored in this cache before it was journaled) is removed; anything else is left for
    :meth:`~rotorstab.sweep.journal.Journal.open_streaming` to resume or refuse. Call
    it holding the folder's :class:`~rotorstab.sweep.folder.RunLock`.

    Returns
    -------
    bool
        Whether a journal was removed.
    """
    path = Path(out_dir) / JOURNAL_NAME
    header = read_header(path)
    if not (
        isinstance(header, dict)
        and header.get("format") == JOURNAL_FORMAT
        and header.get("version") == JOURNAL_VERSION
        and header.get("build") == build_identity()
        and header.get("cache") == cache
        and isinstance(header.get("digest"), str)
        and header.get("digest") != digest
    ):
        return False
    path.unlink()
    return True


#: One encoder for every key (json.dumps with options builds a new one per call).
_CANONICAL = json.JSONEncoder(sort_keys=True, separators=(",", ":"), allow_nan=False)


def _canonical(value: Any) -> bytes:
    return _CANONICAL.encode(value).encode()


def point_key(prefix: bytes, point: dict[str, Any]) -> bytes:
    """The cache key of ``point`` under the key ``prefix`` (see :meth:`PointCache.key`)."""
    return hashlib.sha256(prefix + _canonical(point)).digest()


def encoded_entry(entry: Entry) -> bytes:
    """What is kept of a journal entry: index, row and exponents (no refinement flag).

    In :mod:`marshal` format: exact for floats (their 8 bytes), keeps the order of
    the row's keys, and ~30 times faster than JSON both ways (3 µs a point against
    ~90 µs on a loaded machine). It builds only plain values (a decoded entry that is
    not an entry is taken for a miss); like the journal, the cache is trusted as the
    user's own file.
    """
    kept = {"index": entry["index"], "row": entry["row"], "exponents": entry["exponents"]}
    return marshal.dumps(kept, 4)


def _reused(blob: bytes, index: int) -> Entry | None:
    """A stored entry as the journal entry of point ``index`` (None: unreadable)."""
    try:
        entry = marshal.loads(blob)
    except (EOFError, ValueError, TypeError):
        return None
    if not (
        isinstance(entry, dict)
        and isinstance(entry.get("row"), dict)
        and isinstance(entry.get("exponents"), list)
    ):
        return None
    entry["index"] = index
    entry["row"]["index"] = index
    return entry


def _os_error(exc: sqlite3.Error, path: Path) -> OSError:
    """A cache failure as the OSError the sweep reports (one line naming the file)."""
    return OSError(errno.EIO, f"point cache: {exc}", str(path))
