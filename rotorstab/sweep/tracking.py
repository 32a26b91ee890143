"""Mode tracking along a line of points: each mode one continuous line.

Along a 1-D sweep (or each line of a grid in its fastest continuous key) the modes of
neighbouring points are matched by an optimal assignment
(:func:`rotorstab.floquet.modes.assign`) of the cost

    1 − MAC(shape_a, shape_b) + |s_a − s_b|,

MAC the modal assurance criterion of the mode shapes (the eigenvectors' displacement
parts, kept in the journal) and s = ν + iω the exponent with its resolved frequency (per
rev). The MAC term keeps a flap and a lag mode apart where their frequencies cross; the
exponent term tells apart modes of similar shape. A pair with a cost above
:data:`NEW_TRACK` is not the same mode: the mode of the new point starts a track of its
own. Of a complex-conjugate pair only the member of positive resolved frequency is
tracked (the other is its mirror image).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rotorstab.floquet.modes import assign, mac

__all__ = ["NEW_TRACK", "LineTracks", "PointModes", "Track", "line_tracks", "track_modes"]

#: Above this cost a match is refused and a new track begins.
NEW_TRACK = 1.5
_ENTRY_KEYS = ("real", "imag", "modulus", "frequency", "damping_ratio", "mode", "shape")


@dataclass(frozen=True)
class PointModes:
    """The modes of one point of a line.

    Attributes
    ----------
    x : float
        The point's value of the line's key.
    exponents : ndarray of complex, shape (N,)
        Principal exponents (NaN where missing).
    frequency, damping_ratio : ndarray, shape (N,)
        Resolved frequency (per rev) and −ν/|s|.
    names : list of str
    shapes : list of ndarray or None
        Mode shapes (complex, unit norm); None where the point has none.
    """

    x: float
    exponents: np.ndarray
    frequency: np.ndarray
    damping_ratio: np.ndarray
    names: list[str]
    shapes: list[np.ndarray | None]

    @classmethod
    def from_entries(cls, x: float, exponents: Sequence[Sequence[Any]]) -> PointModes:
        """From journal exponent rows (or dicts with the same keys and ``shape``).

        A journal row is ``[real, imag, modulus, frequency, damping_ratio, mode, shape]``.
        """
        real, imag, freq, zeta, names, shapes = [], [], [], [], [], []
        for e in exponents:
            if isinstance(e, dict):
                values = [e.get(k) for k in _ENTRY_KEYS]
            else:
                values = list(e) + [None] * (7 - len(e))
            r, i, _, f, z, name, shape = values[:7]
            real.append(_num(r))
            imag.append(_num(i))
            freq.append(_num(f))
            zeta.append(_num(z))
            names.append(name or "")
            if shape:
                a = np.asarray(shape, dtype=float)
                shapes.append(a[0::2] + 1j * a[1::2])
            else:
                shapes.append(None)
        return cls(
            x=float(x),
            exponents=np.array(real) + 1j * np.array(imag),
            frequency=np.array(freq),
            damping_ratio=np.array(zeta),
            names=names,
            shapes=shapes,
        )

    def tracked(self) -> list[int]:
        """Indices of the exponents that are tracked (one per conjugate pair)."""
        s = self.exponents
        keep = []
        for j in range(len(s)):
            if not (np.isfinite(s[j]) and np.isfinite(self.frequency[j])):
                continue
            if self.frequency[j] < 0.0:
                mirror = np.abs(s - np.conj(s[j])) <= 1e-9 * max(1.0, abs(s[j]))
                mirror[j] = False
                if mirror.any():
                    continue
            keep.append(j)
        return keep


@dataclass
class Track:
    """One mode followed along a line.

    Attributes
    ----------
    label : str
        The name it has at most of its points (numbered when two tracks share one).
    x : list of float
    nu, frequency, damping_ratio : list of float
    names : list of str
        The name at each point (a mode may change character along the line).
    """

    label: str
    x: list[float] = field(default_factory=list)
    nu: list[float] = field(default_factory=list)
    frequency: list[float] = field(default_factory=list)
    damping_ratio: list[float] = field(default_factory=list)
    names: list[str] = field(default_factory=list)
    shape: np.ndarray | None = None
    last: complex = 0j

    def add(self, point: PointModes, j: int) -> None:
        """Append exponent j of ``point`` to the track."""
        s = point.exponents[j]
        self.x.append(point.x)
        self.nu.append(float(s.real))
        self.frequency.append(float(point.frequency[j]))
        self.damping_ratio.append(float(point.damping_ratio[j]))
        self.names.append(point.names[j])
        self.last = complex(s.real, point.frequency[j])
        if point.shapes[j] is not None:
            self.shape = point.shapes[j]


def _num(value: Any) -> float:
    return math.nan if value is None else float(value)


def _cost(tracks: list[Track], point: PointModes, members: list[int]) -> np.ndarray:
    cost = np.empty((len(tracks), len(members)))
    for a, track in enumerate(tracks):
        for b, j in enumerate(members):
            s = complex(point.exponents[j].real, point.frequency[j])
            c = abs(s - track.last)
            shape = point.shapes[j]
            if track.shape is not None and shape is not None and track.shape.size == shape.size:
                c += 1.0 - float(mac(track.shape, shape)[0, 0])
            cost[a, b] = c
    return cost


def track_modes(points: Iterable[PointModes]) -> list[Track]:
    """Follow every mode along a line of points (in the given order).

    Parameters
    ----------
    points : iterable of PointModes
        Points ordered along the line; a point without exponents (failed) ends no track
        (the next point is matched against the last one seen).

    Returns
    -------
    list of Track
        In the order the tracks begin; labels made unique.
    """
    tracks: list[Track] = []
    alive: list[Track] = []
    for point in points:
        members = point.tracked()
        if not members:
            continue
        new_alive: list[Track] = []
        taken: set[int] = set()
        if alive:
            cost = _cost(alive, point, members)
            rows, cols = assign(cost)
            for a, b in zip(rows, cols, strict=True):
                if cost[a, b] <= NEW_TRACK:
                    alive[a].add(point, members[b])
                    new_alive.append(alive[a])
                    taken.add(b)
        for b, j in enumerate(members):
            if b not in taken:
                track = Track(label="")
                track.add(point, j)
                tracks.append(track)
                new_alive.append(track)
        alive = new_alive
    _label(tracks)
    return tracks


def _label(tracks: list[Track]) -> None:
    seen: Counter[str] = Counter()
    for track in tracks:
        named = [n for n in track.names if n]
        base = Counter(named).most_common(1)[0][0] if named else "mode"
        seen[base] += 1
        track.label = base if seen[base] == 1 else f"{base} ({seen[base]})"


@dataclass(frozen=True)
class LineTracks:
    """The tracked modes of one line of a sweep.

    Attributes
    ----------
    key : str
        The line's key (the fastest continuous swept key).
    fixed : dict
        The values of the other swept keys on this line.
    tracks : list of Track
    x : ndarray
        The key's values of the points on the line (grid order).
    max_real : ndarray
        Largest real exponent of each point (NaN where it failed).
    """

    key: str
    fixed: dict[str, Any]
    tracks: list[Track]
    x: np.ndarray
    max_real: np.ndarray


def line_key(case: Any) -> str | None:
    """The fastest continuous swept key of a case (None when none is swept)."""
    from rotorstab.model import PARAMETERS

    numeric = [
        k for k in case.swept()
        if (k in PARAMETERS and PARAMETERS[k].kind != "choice") or k == "rpm"  # blade cases
    ]  # fmt: skip
    if "rpm" in numeric:  # a blade case (sweep/blade_case.py): along its rotor speed
        return "rpm"
    return numeric[-1] if numeric else None


def line_tracks(result: Any, key: str | None = None) -> list[LineTracks]:
    """Tracked modes along every line of a sweep's grid in ``key``.

    Parameters
    ----------
    result : SweepResult
        With a journal-backed store (mode shapes available) or hand-built rows
        (tracked by exponents alone).
    key : str, optional
        Default :func:`line_key`.

    Returns
    -------
    list of LineTracks
        One per combination of the other swept keys, in grid order.
    """
    case = result.case
    key = key or line_key(case)
    if key is None:
        return []
    others = [k for k in case.swept() if k != key]
    lines: dict[tuple, list[tuple[float, PointModes | None, float]]] = {}
    for row, exponents in _points(result):
        fixed = tuple(row[k] for k in others)
        nu = row.get("max_real_exponent")
        modes = PointModes.from_entries(row[key], exponents) if exponents else None
        lines.setdefault(fixed, []).append(
            (float(row[key]), modes, math.nan if nu is None else float(nu))
        )
    out = []
    for fixed, members in lines.items():
        members.sort(key=lambda m: m[0])
        tracks = track_modes(m for _, m, _ in members if m is not None)
        out.append(
            LineTracks(
                key=key,
                fixed=dict(zip(others, fixed, strict=True)),
                tracks=tracks,
                x=np.array([m[0] for m in members]),
                max_real=np.array([m[2] for m in members]),
            )
        )
    return out


def _points(result: Any) -> Iterable[tuple[dict[str, Any], list]]:
    """(row, exponent rows) of each point, in grid order."""
    store = getattr(result, "store", None)
    if store is not None:
        for entry in store.entries():
            yield entry["row"], entry["exponents"]
        return
    by_index: dict[int, list] = {}
    for e in result.exponents:
        by_index.setdefault(int(e["index"]), []).append(e)
    for row in result.points:
        yield row, by_index.get(int(row["index"]), [])
