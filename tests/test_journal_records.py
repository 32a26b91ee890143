"""The binary journal (format 2): torn and damaged records, exact values, the CSV fast path.

* A torn last record (a kill inside its frame or payload, a zero-filled tail, a last
  record whose CRC fails) is cut off and resumed; the files equal a clean run's bytes.
* A flipped byte in a record before the last is refused, naming its offset.
* Every value of an entry reads back exactly (type, sign of zero, key order).
* points.csv and exponents.csv made from the journal's blocks equal, byte for byte,
  write_csv of rows computed without any journal, and the general row-by-row path.
* The JSON-lines journal of format 1 is refused with one line (exit 2).
"""

from __future__ import annotations

import csv
import io
import math
import struct
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from rotorstab.cli import app
from rotorstab.output import write_outputs
from rotorstab.output.csvfiles import format_value, write_csv
from rotorstab.output.tables import float_texts, write_point_tables
from rotorstab.sweep import records
from rotorstab.sweep.batch import evaluate_items
from rotorstab.sweep.case import parse_case
from rotorstab.sweep.journal import (
    JOURNAL_NAME,
    LEGACY_JOURNAL_NAME,
    Journal,
    JournalError,
)
from rotorstab.sweep.lazygrid import Grid
from rotorstab.sweep.point import PARAMETER_COLUMNS, POINT_COLUMNS
from rotorstab.sweep.records import record_spans
from rotorstab.sweep.runner import exponent_columns, run_sweep
from rotorstab.sweep.store import ResultStore

# 3 x 4 x 2 = 24 points across the unstable band; refinement adds points between them.
CASE = """
name: records
parameters:
  p: {start: 1.0, stop: 1.3, num: 3}
  omega_zeta: {start: 0.9, stop: 1.7, num: 4}
  mu: [0.0, 0.3]
solver:
  method: cheb
  tol: 1.0e-8
"""
TABLES = ("points.csv", "exponents.csv")


def _files(out: Path) -> dict[str, bytes]:
    return {name: (out / name).read_bytes() for name in TABLES}


@pytest.fixture(scope="module")
def case():
    return parse_case(CASE, "records.yaml")


@pytest.fixture(scope="module")
def clean(case, tmp_path_factory):
    """An uninterrupted run's journal and tables."""
    out = tmp_path_factory.mktemp("clean")
    result = run_sweep(case, out, workers=1)
    write_outputs(result, command=["test"])
    assert result.refinement["added"] > 0  # refined points are in the tables too
    return out, _files(out)


def _resumed_files(case, out: Path) -> tuple[int, dict[str, bytes]]:
    result = run_sweep(case, out, workers=1)
    write_outputs(result, command=["test"])
    return result.resumed, _files(out)


# ----------------------------------------------------------------------------- torn
@pytest.mark.parametrize(
    "cut",
    ["inside the frame", "after the frame", "inside the payload", "one byte short", "zeros"],
)
def test_a_torn_last_record_is_cut_off_and_resumed(case, clean, tmp_path, cut):
    data = (clean[0] / JOURNAL_NAME).read_bytes()
    spans = record_spans(data)
    offset, length = spans[11]  # the 11th entry is the one torn
    keep = data[:offset]
    torn = {
        "inside the frame": data[offset : offset + 7],
        "after the frame": data[offset : offset + records.FRAME.size],
        "inside the payload": data[offset : offset + length // 2],
        "one byte short": data[offset : offset + length - 1],
        # A crash after the file system extended the file but before the data got there.
        "zeros": bytes(4096),
    }[cut]
    out = tmp_path / "run"
    out.mkdir()
    (out / JOURNAL_NAME).write_bytes(keep + torn)
    resumed, files = _resumed_files(case, out)
    assert resumed == 10  # the ten whole entries before it, nothing else
    assert files == clean[1]
    assert record_spans((out / JOURNAL_NAME).read_bytes())[:11] == spans[:11]


def test_a_garbled_last_record_is_cut_off_and_recomputed(case, clean, tmp_path):
    data = bytearray((clean[0] / JOURNAL_NAME).read_bytes())
    offset, length = record_spans(bytes(data))[-1]
    data[offset + length - 3] ^= 0x01  # one bit of the last record's payload
    out = tmp_path / "run"
    out.mkdir()
    (out / JOURNAL_NAME).write_bytes(bytes(data))
    _, files = _resumed_files(case, out)
    assert files == clean[1]
    assert (out / JOURNAL_NAME).read_bytes()[:offset] == bytes(data[:offset])


# ----------------------------------------------------------------------------- damage
@pytest.mark.parametrize("where", ["payload", "length", "magic", "payload crc"])
def test_a_flipped_byte_before_the_last_record_is_refused(case, clean, tmp_path, where):
    data = bytearray((clean[0] / JOURNAL_NAME).read_bytes())
    offset, length = record_spans(bytes(data))[5]
    at = {
        "payload": offset + records.FRAME.size + length // 3,
        "length": offset + 4,
        "magic": offset,
        "payload crc": offset + 8,
    }[where]
    data[at] ^= 0x10
    out = tmp_path / "run"
    out.mkdir()
    (out / JOURNAL_NAME).write_bytes(bytes(data))
    with pytest.raises(JournalError, match=f"damaged record at byte {offset} "):
        run_sweep(case, out, workers=1)
    assert (out / JOURNAL_NAME).read_bytes() == bytes(data)  # left untouched


def test_a_flipped_byte_in_the_header_is_refused(case, clean, tmp_path):
    data = bytearray((clean[0] / JOURNAL_NAME).read_bytes())
    data[records.FRAME.size + 5] ^= 0x20
    out = tmp_path / "run"
    out.mkdir()
    (out / JOURNAL_NAME).write_bytes(bytes(data))
    with pytest.raises(JournalError, match="not a rotorstab journal"):
        run_sweep(case, out, workers=1)


def test_a_json_lines_journal_of_format_1_is_refused_in_one_line(tmp_path):
    case_file = tmp_path / "records.yaml"
    case_file.write_text(CASE)
    out = tmp_path / "out"
    out.mkdir()
    legacy = out / LEGACY_JOURNAL_NAME
    legacy.write_text('{"format":"rotorstab-journal","version":1}\n')
    result = CliRunner().invoke(app, ["sweep", str(case_file), "-o", str(out), "-j", "1"])
    assert result.exit_code == 2
    (line,) = result.stderr.strip().splitlines()
    assert line.startswith(f"rotorstab: error: {legacy} is a journal of an earlier rotorstab")
    assert "format version 1" in line and "delete the journal" in line
    assert not (out / JOURNAL_NAME).exists()
    assert legacy.read_text() == '{"format":"rotorstab-journal","version":1}\n'


# ----------------------------------------------------------------------------- exact values
ODD_ENTRIES = [
    # The compact layout: -0.0, an infinity, None in a float key, an int in a float key.
    {"index": 0, "row": {"index": 0, "p": -0.0, "mu": math.inf, "gamma": 5, "theta0": None,
                         "stable": False, "reason": 'a "quoted", two\nlines'},
     "exponents": [[-1e-300, 5e-324, None, -2.5, 0.0, "lag", [0.5, -0.0]],
                   [1.0, -1.0, 1.0, 1.0, 1.0, None, []]]},
    # Off the layout: stored whole (keys out of order, an unknown key, a tuple-free list).
    {"index": 1, "row": {"p": 1.0, "index": 1, "extra": [1, 2]}, "exponents": []},
    {"index": 2, "row": {"index": 7, "p": 1.5}, "exponents": [[1.0, 2.0, 3.0]]},
    {"index": 3, "row": {}, "exponents": [], "refined": True},
    {"index": 4, "row": {"index": 4}, "exponents": [], "refined": False},
]  # fmt: skip


def test_every_value_reads_back_exactly(tmp_path):
    journal, _ = Journal.open(tmp_path, "d" * 64, {})
    offsets = journal.append(ODD_ENTRIES)
    journal.close()
    reopened, entries = Journal.open(tmp_path, "d" * 64, {})
    reopened.close()
    assert entries == ODD_ENTRIES
    assert records._compact(ODD_ENTRIES[0]) is not None  # the compact layout, not whole
    for got, sent in zip(entries, ODD_ENTRIES, strict=True):
        assert list(got) == list(sent) and list(got["row"]) == list(sent["row"])
        assert [type(v) for v in got["row"].values()] == [type(v) for v in sent["row"].values()]
    assert math.copysign(1, entries[0]["row"]["p"]) == -1.0
    assert math.copysign(1, entries[0]["exponents"][0][6][1]) == -1.0
    with open(tmp_path / JOURNAL_NAME, "rb") as fh:  # the block reader, in any order
        block = records.read_block(fh, np.array(offsets[::-1]))
    assert list(block.entries()) == ODD_ENTRIES[::-1]
    assert block.fixed["index"].tolist() == [4, 3, 2, 1, 0]


def test_float_texts_are_repr():
    rng = np.random.default_rng(7)
    bits = rng.integers(0, 2**64 - 1, size=20_000, dtype=np.uint64, endpoint=True)
    values = bits.view(np.float64)
    special = np.array([0.0, -0.0, math.inf, -math.inf, 5e-324, -5e-324, 1e16, 1e-5, 0.1])
    scaled = rng.standard_normal(20_000) * 10.0 ** rng.integers(-20, 20, size=20_000)
    values = np.concatenate([values, special, scaled, -scaled[:100], np.round(scaled, 6)])
    expected = [format_value(float(v)) for v in values]  # NaN: ""
    assert float_texts(values).tolist() == expected
    assert float_texts(values[:21].reshape(3, 7)).shape == (3, 7)


# ----------------------------------------------------------------------------- tables
def _independent_tables(case, out: Path) -> dict[str, bytes]:
    """points.csv and exponents.csv from rows computed in memory (no journal at all)."""
    grid = Grid(case)
    entries = evaluate_items(
        [(i, grid[i]) for i in range(len(grid))], case.method, case.tol,
        dict(case.options), case.full_mbc,
    )  # fmt: skip
    columns = [*POINT_COLUMNS, "refined"]
    write_csv(out / TABLES[0], ({**e["row"], "refined": False} for e in entries), columns)
    rows = [
        {"index": e["index"], **{k: e["row"][k] for k in PARAMETER_COLUMNS},
         **dict(zip(["real", "imag", "modulus", "frequency", "damping_ratio", "mode"], x[:6],
                    strict=True))}
        for e in entries for x in e["exponents"]
    ]  # fmt: skip
    write_csv(out / TABLES[1], rows, exponent_columns(case))
    return _files(out)


def test_tables_from_the_journal_equal_tables_of_rows_computed_without_one(tmp_path):
    case = parse_case(CASE + "output: {refine: off}\n", "records.yaml")
    reference = _independent_tables(case, _mkdir(tmp_path / "memory"))
    # Two workers, batches journaled in the order they finish, then read back.
    result = run_sweep(case, tmp_path / "two", workers=2)
    write_outputs(result, command=["test"])
    assert _files(tmp_path / "two") == reference
    # And resumed: a third of the points from the journal of an interrupted run.
    data = (tmp_path / "two" / JOURNAL_NAME).read_bytes()
    offset, _ = record_spans(data)[9]
    _mkdir(tmp_path / "resumed")
    (tmp_path / "resumed" / JOURNAL_NAME).write_bytes(data[:offset])
    resumed, files = _resumed_files(case, tmp_path / "resumed")
    assert resumed == 8 and files == reference


def test_the_block_path_equals_the_general_row_path(clean, case, tmp_path):
    # The same result written by write_csv from the lazy rows (entry by entry).
    from rotorstab.sweep.refined import exponent_rows, point_rows

    result = run_sweep(case, clean[0], workers=1)  # everything resumed
    assert result.resumed == len(result.points)
    out = _mkdir(tmp_path / "general")
    write_csv(out / TABLES[0], point_rows(result), [*POINT_COLUMNS, "refined"])
    write_csv(out / TABLES[1], exponent_rows(result, PARAMETER_COLUMNS), exponent_columns(case))
    assert _files(out) == clean[1]
    fast = _mkdir(tmp_path / "fast")
    write_point_tables(result, fast, [*POINT_COLUMNS, "refined"], exponent_columns(case), [], [])
    assert _files(fast) == clean[1]


def test_odd_rows_are_written_as_write_csv_writes_them(tmp_path):
    # Strings needing quotes, None, an int in a float column, -0.0, infinities; and a
    # block with an entry stored whole (the general path) between compact ones.
    row = {k: 0.5 for k in POINT_COLUMNS}
    row.update(index=0, blades=3, hinge="flap-lag", inertia="exact", trim="moment",
               inflow="uniform", critical_mode=None, stable=True, status="failed",
               reason='Error: "x", then\nmore', method="cheb", work="a=1;b=2",
               p=-0.0, mu=math.inf, theta0=None, gamma=5)  # fmt: skip
    entries = []
    for i in range(6):
        entry_row = {**row, "index": i, "omega_zeta": 0.1 * i}
        exponents = [[-0.1 * i, 0.2, None, -math.inf, 0.0, "lag, flap", [1.0]]]
        entries.append({"index": i, "row": entry_row, "exponents": exponents})
    # Off the layout, stored whole (as JSON: no infinity there, as in format 1).
    entries[3]["row"] = {"extra": 1, **entries[3]["row"], "mu": 0.25}
    entries[3]["exponents"] = []
    journal, _ = Journal.open(tmp_path, "d" * 64, {})
    offsets = journal.append(entries)
    journal.close()

    class Result:  # what write_point_tables reads of a SweepResult
        store = ResultStore(tmp_path / JOURNAL_NAME, Grid(parse_case(CASE)), [])
        refined = None

    Result.store.offsets = np.array(offsets[:3] + offsets[4:], dtype=np.int64)
    columns = [*POINT_COLUMNS, "refined"]
    kept = entries[:3] + entries[4:]
    expected_points = _csv_text([{**e["row"], "refined": False} for e in kept], columns)
    out = _mkdir(tmp_path / "fast")
    write_point_tables(Result, out, columns, exponent_columns(None), [], [])
    assert (out / TABLES[0]).read_text() == expected_points
    exponents = [
        {"index": e["index"], **{k: e["row"][k] for k in PARAMETER_COLUMNS},
         **dict(zip(["real", "imag", "modulus", "frequency", "damping_ratio", "mode"], x[:6],
                    strict=True))}
        for e in kept for x in e["exponents"]
    ]  # fmt: skip
    assert (out / TABLES[1]).read_text() == _csv_text(exponents, exponent_columns(None))
    # The entry stored whole has a key outside the columns: write_csv's error.
    Result.store.offsets = np.array(offsets, dtype=np.int64)
    with pytest.raises(ValueError, match=r"points.csv: row 3 does not match the columns"):
        write_point_tables(Result, out, columns, exponent_columns(None), [], [])
    assert (out / TABLES[0]).read_text() == expected_points  # the old file stays


def _csv_text(rows: list[dict], columns: list[str]) -> str:
    """The text write_csv's rules give (csv module, format_value), made here by hand."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow([format_value(row[c]) for c in columns])
    return buffer.getvalue()


def _mkdir(path: Path) -> Path:
    path.mkdir(parents=True, exist_ok=True)
    return path


def test_a_record_frame_is_what_the_docstring_says():
    payload = b'{"format":"x"}'
    record = records.frame(records.KIND_HEADER, payload)
    magic, kind, zero, length, crc, frame_crc = struct.unpack("<2sBBIII", record[:16])
    import zlib

    assert (magic, kind, zero, length) == (b"RJ", 1, 0, len(payload))
    assert crc == zlib.crc32(payload) and frame_crc == zlib.crc32(record[:12])
    assert record[16:] == payload


def test_the_tables_are_never_made_from_another_runs_journal(case, tmp_path):
    # The folder removed mid-run and the same command started there: the block reader
    # must not use the first run's offsets on the second run's journal.
    result = run_sweep(case, tmp_path / "o", workers=1)
    path = tmp_path / "o" / JOURNAL_NAME
    data = path.read_bytes()
    path.unlink()
    path.write_bytes(data)  # the same bytes, but another file
    with pytest.raises(FileNotFoundError, match="deleted or replaced"):
        write_point_tables(result, tmp_path, [*POINT_COLUMNS, "refined"], [], [], [])
    assert not (tmp_path / "points.csv").exists()
