"""The binary records of a sweep's journal (``journal.bin``): framing, encoding, decoding.

A journal is a sequence of records, each a 16-byte frame and a payload::

    frame:   b"RJ" | kind (u8) | 0 (u8) | payload length (u32) | CRC-32 of the payload (u32)
             | CRC-32 of the frame's first 12 bytes (u32)             (little-endian)
    payload: kind 1 (header): the header as UTF-8 JSON
             kind 2 (entry):  one finished point, laid out as below

An entry's payload begins with a block of fixed size (:data:`FIXED`), so that a run of
records is decoded into numpy arrays without a Python object per number::

    index (i64) | present (u64) | in_slot (u64) | n_exp (u16) | flags (u16)
    | shape_total (u32) | rest_length (u32) | one float64 per ROW_FLOATS key
    then: n_exp x 5 float64 (real, imag, modulus, frequency, damping_ratio; NaN = None)
    | n_exp x u16 (each shape's length) | shape_total float64 (the shapes, concatenated)
    | rest_length bytes of UTF-8 JSON: [values of the row's other keys, mode names]

``present`` has bit k set when the row has key ``ROW_KEYS[k]``; ``in_slot`` bit k says
where its value is: a float key's value is in its float64 slot (then it is a finite or
infinite Python float: a row never holds NaN), the ``index`` key equals the entry's
index; every other value is in the JSON list, in the row's key order. Floats are their
8 bytes, so every number reads back exactly (-0.0 included), and the row keeps its key
order. An entry that does not fit this layout (another key order, a key not in
ROW_KEYS, an exponent that is not five numbers, a name and a shape) is stored whole as
JSON (flag :data:`WHOLE`), exactly as read: the layout is a fast path, never a
restriction.

A record is complete when its frame is intact (magic, frame CRC) and its payload is all
there with a matching CRC. :func:`scan` applies the journal's rules: an incomplete last
record (a kill mid-write) is a torn tail, so is a tail of zeros (a crash that extended
the file before writing it) and a last record whose payload CRC fails; any other bad
record is damage.
"""

from __future__ import annotations

import functools
import json
import math
import struct
import zlib
from collections.abc import Callable, Iterator
from typing import Any, BinaryIO

import numpy as np

from rotorstab.sweep.point import POINT_COLUMNS

__all__ = [
    "FIXED",
    "FRAME",
    "KIND_ENTRY",
    "KIND_HEADER",
    "ROW_FLOATS",
    "ROW_KEYS",
    "Block",
    "RecordError",
    "decode_entry",
    "encode_entry",
    "encode_header",
    "frame",
    "read_block",
    "read_record",
    "scan",
]

FRAME = struct.Struct("<2sBBIII")
MAGIC = b"RJ"
KIND_HEADER = 1
KIND_ENTRY = 2

#: Keys a row may hold in the compact layout, in their order in a row (a blade case's
#: ``rpm`` last, as :func:`rotorstab.sweep.point.empty_row` adds it).
ROW_KEYS: list[str] = [*POINT_COLUMNS, "rpm"]
_NOT_FLOAT = {
    "index", "blades", "hinge", "inertia", "trim", "inflow", "critical_mode", "stable",
    "status", "reason", "method", "work",
}  # fmt: skip
#: Row keys with a float64 slot (their value, when a float, is stored there).
ROW_FLOATS: list[str] = [k for k in ROW_KEYS if k not in _NOT_FLOAT]
_BIT = {key: 1 << k for k, key in enumerate(ROW_KEYS)}
_SLOT = {key: j for j, key in enumerate(ROW_FLOATS)}
_INDEX_BIT = _BIT["index"]

#: Flags of an entry: stored whole as JSON; refined point (``"refined": true``).
WHOLE = 1
REFINED = 2

FIXED = np.dtype(
    [
        ("index", "<i8"), ("present", "<u8"), ("in_slot", "<u8"), ("n_exp", "<u2"),
        ("flags", "<u2"), ("shape_total", "<u4"), ("rest_length", "<u4"),
        ("floats", "<f8", (len(ROW_FLOATS),)),
    ]
)  # fmt: skip
_FIXED_HEAD = struct.Struct("<qQQHHII")
_FLOATS = struct.Struct(f"<{len(ROW_FLOATS)}d")
_FRAME_DTYPE = np.dtype(
    [("magic", "S2"), ("kind", "u1"), ("zero", "u1"), ("length", "<u4"), ("crc", "<u4"),
     ("frame_crc", "<u4")]
)  # fmt: skip
_NAN = math.nan
_JSON = json.JSONEncoder(separators=(",", ":"), allow_nan=False, ensure_ascii=False)


class RecordError(ValueError):
    """A record that is not a complete, intact journal record."""


# ----------------------------------------------------------------------------- framing
def frame(kind: int, payload: bytes) -> bytes:
    """One record: the frame of ``payload`` followed by it."""
    head = struct.pack("<2sBBII", MAGIC, kind, 0, len(payload), zlib.crc32(payload))
    return head + struct.pack("<I", zlib.crc32(head)) + payload


def encode_header(header: dict[str, Any]) -> bytes:
    """The header record (JSON payload)."""
    return frame(KIND_HEADER, _JSON.encode(header).encode())


def _frame_at(data: bytes | memoryview, at: int) -> tuple[int, int, int] | None:
    """(kind, length, payload crc) of an intact frame at ``at``; None if damaged."""
    magic, kind, zero, length, crc, frame_crc = FRAME.unpack_from(data, at)
    if magic != MAGIC or zero != 0 or frame_crc != zlib.crc32(data[at : at + 12]):
        return None
    return kind, length, crc


# ----------------------------------------------------------------------------- entries
def encode_entry(entry: dict[str, Any]) -> bytes:
    """One entry as a record (compact layout when it fits, else whole as JSON).

    Raises
    ------
    ValueError
        A value JSON cannot hold (NaN or infinity outside a float slot), as before.
    """
    payload = _compact(entry)
    if payload is None:
        text = _JSON.encode(entry).encode()
        index = entry.get("index")
        if type(index) is not int or not -(2**63) <= index < 2**63:
            index = -1  # (the index in the fixed part only speeds reading up)
        payload = _FIXED_HEAD.pack(index, 0, 0, 0, WHOLE, 0, len(text))
        payload += bytes(8 * len(ROW_FLOATS)) + text
    return frame(KIND_ENTRY, payload)


def _compact(entry: dict[str, Any]) -> bytes | None:
    """The compact payload of ``entry``, or None when it does not fit the layout."""
    index, row, exponents = entry.get("index"), entry.get("row"), entry.get("exponents")
    flags = 0
    if len(entry) == 4 and entry.get("refined") is True:
        flags = REFINED
    elif len(entry) != 3:
        return None
    if type(index) is not int or type(row) is not dict or type(exponents) is not list:
        return None
    if not 0 <= index < 2**63:
        return None
    present = in_slot = 0
    floats = [0.0] * len(ROW_FLOATS)
    rest: list[Any] = []
    last = -1
    for key, value in row.items():
        bit = _BIT.get(key)
        if bit is None or bit <= last:  # a key outside the layout, or out of order
            return None
        last = bit
        present |= bit
        slot = _SLOT.get(key)
        if slot is not None and type(value) is float and value == value:
            floats[slot] = value
            in_slot |= bit
        elif bit == _INDEX_BIT and type(value) is int and value == index:
            in_slot |= bit
        else:
            rest.append(value)
    numbers: list[float] = []
    lengths: list[int] = []
    shapes: list[float] = []
    modes: list[Any] = []
    for item in exponents:
        if type(item) is not list or len(item) != 7:
            return None
        for value in item[:5]:
            if value is None:
                numbers.append(_NAN)
            elif type(value) is float and value == value:
                numbers.append(value)
            else:
                return None
        mode, shape = item[5], item[6]
        if not (mode is None or type(mode) is str) or type(shape) is not list:
            return None
        for value in shape:
            if type(value) is not float or value != value:
                return None
        lengths.append(len(shape))
        shapes.extend(shape)
        modes.append(mode)
    if len(exponents) > 0xFFFF or max(lengths, default=0) > 0xFFFF:
        return None
    text = _JSON.encode([rest, modes]).encode()
    count = len(exponents)
    return b"".join(
        (
            _FIXED_HEAD.pack(index, present, in_slot, count, flags, len(shapes), len(text)),
            _FLOATS.pack(*floats),
            struct.pack(f"<{5 * count}d", *numbers),
            struct.pack(f"<{count}H", *lengths),
            struct.pack(f"<{len(shapes)}d", *shapes),
            text,
        )
    )


def decode_entry(payload: bytes | memoryview) -> dict[str, Any]:
    """The entry of a record's payload (the exact values that were encoded).

    Raises
    ------
    RecordError
        The payload is not an entry of this layout.
    """
    try:
        index, present, in_slot, count, flags, shape_total, rest_length = _FIXED_HEAD.unpack_from(
            payload, 0
        )
        at = FIXED.itemsize
        if flags & WHOLE:
            entry = json.loads(bytes(payload[at : at + rest_length]))
            if not isinstance(entry, dict):
                raise RecordError("not an entry")
            return entry
        floats = _FLOATS.unpack_from(payload, _FIXED_HEAD.size)
        numbers = struct.unpack_from(f"<{5 * count}d", payload, at)
        at += 40 * count
        lengths = struct.unpack_from(f"<{count}H", payload, at)
        at += 2 * count
        shapes = list(struct.unpack_from(f"<{shape_total}d", payload, at))
        at += 8 * shape_total
        if at + rest_length != len(payload):
            raise RecordError("payload length does not match its layout")
        rest, modes = json.loads(bytes(payload[at:]))
    except (struct.error, ValueError, TypeError) as exc:
        raise RecordError(f"not a journal entry ({exc})") from None
    keys, gather, n_rest = _plan(present, in_slot)
    if len(rest) != n_rest or len(modes) != count:
        raise RecordError("row values or mode names do not match the layout")
    source = [index, *floats, *rest]
    row = dict(zip(keys, map(source.__getitem__, gather), strict=True))
    values = [None if v != v else v for v in numbers]
    exponents = []
    start = 0
    for j in range(count):
        stop = start + lengths[j]
        exponents.append([*values[5 * j : 5 * j + 5], modes[j], shapes[start:stop]])
        start = stop
    entry = {"index": index, "row": row, "exponents": exponents}
    if flags & REFINED:
        entry["refined"] = True
    return entry


@functools.lru_cache(maxsize=256)
def _plan(present: int, in_slot: int) -> tuple[tuple[str, ...], tuple[int, ...], int]:
    """How a row with these masks is rebuilt: its keys, where each value is, rest count.

    Positions are into ``[index, *floats, *rest]``.
    """
    keys, gather = [], []
    n_rest = 0
    for key in ROW_KEYS:
        bit = _BIT[key]
        if not present & bit:
            continue
        keys.append(key)
        if in_slot & bit:
            gather.append(0 if bit == _INDEX_BIT else 1 + _SLOT[key])
        else:
            gather.append(1 + len(ROW_FLOATS) + n_rest)
            n_rest += 1
    return tuple(keys), tuple(gather), n_rest


# ----------------------------------------------------------------------------- reading
def read_record(fh: BinaryIO, offset: int) -> tuple[int, bytes]:
    """(kind, payload) of the intact record at ``offset`` of an open journal.

    Raises
    ------
    RecordError
        No complete, intact record there.
    """
    fh.seek(offset)
    head = fh.read(FRAME.size)
    if len(head) != FRAME.size or (found := _frame_at(head, 0)) is None:
        raise RecordError(f"no journal record at byte {offset}")
    kind, length, crc = found
    payload = fh.read(length)
    if len(payload) != length or zlib.crc32(payload) != crc:
        raise RecordError(f"the journal record at byte {offset} is damaged")
    return kind, payload


def scan(
    fh: BinaryIO,
    on_record: Callable[[int, bytes, int], None],
    chunk: int = 1 << 22,
) -> tuple[int, bool]:
    """Walk the records of a journal, handing each intact one to ``on_record``.

    ``on_record(kind, payload, offset)``. Reads ``chunk`` bytes at a time.

    Returns
    -------
    good : int
        Length of the intact part (the records before a torn tail).
    torn : bool
        Whether a torn tail follows it (to be cut off).

    Raises
    ------
    RecordError
        A damaged record other than the last (``args[1]``: its byte offset).
    """
    buffer = b""
    base = 0  # file offset of buffer[0]
    at = 0  # position in buffer
    eof = False
    while True:
        if len(buffer) - at < FRAME.size or (not eof and len(buffer) - at < chunk):
            more = fh.read(chunk)
            buffer = buffer[at:] + more
            base += at
            at = 0
            eof = not more
        left = len(buffer) - at
        if left == 0:
            return base + at, False
        if left < FRAME.size:
            return base + at, True  # a kill inside the frame
        found = _frame_at(buffer, at)
        if found is None:
            if not any(buffer[at:]) and _zeros_to_end(fh):
                return base + at, True  # a tail the file system extended but never wrote
            raise RecordError("damaged frame", base + at)
        kind, length, crc = found
        end = at + FRAME.size + length
        while end > len(buffer) and not eof:
            more = fh.read(max(chunk, end - len(buffer)))
            buffer += more
            eof = not more
        if end > len(buffer):
            return base + at, True  # a kill inside the payload
        payload = buffer[at + FRAME.size : end]
        if zlib.crc32(payload) != crc:
            if end == len(buffer) and (eof or not fh.read(1)):
                return base + at, True  # the last record, not all of it written
            raise RecordError("damaged record", base + at)
        on_record(kind, payload, base + at)
        at = end


def _zeros_to_end(fh: BinaryIO) -> bool:
    """Whether the rest of ``fh`` (from where it is) is zeros."""
    while block := fh.read(1 << 20):
        if any(block):
            return False
    return True


class Block:
    """A run of entries read at once: their fixed parts as arrays, the rest as bytes.

    Attributes
    ----------
    fixed : ndarray of FIXED, shape (n,)
    exponents : ndarray of float64, shape (m, 5)
        Every exponent of every entry in order (NaN where None); only for compact entries.
    rest : list of bytes
        Each entry's JSON part (the whole entry when ``fixed["flags"] & WHOLE``).
    """

    def __init__(
        self,
        fixed: np.ndarray,
        exponents: np.ndarray,
        rest: list[bytes],
        data: bytes = b"",
        spans: list[tuple[int, int]] | None = None,
    ) -> None:
        self.fixed = fixed
        self.exponents = exponents
        self.rest = rest
        self._data = data
        self._spans = spans or []

    def __len__(self) -> int:
        return len(self.fixed)

    def entries(self) -> Iterator[dict[str, Any]]:
        """The block's entries decoded one by one (for entries off the fast path)."""
        for start, stop in self._spans:
            yield decode_entry(self._data[start:stop])


def read_block(fh: BinaryIO, offsets: np.ndarray, gap: int = 1 << 16) -> Block:
    """Read the entry records at ``offsets`` (any order) into a :class:`Block`.

    Records close together in the file (gaps under ``gap`` bytes) are read with one
    read; the fixed parts and the exponents are then gathered with numpy.

    Raises
    ------
    RecordError
        An offset where no intact entry record is.
    """
    offsets = np.asarray(offsets, dtype=np.int64)
    n = len(offsets)
    if n == 0:
        return Block(np.zeros(0, FIXED), np.zeros((0, 5)), [])
    order = np.argsort(offsets, kind="stable")
    sorted_offsets = offsets[order]
    pieces: list[bytes] = []
    where = np.empty(n, dtype=np.int64)  # position of each record in the joined data
    size = 0
    # Runs of nearby records: one read each.
    breaks = np.flatnonzero(np.diff(sorted_offsets) > gap) + 1
    for first, stop in zip([0, *breaks.tolist()], [*breaks.tolist(), n], strict=True):
        lo = int(sorted_offsets[first])
        hi = int(sorted_offsets[stop - 1])
        fh.seek(hi)
        head = fh.read(FRAME.size)
        if len(head) != FRAME.size:
            raise RecordError(f"no journal record at byte {hi}")
        fh.seek(lo)
        data = fh.read(hi - lo + FRAME.size + FRAME.unpack(head)[3])
        pieces.append(data)
        where[order[first:stop]] = sorted_offsets[first:stop] - lo + size
        size += len(data)
    data = b"".join(pieces) if len(pieces) > 1 else pieces[0]
    raw = np.frombuffer(data, dtype=np.uint8)
    if int(where.max()) + FRAME.size + FIXED.itemsize > len(raw):
        raise RecordError("a journal record is cut short")
    frames = raw[where[:, None] + np.arange(FRAME.size)].view(_FRAME_DTYPE)[:, 0]
    if not (np.all(frames["magic"] == MAGIC) and np.all(frames["kind"] == KIND_ENTRY)):
        raise RecordError("an offset does not point at a journal entry")
    lengths = frames["length"].astype(np.int64)
    ends = where + FRAME.size + lengths
    if int(ends.max()) > len(raw):
        raise RecordError("a journal record is cut short")
    body = where + FRAME.size
    fixed = raw[body[:, None] + np.arange(FIXED.itemsize)].view(FIXED)[:, 0]
    whole = (fixed["flags"] & WHOLE) != 0
    count = np.where(whole, 0, fixed["n_exp"]).astype(np.int64)
    # The exponents: 40 bytes each, right after the fixed part.
    total = int(count.sum())
    if total:
        before = np.concatenate(([0], np.cumsum(count)[:-1]))
        at = np.repeat(body + FIXED.itemsize - 40 * before, count) + 40 * np.arange(total)
        exponents = raw[at[:, None] + np.arange(40)].view("<f8").reshape(total, 5)
    else:
        exponents = np.zeros((0, 5))
    rest_at = ends - fixed["rest_length"].astype(np.int64)
    rest = [data[a:b] for a, b in zip(rest_at.tolist(), ends.tolist(), strict=True)]
    spans = list(zip(body.tolist(), ends.tolist(), strict=True))
    return Block(fixed, exponents, rest, data, spans)


def entries_of(fh: BinaryIO, offsets: list[int]) -> Iterator[dict[str, Any]]:
    """The entries at ``offsets`` of an open journal, in that order."""
    for offset in offsets:
        kind, payload = read_record(fh, offset)
        if kind != KIND_ENTRY:
            raise RecordError(f"the journal record at byte {offset} is not an entry")
        yield decode_entry(payload)


# ----------------------------------------------------------------------------- whole files
def record_spans(data: bytes) -> list[tuple[int, int]]:
    """(offset, length) of each intact record at the start of a journal's bytes."""
    spans = []
    at = 0
    while at + FRAME.size <= len(data) and (found := _frame_at(data, at)) is not None:
        end = at + FRAME.size + found[1]
        if end > len(data) or zlib.crc32(data[at + FRAME.size : end]) != found[2]:
            break
        spans.append((at, end - at))
        at = end
    return spans


def read_journal(path: Any) -> list[dict[str, Any]]:
    """Every record of a journal file decoded: the header (a dict), then the entries.

    For people and tests (``python -c "from rotorstab.sweep.records import read_journal;
    print(read_journal('journal.bin')[0])"``); stops at the first record that is not
    intact.
    """
    with open(path, "rb") as fh:
        data = fh.read()
    out = []
    for offset, length in record_spans(data):
        kind, payload = data[offset + 2], data[offset + FRAME.size : offset + length]
        out.append(json.loads(payload) if kind == KIND_HEADER else decode_entry(payload))
    return out


def write_journal(path: Any, items: list[dict[str, Any]]) -> None:
    """Write a journal file: ``items[0]`` as the header, the others as entries."""
    blobs = [encode_header(items[0]), *(encode_entry(e) for e in items[1:])]
    with open(path, "wb") as fh:
        fh.write(b"".join(blobs))
