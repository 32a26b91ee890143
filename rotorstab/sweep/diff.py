"""``rotorstab diff OLD NEW``: two result folders compared point by point.

What is compared (``tol`` is one number T for both kinds of value):

- **points** of ``points.csv``, matched by their parameter values (never by row order or
  ``index``): points only in one folder, status changes (``ok``, ``unstable``,
  ``suspect``, ``failed``), and ``|Δ max_real_exponent| > T`` (1/rev);
- **boundary points** of ``boundary.csv``: a point of either folder's boundary farther
  than T from the other folder's boundary (the distance to its polylines in the
  p–ω_ζ plane, per rev, within the same values of the other swept parameters).

Floats are matched within a millionth of the grid spacing of their axis (of the value
itself on a one-value axis), so ``0.30000000000000004`` is the other folder's ``0.3``.
Columns other than the parameters, ``status`` and ``max_real_exponent`` are ignored
(folders written by other versions may carry more); a parameter column only one folder
has is compared at its default (the other folder's version knew no other value).
Rows with ``refined`` true (points added by adaptive refinement, whose positions follow
the boundary found) are not compared as points; the boundary comparison covers what
they decide. Their number is reported.

Outcome: *equal* (within T), *different*, or *not comparable*: the folders hold
different grids (the axes' values differ; the common points are still compared and
reported) or no point in common. A folder that is not a result folder at all
(no readable ``points.csv``) raises :class:`DiffError`.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rotorstab.errors import ConfigError

__all__ = ["DEFAULT_TOL", "DiffError", "DiffResult", "Difference", "diff_folders"]

#: Default T: far above the run-to-run noise of one build (none: rows are identical),
#: below what a change in the model or a method would move.
DEFAULT_TOL = 1e-6
#: Relative match of floats on one axis (of its spacing).
_MATCH = 1e-6
_TRUE = ("true", "1", "yes")
_PLANE = ("p", "omega_zeta")


class DiffError(ConfigError):
    """A folder cannot be compared at all (missing, not a result folder, malformed)."""


@dataclass(frozen=True)
class Difference:
    """One row of diff.csv.

    Attributes
    ----------
    kind : str
        ``only_old``, ``only_new``, ``status``, ``exponent``, ``boundary_old`` (a point
        of OLD's boundary farther than T from NEW's) or ``boundary_new``.
    values : dict
        Parameter values of the point (for boundary points: p, ω_ζ and the other swept
        keys of its curve).
    old_status, new_status : str or None
    old_nu, new_nu : float or None
        Largest real exponent in each folder (1/rev).
    delta : float or None
        ``new_nu - old_nu``.
    distance : float or None
        Of a boundary point to the other folder's boundary (per rev).
    """

    kind: str
    values: dict[str, Any]
    old_status: str | None = None
    new_status: str | None = None
    old_nu: float | None = None
    new_nu: float | None = None
    delta: float | None = None
    distance: float | None = None


@dataclass
class DiffResult:
    """The comparison of two folders.

    Attributes
    ----------
    old, new : Path
    tol : float
    keys : list of str
        Parameter columns (matched on).
    common, only_old, only_new : int
        Point counts.
    status_changes, exponent_changes : int
        Among the common points.
    largest_delta : float
        Largest |Δ max_real_exponent| over common points with both numbers (0 if none).
    boundary_points : tuple of int
        Boundary points compared in (OLD, NEW).
    boundary_moved : int
        Boundary points of either folder farther than T from the other's boundary.
    largest_move : float
        Largest distance of a boundary point to the other boundary, moved or not (0 if
        none; inf for a curve family only in one folder).
    grid_notes : list of str
        How the grids differ (empty when they are the same).
    notes : list of str
        Other facts (refined rows ignored, a boundary.csv in one folder only, ...).
    differences : list of Difference
    """

    old: Path
    new: Path
    tol: float
    keys: list[str]
    common: int = 0
    only_old: int = 0
    only_new: int = 0
    status_changes: int = 0
    exponent_changes: int = 0
    largest_delta: float = 0.0
    boundary_points: tuple[int, int] = (0, 0)
    boundary_moved: int = 0
    largest_move: float = 0.0
    grid_notes: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    differences: list[Difference] = field(default_factory=list)

    @property
    def comparable(self) -> bool:
        """Same grid and at least one common point."""
        return not self.grid_notes and self.common > 0

    @property
    def equal(self) -> bool:
        """Comparable and no difference beyond T."""
        return self.comparable and not self.differences

    @property
    def exit_code(self) -> int:
        """0 equal within T, 1 different, 2 not comparable."""
        return 2 if not self.comparable else (0 if self.equal else 1)


# ----------------------------------------------------------------------------- reading
@dataclass
class _Folder:
    path: Path
    keys: list[str]
    rows: list[tuple[tuple, str, float]]  # (parameter values, status, max_real_exponent)
    refined: int
    boundary: list[dict[str, str]] | None
    boundary_keys: list[str]


def _read_csv(path: Path, what: str) -> tuple[list[str], list[dict[str, str]]]:
    try:
        with path.open(newline="", encoding="utf-8") as handle:
            reader = csv.DictReader(handle)
            rows = list(reader)
            return list(reader.fieldnames or []), rows
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise DiffError(f"{path}: cannot read {what} ({exc}); allowed: a CSV file") from None


def _read_folder(path: Path) -> _Folder:
    from rotorstab.model import PARAMETERS
    from rotorstab.sweep.point import PARAMETER_COLUMNS  # the inputs (controls are trim outputs)

    if not path.is_dir():
        raise DiffError(f"{path}: not a folder; allowed: a result folder of rotorstab sweep")
    points = path / "points.csv"
    if not points.is_file():
        raise DiffError(
            f"{points}: not found (not a result folder); allowed: a folder written by"
            " rotorstab sweep (points.csv, boundary.csv, ...)"
        )
    header, raw = _read_csv(points, "points.csv")
    keys = [k for k in PARAMETER_COLUMNS if k in header]
    missing = [c for c in ("status", "max_real_exponent") if c not in header]
    if not keys or missing:
        need = ", ".join(missing) if missing else "parameter columns"
        raise DiffError(f"{points}: no {need} column; allowed: a points.csv of rotorstab sweep")
    rows, refined = [], 0
    for number, row in enumerate(raw, start=2):  # line 1 is the header
        if str(row.get("refined") or "").strip().lower() in _TRUE:
            refined += 1
            continue
        values = tuple(_value(PARAMETERS[k].kind, row.get(k), points, number, k) for k in keys)
        rows.append((values, str(row.get("status") or ""), _float(row.get("max_real_exponent"))))
    boundary, boundary_keys = None, []
    if (path / "boundary.csv").is_file():
        bheader, boundary = _read_csv(path / "boundary.csv", "boundary.csv")
        if not set(_PLANE) <= set(bheader):
            raise DiffError(
                f"{path / 'boundary.csv'}: no p and omega_zeta columns;"
                " allowed: a boundary.csv of rotorstab sweep"
            )
        boundary_keys = [k for k in PARAMETER_COLUMNS if k in bheader and k not in _PLANE]
    return _Folder(path, keys, rows, refined, boundary, boundary_keys)


def _value(kind: str, text: str | None, path: Path, line: int, key: str) -> Any:
    text = (text or "").strip()
    try:
        if kind == "float":
            value = float(text)
            if math.isfinite(value):
                return value
        elif kind == "int":
            return int(float(text))
        elif text:
            return text
    except ValueError:
        pass
    raise DiffError(f"{path}:{line}: {key}: {text!r} is not a parameter value; allowed: a number")


def _float(text: str | None) -> float:
    try:
        return float(text) if text not in (None, "") else math.nan
    except ValueError:
        return math.nan


def _axis_snapper(old: Sequence[Any], new: Sequence[Any], kind: str):
    """Map a NEW value to the OLD axis value it matches (itself when none does)."""
    olds = sorted(set(old))
    if kind != "float" or not olds or not new:
        return lambda v: v
    scales = []
    for axis in (olds, sorted(set(new))):
        steps = np.diff(np.asarray(axis, dtype=float))
        scales.append(steps.min() if steps.size else max(abs(axis[0]), 1e-300))
    tol = _MATCH * min(scales)
    grid = np.asarray(olds, dtype=float)

    def snap(v: float) -> float:
        i = int(np.argmin(np.abs(grid - v)))
        return olds[i] if abs(grid[i] - v) <= tol else v

    return snap


# ----------------------------------------------------------------------------- comparing
def diff_folders(old: str | Path, new: str | Path, tol: float = DEFAULT_TOL) -> DiffResult:
    """Compare two result folders of ``rotorstab sweep``.

    Parameters
    ----------
    old, new : str or Path
        Result folders (each with a points.csv; boundary.csv when p and ω_ζ are swept).
    tol : float
        T: the largest |Δ max_real_exponent| (1/rev) and the largest distance of a
        boundary point to the other boundary (per rev) that count as equal. ≥ 0.

    Returns
    -------
    DiffResult

    Raises
    ------
    DiffError
        A folder is missing, not a result folder, or malformed.
    """
    if not (isinstance(tol, int | float) and math.isfinite(tol) and tol >= 0):
        raise DiffError(f"--tol {tol!r} is not allowed; allowed: a number >= 0, e.g. 1e-6")
    a, b = _read_folder(Path(old)), _read_folder(Path(new))
    from rotorstab.model import PARAMETERS

    common = [k for k in a.keys if k in b.keys]
    out = DiffResult(Path(old), Path(new), float(tol), common)
    for name, folder in (("OLD", a), ("NEW", b)):
        _restrict(folder, common, name, out)
    kinds = [PARAMETERS[k].kind for k in a.keys]
    snaps = [
        _axis_snapper([r[0][j] for r in a.rows], [r[0][j] for r in b.rows], kind)
        for j, kind in enumerate(kinds)
    ]
    old_rows = _by_point(a)
    new_rows = _by_point(b, snaps)
    _grid_notes(out, old_rows, new_rows)
    for name, folder in (("OLD", a), ("NEW", b)):
        if folder.refined:
            out.notes.append(f"{folder.refined} refined rows of {name} not compared as points")
    _compare_points(out, old_rows, new_rows)
    _compare_boundaries(out, a, b, dict(zip(a.keys, snaps, strict=True)))
    return out


def _compare_points(out: DiffResult, old_rows: dict, new_rows: dict) -> None:
    """Points only in one folder, status changes, then |Δν| > T among equal statuses."""
    tol = out.tol
    for point, (status, nu) in old_rows.items():
        values = dict(zip(out.keys, point, strict=True))
        if point not in new_rows:
            out.only_old += 1
            out.differences.append(Difference("only_old", values, status, None, _num(nu)))
            continue
        out.common += 1
        new_status, new_nu = new_rows[point]
        delta = new_nu - nu if math.isfinite(nu) and math.isfinite(new_nu) else math.nan
        if nu == new_nu:  # equal infinities too
            delta = 0.0
        if math.isfinite(delta):
            out.largest_delta = max(out.largest_delta, abs(delta))
        kind = None
        if status != new_status:
            out.status_changes += 1
            kind = "status"
        elif not (math.isnan(nu) and math.isnan(new_nu)) and not abs(delta) <= tol:
            out.exponent_changes += 1
            kind = "exponent"
        if kind:
            out.differences.append(
                Difference(kind, values, status, new_status, _num(nu), _num(new_nu), _num(delta))
            )
    for point, (status, nu) in new_rows.items():
        if point not in old_rows:
            out.only_new += 1
            values = dict(zip(out.keys, point, strict=True))
            out.differences.append(Difference("only_new", values, None, status, None, _num(nu)))


def _restrict(folder: _Folder, keys: list[str], name: str, out: DiffResult) -> None:
    """Drop parameter columns the other folder lacks (written by another version).

    Such a parameter did not exist for the other folder, which computed it at its
    default: only the rows at the default are comparable.
    """
    from rotorstab.model import PARAMETERS

    for key in [k for k in folder.keys if k not in keys]:
        j = folder.keys.index(key)
        default = PARAMETERS[key].default
        kept = [r for r in folder.rows if r[0][j] == default]
        note = f"{key}: a column of {name} only; its rows at the default {default} are compared"
        (out.notes if len(kept) == len(folder.rows) else out.grid_notes).append(note)
        folder.rows = [(v[:j] + v[j + 1 :], st, nu) for v, st, nu in kept]
        folder.keys = folder.keys[:j] + folder.keys[j + 1 :]


def _num(x: float) -> float | None:
    return None if math.isnan(x) else float(x)


def _by_point(folder: _Folder, snaps=None) -> dict[tuple, tuple[str, float]]:
    out: dict[tuple, tuple[str, float]] = {}
    for values, status, nu in folder.rows:
        if snaps is not None:
            values = tuple(s(v) for s, v in zip(snaps, values, strict=True))
        if values in out:
            shown = ", ".join(f"{k}={v}" for k, v in zip(folder.keys, values, strict=True))
            raise DiffError(
                f"{folder.path / 'points.csv'}: the point {shown} appears twice;"
                " allowed: one row per grid point"
            )
        out[values] = (status, nu)
    return out


def _grid_notes(out: DiffResult, old_rows: dict, new_rows: dict) -> None:
    """Say how the grids differ, axis by axis (nothing when they are the same)."""
    for j, key in enumerate(out.keys):
        olds = {p[j] for p in old_rows}
        news = {p[j] for p in new_rows}
        if olds != news:
            common = len(olds & news)
            out.grid_notes.append(
                f"{key}: {len(olds)} values in OLD, {len(news)} in NEW, {common} in common"
                + _examples(" only in OLD: ", olds - news)
                + _examples(" only in NEW: ", news - olds)
            )
    if not out.grid_notes and set(old_rows) != set(new_rows):
        out.notes.append("same axes, but not every grid point is in both folders")
    if not set(old_rows) & set(new_rows):
        out.grid_notes.append("no point in common")


def _examples(prefix: str, values: set) -> str:
    if not values:
        return ""
    shown = sorted(values, key=str)[:4]
    more = ", ..." if len(values) > 4 else ""
    return (
        f";{prefix}{', '.join(f'{v:g}' if isinstance(v, float) else str(v) for v in shown)}{more}"
    )


def _compare_boundaries(out: DiffResult, a: _Folder, b: _Folder, snaps: dict) -> None:
    if a.boundary is None and b.boundary is None:
        return
    if a.boundary is None or b.boundary is None:
        which = "OLD" if a.boundary is not None else "NEW"
        out.notes.append(f"boundary.csv only in {which}")
    old = _curves(a.boundary or [], a.boundary_keys, {})
    new = _curves(b.boundary or [], b.boundary_keys, snaps)
    out.boundary_points = (sum(len(c) for g in old.values() for c in g),
                           sum(len(c) for g in new.values() for c in g))  # fmt: skip
    for side, mine, theirs in (("old", old, new), ("new", new, old)):
        for fixed, curves in mine.items():
            points = np.concatenate(curves) if curves else np.empty((0, 2))
            distance = _distances(points, theirs.get(fixed, []))
            moved = distance > out.tol
            if distance.size:
                out.largest_move = max(out.largest_move, float(distance.max()))
            out.boundary_moved += int(moved.sum())
            for (p, w), d in zip(points[moved], distance[moved], strict=True):
                values = {**dict(fixed), "p": float(p), "omega_zeta": float(w)}
                out.differences.append(Difference(f"boundary_{side}", values, distance=float(d)))


def _curves(rows: list[dict[str, str]], keys: list[str], snaps: dict) -> dict[tuple, list]:
    """``{((key, value), ...): [array (n, 2) of (p, ω_ζ) per curve]}``, in file order."""
    from rotorstab.model import PARAMETERS

    groups: dict[tuple, dict[str, list]] = {}
    for line, row in enumerate(rows, start=2):
        fixed = []
        for k in keys:
            v = _value(PARAMETERS[k].kind, row.get(k), Path("boundary.csv"), line, k)
            fixed.append((k, snaps.get(k, lambda x: x)(v)))
        xy = (_float(row.get("p")), _float(row.get("omega_zeta")))
        if not all(map(math.isfinite, xy)):
            continue  # not a point of the plane (a malformed row): nothing to compare
        groups.setdefault(tuple(fixed), {}).setdefault(str(row.get("curve")), []).append(xy)
    return {
        fixed: [np.asarray(c, dtype=float) for c in curves.values()]
        for fixed, curves in groups.items()
    }


def _distances(points: np.ndarray, curves: list[np.ndarray]) -> np.ndarray:
    """Distance of each point, shape (n, 2), to the nearest polyline (inf when none)."""
    best = np.full(len(points), np.inf)
    for curve in curves:
        start = curve[:-1] if len(curve) > 1 else curve
        end = curve[1:] if len(curve) > 1 else curve
        seg = end - start
        length2 = np.einsum("ij,ij->i", seg, seg)
        for lo in range(0, len(points), 512):  # bounded memory: 512 x segments at a time
            chunk = points[lo : lo + 512, None, :]
            rel = chunk - start[None, :, :]
            with np.errstate(invalid="ignore", divide="ignore"):
                t = np.where(length2 > 0, np.einsum("ijk,jk->ij", rel, seg) / length2, 0.0)
            t = np.clip(np.nan_to_num(t), 0.0, 1.0)
            nearest = start[None, :, :] + t[:, :, None] * seg[None, :, :]
            d = np.sqrt(((chunk - nearest) ** 2).sum(axis=2)).min(axis=1)
            best[lo : lo + 512] = np.minimum(best[lo : lo + 512], d)
    return best
