"""points.csv and exponents.csv of a sweep, written in one pass over its journal.

The text is exactly :func:`~rotorstab.output.csvfiles.write_csv`'s of
:func:`~rotorstab.sweep.refined.point_rows` and
:func:`~rotorstab.sweep.refined.exponent_rows` (same columns, rows, quoting and float
text), but made a block of a few thousand points at a time:

- the journal's records are read in large reads and their numbers gathered with numpy
  (:meth:`~rotorstab.sweep.store.ResultStore.blocks`), never a Python object per number
  until its text is made;
- every float is written as ``repr`` (as :func:`~rotorstab.output.csvfiles.format_value`),
  but each distinct magnitude of a block once: the parameters repeat on every row and
  every exponent row, conjugate exponents share their real part, modulus and damping
  and have opposite imaginary parts (``repr(-x)`` is ``"-" + repr(x)``);
- the other fields (strings, integers, booleans, None) come from the records' short
  JSON part, which repeats from point to point: each distinct one is formatted once;
- each exponent row reuses its point's text for the parameter columns, and both files
  are written in the same pass.

An entry the journal stored whole (off its compact layout) or a block whose rows do not
have the columns takes the general path, row by row, with write_csv's checks and error.
A result without a journal-backed store (a hand-built one) is written by write_csv.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from rotorstab.output.atomic import atomic_open
from rotorstab.output.csvfiles import check_row, format_value, write_csv
from rotorstab.sweep import records
from rotorstab.sweep.store import exponent_dicts

__all__ = ["float_texts", "write_point_tables"]

_SIGN = np.uint64(0x7FFF_FFFF_FFFF_FFFF)
#: Distinct JSON parts formatted and kept per file pass (bounds the memory: failed and
#: suspect points carry distinct reasons).
_REST_CACHE = 50_000


def float_texts(values: np.ndarray) -> np.ndarray:
    """``repr`` of every float (``""`` for NaN), each distinct magnitude formatted once.

    Parameters
    ----------
    values : ndarray of float64, any shape

    Returns
    -------
    ndarray of str (object dtype), the shape of ``values``
        ``repr(x)`` for every number (``inf``/``-inf`` for infinities), ``""`` for NaN:
        :func:`~rotorstab.output.csvfiles.format_value` of each as a Python float.
    """
    flat = np.ascontiguousarray(values, dtype=np.float64).ravel()
    out = np.full(flat.shape, "", dtype=object)
    number = ~np.isnan(flat)
    if number.any():
        chosen = flat[number]
        magnitudes, inverse = np.unique(chosen.view(np.uint64) & _SIGN, return_inverse=True)
        texts = np.array(
            list(map(float.__repr__, magnitudes.view(np.float64).tolist())), dtype=object
        )[inverse.ravel()]
        negative = np.signbit(chosen)
        if negative.any():
            texts[negative] = "-" + texts[negative]
        out[number] = texts
    return out.reshape(np.shape(values))


class _Fields:
    """CSV text of the non-float fields: format_value, then the csv module's quoting."""

    def __init__(self) -> None:
        self._buffer = io.StringIO()
        self._writer = csv.writer(self._buffer, lineterminator="\n")
        self._texts: dict[tuple[type, Any], str] = {}

    def __call__(self, value: Any) -> str:
        # Keyed by type too (1, 1.0 and True are equal keys); floats are not kept
        # (0.0 and -0.0 are equal keys too): they are rare here (NaN never, a float
        # of a float key is in its slot).
        key = (type(value), value)
        found = self._texts.get(key) if type(value) is not float else None
        if found is not None:
            return found
        # What csv.writer makes of the field inside a row (quoting, as it would).
        self._buffer.seek(0)
        self._buffer.truncate()
        self._writer.writerow(["", format_value(value)])
        text = self._buffer.getvalue()[1:-1]
        if type(value) is not float:
            self._texts[key] = text
        return text


class _TableWriter:
    """Writes the blocks of a sweep's entries to points.csv and exponents.csv."""

    def __init__(
        self,
        points: Any,
        exponents: Any,
        point_columns: list[str],
        exponent_columns: list[str],
        names: tuple[str, str],
    ) -> None:
        self.points, self.exponents = points, exponents
        self.point_columns, self.exponent_columns = point_columns, exponent_columns
        self.names = names
        self.point_writer = csv.writer(points, lineterminator="\n")
        self.exponent_writer = csv.writer(exponents, lineterminator="\n")
        self.point_writer.writerow(point_columns)
        self.exponent_writer.writerow(exponent_columns)
        self.point_number = self.exponent_number = 0
        row_keys = [c for c in point_columns if c != "refined"]
        self.fast = set(row_keys) <= set(records.ROW_KEYS) and "refined" in point_columns
        self.present = sum(1 << records.ROW_KEYS.index(k) for k in row_keys) if self.fast else 0
        self.floats = [c for c in point_columns if c in records.ROW_FLOATS]
        self.slots = [records.ROW_FLOATS.index(c) for c in self.floats]
        # Columns of exponents.csv before the exponent's own: index, (rpm), parameters.
        self.prefix = exponent_columns[: len(exponent_columns) - 6]
        self.fast = self.fast and exponent_columns[len(self.prefix) :] == [
            "real", "imag", "modulus", "frequency", "damping_ratio", "mode",
        ] and set(self.prefix[1:]) <= set(row_keys)  # fmt: skip
        self.field = _Fields()
        self._rest: dict[tuple[int, bytes], tuple[dict[str, str], list[str]]] = {}

    # ------------------------------------------------------------------ fast path
    def write(self, block: records.Block, refined: bool) -> None:
        """Write one block of entries (the refined points' when ``refined``)."""
        fixed = block.fixed
        if len(fixed) == 0:
            return
        if not (
            self.fast
            and not np.any(fixed["flags"] & records.WHOLE)
            and np.all(fixed["present"] == self.present)
        ):
            self._write_general(block.entries(), refined)
            return
        n = len(fixed)
        keys = zip(fixed["in_slot"].tolist(), block.rest, strict=True)
        rests = [self._rest_texts(key) for key in keys]
        # Every float of the block at once: the rows' slots, then the exponents.
        row_floats = fixed["floats"][:, self.slots]
        texts = float_texts(np.concatenate([row_floats.ravel(), block.exponents.ravel()]))
        row_texts = texts[: row_floats.size].reshape(row_floats.shape)
        exponent_texts = texts[row_floats.size :].reshape(block.exponents.shape)
        in_slot = fixed["in_slot"]
        columns: dict[str, list[str]] = {}
        for k, key in enumerate(self.floats):
            column = row_texts[:, k]
            elsewhere = np.flatnonzero((in_slot & np.uint64(1 << records.ROW_KEYS.index(key))) == 0)
            for i in elsewhere.tolist():
                column[i] = rests[i][0][key]
            columns[key] = column.tolist()
        index_text = list(map(str, fixed["index"].tolist()))
        for key in self.point_columns:
            if key == "refined":
                columns[key] = ["true" if refined else "false"] * n
            elif key == "index":
                bit = np.uint64(1 << records.ROW_KEYS.index("index"))
                columns[key] = [
                    text if slot & bit else rest[0]["index"]
                    for text, slot, rest in zip(index_text, in_slot.tolist(), rests, strict=True)
                ]
            elif key not in columns:
                columns[key] = [rest[0][key] for rest in rests]
        table = [columns[key] for key in self.point_columns]
        self.points.write("\n".join(map(",".join, zip(*table, strict=True))) + "\n")
        self.point_number += n
        # exponents.csv: each point's index and parameter text, then its exponents'.
        counts = fixed["n_exp"].astype(np.int64)
        if not counts.any():
            return
        head = [index_text, *(columns[key] for key in self.prefix[1:])]
        prefixes = np.array(list(map(",".join, zip(*head, strict=True))), dtype=object)
        modes = [mode for rest in rests for mode in rest[1]]
        table = [
            np.repeat(prefixes, counts).tolist(),
            *(exponent_texts[:, j].tolist() for j in range(5)),
            modes,
        ]
        self.exponents.write("\n".join(map(",".join, zip(*table, strict=True))) + "\n")
        self.exponent_number += len(modes)

    def _rest_texts(self, key: tuple[int, bytes]) -> tuple[dict[str, str], list[str]]:
        """CSV text of the row values in an entry's JSON part, and of its mode names."""
        found = self._rest.get(key)
        if found is not None:
            return found
        in_slot, text = key
        rest, modes = json.loads(text)
        keys, gather, _ = records._plan(self.present, in_slot)
        base = 1 + len(records.ROW_FLOATS)
        values = {k: rest[g - base] for k, g in zip(keys, gather, strict=True) if g >= base}
        found = ({k: self.field(v) for k, v in values.items()}, [self.field(m) for m in modes])
        if len(self._rest) >= _REST_CACHE:
            self._rest.clear()
        self._rest[key] = found
        return found

    # ------------------------------------------------------------------ general path
    def _write_general(self, entries: Iterable[dict[str, Any]], refined: bool) -> None:
        """Row by row, as write_csv writes point_rows and exponent_rows."""
        wanted_points = set(self.point_columns)
        wanted_exponents = set(self.exponent_columns)
        for entry in entries:
            row = {**entry["row"], "refined": refined}
            check_row(row, wanted_points, self.names[0], self.point_number)
            self.point_writer.writerow([format_value(row[c]) for c in self.point_columns])
            self.point_number += 1
            for item in exponent_dicts(entry):
                check_row(item, wanted_exponents, self.names[1], self.exponent_number)
                self.exponent_writer.writerow(
                    [format_value(item[c]) for c in self.exponent_columns]
                )
                self.exponent_number += 1


def write_point_tables(
    result: Any,
    out: Path,
    point_columns: list[str],
    exponent_columns: list[str],
    point_rows: Iterable[dict[str, Any]],
    exponent_rows: Iterable[dict[str, Any]],
) -> list[Path]:
    """Write ``out/points.csv`` and ``out/exponents.csv`` of a sweep (atomically).

    Parameters
    ----------
    result : SweepResult
        With a journal-backed ``store``, the files are made from the journal in one
        pass; without one, ``point_rows`` and ``exponent_rows`` go to write_csv.
    out : Path
        The output folder.
    point_columns, exponent_columns : list of str
        The columns of the two files.
    point_rows, exponent_rows : iterable of dict
        The rows (only iterated without a store).

    Returns
    -------
    list of Path
        points.csv, exponents.csv.
    """
    points_path, exponents_path = out / "points.csv", out / "exponents.csv"
    store = getattr(result, "store", None)
    if store is None:
        return [
            write_csv(points_path, point_rows, point_columns),
            write_csv(exponents_path, exponent_rows, exponent_columns),
        ]
    with (
        atomic_open(points_path, "w", newline="") as points,
        atomic_open(exponents_path, "w", newline="") as exponents,
    ):
        writer = _TableWriter(
            points, exponents, list(point_columns), list(exponent_columns),
            (points_path.name, exponents_path.name),
        )  # fmt: skip
        for block in store.blocks():
            writer.write(block, refined=False)
        refined = getattr(result, "refined", None)
        if refined is not None and refined.used:
            for block in store.blocks(refined.offsets()):
                writer.write(block, refined=True)
    return [points_path, exponents_path]
