"""CSV tables of a sweep: one row per grid point, per exponent, per boundary point.

Conventions, the same in every file (so a reader needs one parser):

- a header row with the column names, then one row per record, in a fixed column order;
- floats as Python's ``repr`` (the shortest string that reads back to the same double,
  at most 17 significant digits), so ``float(field) == value`` exactly;
- a missing value (``None``, or NaN should one slip through) is an empty field: NaN is
  never written as a number; infinities are written ``inf`` / ``-inf``;
- booleans as ``true`` / ``false``; integers in decimal; strings as they are (quoted by
  the :mod:`csv` module only when they contain a comma, quote or newline).
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Iterable, Iterator, Mapping, Sequence
from numbers import Integral, Real
from pathlib import Path
from typing import Any

import numpy as np

from rotorstab.output.atomic import atomic_open

__all__ = ["boundary_columns", "boundary_rows", "format_value", "write_csv"]


def _float_text(value: float) -> str:
    if math.isfinite(value):
        return repr(value)
    return "" if math.isnan(value) else ("inf" if value > 0 else "-inf")


#: Fast paths for the exact built-in types (almost every field of a large sweep): the
#: same strings as the general rules of :func:`format_value`, without its ABC checks.
_FAST: dict[type, Any] = {
    float: _float_text,
    str: str,
    int: str,
    bool: lambda value: "true" if value else "false",
    type(None): lambda value: "",
}


def format_value(value: Any) -> str:
    """One CSV field for ``value`` (see the module docstring for the conventions).

    Examples
    --------
    >>> [format_value(v) for v in (None, True, 3, 0.1, float("nan"), -float("inf"), "ok")]
    ['', 'true', '3', '0.1', '', '-inf', 'ok']
    """
    if value is None:
        return ""
    fast = _FAST.get(type(value))
    if fast is not None:
        return fast(value)
    # bool before Integral: True is an int in Python.
    if isinstance(value, bool | np.bool_):
        return "true" if value else "false"
    if isinstance(value, Integral):
        return str(int(value))
    if isinstance(value, Real):
        x = float(value)
        if math.isnan(x):
            return ""
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return repr(x)
    return str(value)


def check_row(row: Mapping[str, Any], wanted: set[str], name: str, number: int) -> None:
    """Raise ValueError unless row ``number`` of table ``name`` has exactly the columns."""
    if row.keys() != wanted:
        missing = sorted(wanted - set(row))
        extra = sorted(set(row) - wanted)
        raise ValueError(
            f"{name}: row {number} does not match the columns"
            f" (missing {missing}, unexpected {extra})"
        )


def write_csv(
    path: str | os.PathLike[str],
    rows: Iterable[Mapping[str, Any]],
    columns: Sequence[str],
) -> Path:
    """Write ``rows`` under the header ``columns`` to ``path``, atomically.

    Parameters
    ----------
    path : str or PathLike
        Destination file.
    rows : iterable of mappings
        Each must hold every column; extra keys are an error too, so that a column
        added upstream is not silently dropped.
    columns : sequence of str
        Column order.

    Returns
    -------
    Path
        ``path``.
    """
    columns = list(columns)
    wanted = set(columns)
    with atomic_open(path, "w", newline="") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(columns)
        for number, row in enumerate(rows):
            check_row(row, wanted, Path(path).name, number)
            writer.writerow(
                [_FAST.get(type(v), format_value)(v) for v in map(row.__getitem__, columns)]
            )
    return Path(path)


def boundary_columns(
    other_keys: Sequence[str], plane: Sequence[str] = ("p", "omega_zeta")
) -> list[str]:
    """Columns of boundary.csv: ``curve``, the other parameters, the plane's (y, x) keys.

    ``other_keys`` are every parameter but the plane's (swept or fixed: each row carries
    the whole operating point, so that a file read on its own is complete).
    """
    return ["curve", *other_keys, *plane]


def boundary_rows(
    boundaries: Iterable[Any],
    other_keys: Sequence[str],
    plane: Sequence[str] = ("p", "omega_zeta"),
    constants: dict[str, Any] | None = None,
) -> Iterator[dict[str, Any]]:
    """One row per point of each :class:`~rotorstab.sweep.runner.BoundaryCurve`, in order.

    Made as they are written: a 10⁶-point map has ~3·10⁴ of them, ~0.5 kB each as a dict.

    ``plane`` is (y, x): the curve's ``y`` and ``x`` coordinates go to those columns. A
    key of ``other_keys`` is taken from the curve's fixed values (a swept parameter),
    else from ``constants`` (a parameter the case fixes).
    """
    constants = constants or {}
    y_key, x_key = plane
    for curve in boundaries:
        fixed = {key: curve.fixed.get(key, constants.get(key)) for key in other_keys}
        ys = np.asarray(curve.y if curve.y is not None else curve.p)
        xs = np.asarray(curve.x if curve.x is not None else curve.omega_zeta)
        for y, x in zip(ys, xs, strict=True):
            yield {"curve": curve.curve, **fixed, y_key: y, x_key: x}
