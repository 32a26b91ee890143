"""The results of a sweep, kept in the journal on disk and read back by seeking.

A sweep's rows and exponents are written to ``journal.jsonl`` as they arrive (in any
order) and are not kept in memory. :class:`ResultStore` keeps, per grid index, only
what the boundaries and the summaries need — the byte offset of the point's journal
line, its largest real exponent, its status and its number of exponents (19 bytes a
point: 19 MB for 10⁶ points) — and reads rows back in grid order by seeking to each
offset. :class:`PointRows` and :class:`ExponentRows` are the lazy sequences that
:class:`~rotorstab.sweep.runner.SweepResult` hands to the output layer.

:func:`open_journal` opens (or creates) the journal like
:meth:`Journal.open <rotorstab.sweep.journal.Journal.open>` — same header check, same
treatment of a torn or garbled last line — but reads the existing entries one line at
a time and hands each to a callback instead of returning a list of them.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, overload

import numpy as np

from rotorstab.sweep.journal import JOURNAL_NAME, Journal, JournalError, _check_header
from rotorstab.sweep.lazygrid import Grid

__all__ = ["STATUS_CODES", "ExponentRows", "PointRows", "ResultStore", "open_journal"]

#: Status of a point → its code in :attr:`ResultStore.status` (-1: not computed yet).
STATUS_CODES = {"ok": 0, "unstable": 1, "failed": 2, "suspect": 3}
_STATUS_NAMES = np.array(list(STATUS_CODES), dtype=object)


def open_journal(
    out_dir: Path, digest: str, header: dict[str, Any], on_entry: Callable[[dict, int], None]
) -> Journal:
    """Open (or create) the journal of a case, streaming its entries to ``on_entry``.

    Parameters
    ----------
    out_dir : Path
        The output folder (must exist).
    digest : str
        The case's digest; an existing journal must carry the same.
    header : dict
        Extra header fields for a new journal.
    on_entry : callable
        ``on_entry(entry, offset)`` for every finished entry, in file order, with the
        byte offset of its line.

    Returns
    -------
    Journal
        Open for appending; ``dropped_torn_line`` says whether a torn tail was cut.

    Raises
    ------
    JournalError
        As :meth:`Journal.open`.
    """
    path = Path(out_dir) / JOURNAL_NAME
    size = path.stat().st_size if path.exists() else 0
    good = 0
    torn = False
    if size:
        good, torn = _scan(path, digest, on_entry)
        if good < size:
            with path.open("r+b") as fh:  # cut the torn tail: appends start a fresh line
                fh.truncate(good)
                fh.flush()
                os.fsync(fh.fileno())
    if good == 0:  # nothing usable: a new journal (Journal.open writes the header)
        journal, _ = Journal.open(Path(out_dir), digest, header)
        journal.dropped_torn_line = torn
        return journal
    return Journal(path, path.open("ab", buffering=0), torn)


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


class ResultStore:
    """Per-point summaries of a sweep in numpy arrays; rows and exponents on disk.

    Parameters
    ----------
    path : Path
        The journal.
    grid : Grid
        The sweep's grid.
    swept : list of str
        The swept keys (the columns of exponents between ``index`` and ``real``).

    Attributes
    ----------
    offsets : ndarray of int64
        Byte offset of each point's journal line; -1 where not computed yet.
    max_real : ndarray of float64
        Largest real exponent (NaN where missing).
    status : ndarray of int8
        :data:`STATUS_CODES` code (-1 where not computed yet).
    n_exponents : ndarray of uint16
        Number of exponents of each point.
    """

    def __init__(self, path: Path, grid: Grid, swept: list[str]) -> None:
        self.path = Path(path)
        self.grid = grid
        self.swept = list(swept)
        total = len(grid)
        self.offsets = np.full(total, -1, dtype=np.int64)
        self.max_real = np.full(total, np.nan)
        self.status = np.full(total, -1, dtype=np.int8)
        self.n_exponents = np.zeros(total, dtype=np.uint16)
        self.done = 0

    def record(self, entry: dict[str, Any], offset: int) -> bool:
        """Note a journal entry at ``offset``; False if its point was recorded already."""
        index = entry["index"]
        if self.offsets[index] >= 0:
            return False  # the first entry of a point wins (as on resume)
        row = entry["row"]
        self.offsets[index] = offset
        value = row.get("max_real_exponent")
        self.max_real[index] = math.nan if value is None else float(value)
        self.status[index] = STATUS_CODES.get(row.get("status"), STATUS_CODES["failed"])
        self.n_exponents[index] = len(entry["exponents"])
        self.done += 1
        return True

    def missing(self) -> np.ndarray:
        """Grid indices not computed yet, ascending."""
        return np.flatnonzero(self.offsets < 0)

    def counts(self) -> dict[str, int]:
        """Points per status."""
        found = np.bincount(self.status[self.status >= 0], minlength=len(STATUS_CODES))
        return {name: int(found[code]) for name, code in STATUS_CODES.items()}

    def entry(self, index: int) -> dict[str, Any]:
        """The journal entry of point ``index`` (read from disk)."""
        with self.path.open("rb") as fh:
            return self._read(fh, index)

    def _read(self, fh: Any, index: int) -> dict[str, Any]:
        offset = int(self.offsets[index])
        if offset < 0:
            raise KeyError(f"point {index} has not been computed")
        fh.seek(offset)
        return json.loads(fh.readline())

    def entries(self, start: int = 0) -> Iterator[dict[str, Any]]:
        """Every entry in grid order from ``start``, one at a time."""
        with self.path.open("rb", buffering=1 << 16) as fh:
            for index in range(start, len(self.offsets)):
                yield self._read(fh, index)

    def columns(self, keys: Sequence[str]) -> dict[str, np.ndarray]:
        """Arrays over the grid (no journal read), for plots.

        Keys: ``index``, the parameter ``keys``, ``max_real_exponent`` (NaN where
        missing) and ``status`` (names, object dtype).
        """
        out: dict[str, np.ndarray] = {"index": np.arange(len(self.offsets))}
        for key in keys:
            values = np.empty(len(self.grid.values[self.grid.keys.index(key)]), dtype=object)
            values[:] = list(self.grid.values[self.grid.keys.index(key)])
            out[key] = values[self.grid.positions(key)]
        out["max_real_exponent"] = self.max_real.copy()
        out["status"] = _STATUS_NAMES[np.maximum(self.status, 0)]
        return out


class _LazyRows(Sequence[dict[str, Any]]):
    """A read-only sequence read from a :class:`ResultStore`; equal to equal sequences."""

    def __init__(self, store: ResultStore) -> None:
        self._store = store

    __hash__ = None  # type: ignore[assignment]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Sequence) or isinstance(other, str | bytes):
            return NotImplemented
        return len(self) == len(other) and all(a == b for a, b in zip(self, other, strict=True))

    def __repr__(self) -> str:
        return f"<{type(self).__name__}: {len(self)} rows from {self._store.path}>"


class PointRows(_LazyRows):
    """The rows of ``points`` in grid order (one journal read per access)."""

    def __len__(self) -> int:
        return len(self._store.offsets)

    @overload
    def __getitem__(self, index: int) -> dict[str, Any]: ...

    @overload
    def __getitem__(self, index: slice) -> list[dict[str, Any]]: ...

    def __getitem__(self, index: int | slice) -> dict[str, Any] | list[dict[str, Any]]:
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(len(self)))]
        index = int(index) + (len(self) if index < 0 else 0)
        if not 0 <= index < len(self):
            raise IndexError(f"point {index} is not in range({len(self)})")
        return self._store.entry(index)["row"]

    def __iter__(self) -> Iterator[dict[str, Any]]:
        for entry in self._store.entries():
            yield entry["row"]


class ExponentRows(_LazyRows):
    """Every exponent of every point, in grid order.

    Keys ``index``, the swept keys, ``real``, ``imag``, ``modulus``.
    """

    def __len__(self) -> int:
        return int(self._store.n_exponents.sum(dtype=np.int64))

    def _rows(self, entry: dict[str, Any]) -> Iterator[dict[str, Any]]:
        row = entry["row"]
        fixed = {k: row[k] for k in self._store.swept}
        for real, imag, modulus in entry["exponents"]:
            yield {"index": entry["index"], **fixed, "real": real, "imag": imag, "modulus": modulus}

    @overload
    def __getitem__(self, index: int) -> dict[str, Any]: ...

    @overload
    def __getitem__(self, index: slice) -> list[dict[str, Any]]: ...

    def __getitem__(self, index: int | slice) -> dict[str, Any] | list[dict[str, Any]]:
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(len(self)))]
        total = len(self)
        index = int(index) + (total if index < 0 else 0)
        if not 0 <= index < total:
            raise IndexError(f"exponent row {index} is not in range({total})")
        ends = np.cumsum(self._store.n_exponents, dtype=np.int64)
        point = int(np.searchsorted(ends, index, side="right"))
        first = int(ends[point]) - int(self._store.n_exponents[point])
        return list(self._rows(self._store.entry(point)))[index - first]

    def __iter__(self) -> Iterator[dict[str, Any]]:
        for entry in self._store.entries():
            yield from self._rows(entry)
