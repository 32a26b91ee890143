r"""The rotor's names for Floquet modes: flap or lag, and the multi-blade family.

A mode is named from where the energy of its periodic mode shape lies
(:class:`rotorstab.floquet.modes.FloquetModes`): ``flap`` when most of it is in the
flap coordinates β, ``lag`` when in the lag coordinates ζ. In multi-blade coordinates
(:func:`~rotorstab.model.multiblade.mbc_coordinates`) the dominant family is named
too:

- ``collective`` (β₀, ζ₀) and ``differential`` (β_d, ζ_d, even b);
- a cyclic pair (β_nc, β_ns, ζ_nc, ζ_ns) is ``progressive`` or ``regressive`` from
  the rotating-frame frequency ω_R of the blade motion behind it: ω = ω_R + n/rev
  (progressive) or |ω_R − n/rev| (regressive). The sign comes from the whirl of the
  tip-path plane: with complex amplitudes (c, s) of the cosine and sine coordinates and
  resolved frequency ω > 0 it whirls forward (with the rotor) when
  :math:`|c + is| > |c - is|`; a forward whirl at ω is ω_R = ω − n, a backward one
  ω_R = −ω − n, and the mode is progressive when ω_R > 0. (So a soft in-plane rotor's
  regressive lag mode, ω_ζ < 1, whirls forward at 1 − ω_ζ.) For n ≥ 2 the name carries
  n (``progressive-2 lag``). A cyclic mode of zero frequency does not whirl: ``cyclic``.

Names read ``"collective lag"``, ``"regressive flap"``; for a single blade (or b
identical blades computed as one) just ``"flap"`` or ``"lag"``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from rotorstab.floquet import FloquetResult, PeriodicSystem
from rotorstab.floquet.modes import FloquetModes, floquet_modes
from rotorstab.model.multiblade import mbc_coordinates
from rotorstab.model.parameters import RotorParameters

__all__ = [
    "BLADE_COORDINATES",
    "RotorModes",
    "coordinate_groups",
    "degenerate_order",
    "mode_names",
    "rotor_modes",
]

#: Coordinates of the single-blade system, in state order.
BLADE_COORDINATES = ["beta", "zeta"]

_DOF = {"beta": "flap", "zeta": "lag"}
_PATTERN = re.compile(r"^(beta|zeta)(0|_d|(\d+)([cs]))?$")
#: Below this |ω| (per rev) a cyclic mode is taken not to whirl.
_STILL = 1e-9


@dataclass(frozen=True)
class RotorModes:
    """The Floquet modes of one rotor point with their names.

    Attributes
    ----------
    modes : FloquetModes
        The generic analysis (P = 1).
    names : list of str
        One name per exponent, in the order of ``result.exponents``.
    coordinates : list of str
        The displacement coordinates of the system, in state order.
    """

    modes: FloquetModes
    names: list[str]
    coordinates: list[str]

    @property
    def frequency(self) -> np.ndarray:
        """Resolved frequencies (per rev), shape (N,)."""
        return self.modes.frequency[0]

    @property
    def damping_ratio(self) -> np.ndarray:
        """Damping ratios −ν/|s|, shape (N,)."""
        return self.modes.damping_ratio[0]


#: Share of a mode's energy in the inflow states from which it is named ``inflow``.
INFLOW_SHARE = 0.2


def coordinates_of(params: RotorParameters, system: PeriodicSystem) -> list[str]:
    """The names of the system's coordinates: the blade's or the multi-blade ones.

    A first-order system that names its states (dynamic inflow: displacements, rates
    ``beta0'`` …, then ``nu0``, ``nus``, ``nuc``) has a rate counted with its
    displacement and the three inflow states as one family, ``inflow``.
    """
    names = getattr(system, "state_names", None)
    if names is not None and len(names) == system.n:
        out = []
        for name in names:
            name = name.rstrip("'")
            if name.startswith("nu"):
                name = "inflow"
            elif params.blades == 1 and name in ("beta0", "zeta0"):
                name = name[:-1]  # a single blade: the blade's own coordinates
            out.append(name)
        return out
    if system.n == 2:
        return list(BLADE_COORDINATES)
    names = mbc_coordinates(params.blades)
    if system.n >= len(names):
        return names + [f"q{i}" for i in range(len(names), system.n)]
    return [f"q{i}" for i in range(system.n)]


def _family(name: str) -> tuple[str, str | None, int]:
    """(family, dof, n) of a coordinate name: ("cyclic", "flap", 1) for zeta1s."""
    match = _PATTERN.match(name)
    if match is None:
        return name, None, 0
    dof = _DOF[match.group(1)]
    tail = match.group(2)
    if tail is None:
        return "blade", dof, 0
    if tail == "0":
        return "collective", dof, 0
    if tail == "_d":
        return "differential", dof, 0
    return "cyclic", dof, int(match.group(3))


def coordinate_groups(coordinates: list[str]) -> list[list[int]]:
    """Indices of each family (collective, each cyclic pair, differential, others).

    Passed to :func:`rotorstab.floquet.modes.floquet_modes` to separate the repeated
    multipliers of identical blades into family-pure modes.
    """
    groups: dict[tuple[str, int], list[int]] = {}
    for i, name in enumerate(coordinates):
        family, _, n = _family(name)
        groups.setdefault((family, n), []).append(i)
    return list(groups.values())


def mode_names(coordinates: list[str], modes: FloquetModes) -> list[list[str]]:
    """The name of every mode of P systems with these coordinates.

    Parameters
    ----------
    coordinates : list of str
        Displacement coordinates in state order (``beta``, ``zeta`` for a blade, the
        names of :func:`~rotorstab.model.multiblade.mbc_coordinates` in multi-blade
        coordinates; any other name is a family of its own).
    modes : FloquetModes
        Energies, shapes and resolved frequencies, shape (P, N, n).

    Returns
    -------
    list of list of str
        ``names[p][j]`` for exponent j of system p; ``""`` where the mode has no
        finite energy (a failed eigenvector).
    """
    info = [_family(c) for c in coordinates]
    flap = np.array([d == "flap" for _, d, _ in info])
    lag = np.array([d == "lag" for _, d, _ in info])
    cells = coordinate_groups(coordinates)
    energy = np.asarray(modes.energy)
    P, N, n = energy.shape
    # Energy per family and per degree of freedom, all modes at once: (P, N, cells).
    member = np.zeros((n, len(cells)))
    for c, cell in enumerate(cells):
        member[cell, c] = 1.0
    with np.errstate(invalid="ignore"):
        family_energy = energy @ member
        is_flap = energy[..., flap].sum(axis=-1) >= energy[..., lag].sum(axis=-1)
    finite = np.all(np.isfinite(energy), axis=-1)
    best = np.argmax(np.nan_to_num(family_energy, nan=-1.0), axis=-1)
    # The wake's states are not measured in the blades' units, and an inflow mode drives
    # the blades (γ/2 times its states) while they drive it only σ-weakly: a mode with
    # INFLOW_SHARE of its energy in the inflow states is the wake's.
    for c, cell in enumerate(cells):
        if info[cell[0]][0] == "inflow":
            with np.errstate(invalid="ignore"):
                best = np.where(family_energy[..., c] >= INFLOW_SHARE, c, best)
    if all(family == "blade" and dof is not None for family, dof, _ in info):
        # A single blade's coordinates: one family, the name is the dominant dof.
        return np.where(finite, np.where(is_flap, "flap", "lag"), "").tolist()
    out: list[list[str]] = []
    # Python lists: the loop below reads single elements, which numpy makes slow.
    finite_rows, best_rows, flap_rows = finite.tolist(), best.tolist(), is_flap.tolist()
    for p in range(P):
        row = []
        for j in range(N):
            if not finite_rows[p][j]:
                row.append("")
                continue
            cell = cells[best_rows[p][j]]
            family, dof, order = info[cell[0]]
            if dof is None:  # a coordinate the rotor does not name (e.g. an inflow state)
                row.append(family)
                continue
            dof = "flap" if flap_rows[p][j] else "lag"
            if family == "blade":
                row.append(dof)
                continue
            if family == "cyclic":
                family = _whirl(
                    coordinates, cell, modes.shape[p, j], float(modes.frequency[p, j]), order
                )
            row.append(f"{family} {dof}")
        out.append(row)
    return out


def _whirl(coordinates: list[str], cell: list[int], shape: np.ndarray, omega: float, n: int) -> str:
    """progressive, regressive (with -n for n ≥ 2) or cyclic (no whirl)."""
    forward = backward = 0.0
    for dof in ("beta", "zeta"):
        c = coordinates.index(f"{dof}{n}c") if f"{dof}{n}c" in coordinates else None
        s = coordinates.index(f"{dof}{n}s") if f"{dof}{n}s" in coordinates else None
        if c is None or s is None or c not in cell or s not in cell:
            continue
        forward += abs(shape[c] + 1j * shape[s]) ** 2
        backward += abs(shape[c] - 1j * shape[s]) ** 2
    suffix = f"-{n}" if n >= 2 else ""
    if not np.isfinite(omega) or abs(omega) <= _STILL or forward == backward:
        return f"cyclic{suffix}"
    # The whirl's signed frequency in the fixed frame (forward positive) is the blade's
    # rotating-frame frequency plus n: above n/rev the blade's mode runs forward.
    whirl = abs(omega) if (forward > backward) == (omega > 0) else -abs(omega)
    progressive = whirl - n > 0
    return ("progressive" if progressive else "regressive") + suffix


def rotor_modes(
    params: RotorParameters, system: PeriodicSystem, result: FloquetResult
) -> RotorModes:
    """Resolved frequencies, damping ratios and names of every mode of one rotor point.

    Parameters
    ----------
    params : RotorParameters
        The point (its ``blades`` names multi-blade coordinates).
    system : PeriodicSystem
        From :func:`rotorstab.model.build_system` (blade or multi-blade system).
    result : FloquetResult
        ``floquet(system, ...)``.

    Returns
    -------
    RotorModes

    Examples
    --------
    >>> from rotorstab import floquet
    >>> from rotorstab.model import RotorParameters, build_system
    >>> params = RotorParameters(mu=0.0, p=1.1, omega_zeta=0.7)
    >>> system = build_system(params)
    >>> modes = rotor_modes(params, system, floquet(system))
    >>> sorted(set(modes.names))
    ['flap', 'lag']
    """
    coordinates = coordinates_of(params, system)
    modes = floquet_modes(system, result, groups=coordinate_groups(coordinates))
    return RotorModes(modes=modes, names=mode_names(coordinates, modes)[0], coordinates=coordinates)


#: Order of the multi-blade families within a set of equal multipliers (identical,
#: uncoupled blades repeat every blade multiplier b times, once per family).
_FAMILY_RANK = {"collective": 0, "regressive": 1, "progressive": 2, "cyclic": 3}
_NAME = re.compile(r"^(collective|regressive|progressive|cyclic|differential)(?:-(\d+))? ")


def _family_rank(name: str | None) -> int:
    match = _NAME.match(name or "")
    if match is None:
        return 0  # blade modes and unnamed ones: no reordering among them
    family, order = match.group(1), int(match.group(2) or 1)
    if family == "differential":
        return 10_000
    return 1 + 4 * (order - 1) + _FAMILY_RANK[family]


def degenerate_order(multipliers: np.ndarray, names: list[str]) -> list[int]:
    """A permutation that makes the order of equal multipliers independent of rounding.

    b identical, uncoupled blades in multi-blade coordinates have every multiplier b
    times (collective, cyclic, differential: the same blade motion), and its copies
    agree only to rounding, so the sort by real part puts them, and a cluster's
    conjugate, in an order rounding decides (and the critical mode with it). Within
    each cluster of multipliers equal up to conjugation (within the mode analysis'
    ``1e-7`` of the largest) the positions it occupies are refilled: positive (or
    zero) imaginary part first, then collective, regressive, progressive, cyclic (n =
    1, 2, …), differential; the rest of the order is kept.

    Parameters
    ----------
    multipliers : ndarray of complex, shape (N,)
        In the order of the exponents.
    names : list of str
        Mode names in the same order.

    Returns
    -------
    list of int
        Indices into the current order (the identity when nothing is degenerate).
    """
    lam = np.asarray(multipliers, dtype=complex)
    size = len(lam)
    finite = np.isfinite(lam)
    if size < 2 or not np.any(finite):
        return list(range(size))
    top = float(np.abs(lam[finite]).max())
    near = (np.abs(lam[:, None] - lam[None, :]) <= 1e-7 * top) | (
        np.abs(lam[:, None] - np.conj(lam)[None, :]) <= 1e-7 * top
    )
    near &= finite[:, None] & finite[None, :]
    near |= np.eye(size, dtype=bool)
    # Connected components by repeated squaring of the adjacency (sizes are tens).
    reach = near
    while True:
        wider = (reach.astype(np.int64) @ reach.astype(np.int64)) > 0
        if np.array_equal(wider, reach):
            break
        reach = wider
    label = np.argmax(reach, axis=1)  # each member's smallest connected index
    order = list(range(size))
    for cluster in np.unique(label[np.bincount(label, minlength=size)[label] > 1]):
        members = np.flatnonzero(label == cluster).tolist()
        ranked = sorted(
            members,
            key=lambda i: (bool(lam[i].imag < -1e-7 * top), _family_rank(names[i]), i),
        )
        for position, i in zip(members, ranked, strict=True):
            order[position] = i
    return order
