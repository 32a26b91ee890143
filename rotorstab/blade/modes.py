"""Natural modes of a rotating blade: solve, classify by energy, track over speed."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg
from scipy.optimize import linear_sum_assignment

from rotorstab.blade.fe import COARSE_ELEMENTS, BladeModel
from rotorstab.errors import ConfigError, ConvergenceError
from rotorstab.floquet import single_threaded_blas

__all__ = ["MODE_TYPES", "FanData", "Modes", "fan", "natural_modes"]

#: Mode types, named after the field holding most of the mode's energy (flap: out of the
#: rotor plane; lag: in it; bending strain counted about the section's principal axes).
MODE_TYPES = ("axial", "lag", "flap", "torsion")


@dataclass(frozen=True)
class Modes:
    """The lowest natural modes at one rotor speed.

    Attributes
    ----------
    rpm : float
    omega : ndarray, shape (k,)
        Natural frequencies ω (rad/s), ascending.
    shapes : ndarray, shape (n, k)
        Mode shapes over the model's free degrees of freedom, M-orthonormal.
    energy : ndarray, shape (k, 4)
        Each mode's energy fractions in the fields of :data:`MODE_TYPES` (kinetic plus
        potential, :meth:`BladeModel.field_energy`).
    """

    rpm: float
    omega: np.ndarray
    shapes: np.ndarray
    energy: np.ndarray

    @property
    def types(self) -> list[str]:
        """Each mode's type: the field with the largest share of its kinetic energy."""
        return [MODE_TYPES[i] for i in np.argmax(self.energy, axis=1)]

    @property
    def hz(self) -> np.ndarray:
        """Frequencies in Hz, shape (k,)."""
        return self.omega / (2 * np.pi)

    @property
    def per_rev(self) -> np.ndarray:
        """Frequencies over the rotor speed, shape (k,) (inf at 0 rpm)."""
        speed = self.rpm * np.pi / 30.0
        with np.errstate(divide="ignore"):
            return np.where(speed > 0, self.omega / speed if speed > 0 else np.inf, np.inf)

    def first(self, kind: str) -> int | None:
        """Index of the lowest mode of type ``kind``, or None."""
        return next((i for i, t in enumerate(self.types) if t == kind), None)


def natural_modes(model: BladeModel, rpm: float, count: int = 6) -> Modes:
    """The ``count`` lowest natural modes at ``rpm`` (rev/min).

    Parameters
    ----------
    model : BladeModel
    rpm : float
        Rotor speed, ≥ 0.
    count : int
        Number of modes (at most the number of degrees of freedom).

    Returns
    -------
    Modes

    Raises
    ------
    ConvergenceError
        A mode has ω² < 0: the blade diverges statically at this speed (e.g. axial
        stiffness below the centrifugal softening).
    """
    if not (np.isfinite(rpm) and rpm >= 0):
        raise ConfigError(f"rpm: {rpm!r}; allowed: a speed ≥ 0 (rev/min)")
    n = model.mass.shape[0]
    count = min(count, n)
    omega = rpm * np.pi / 30.0
    stiffness = model.stiffness(omega)
    # Shift and invert: M q = μ (K + s M) q, μ = 1/(ω² + s), the lowest modes being the
    # largest μ. Solved directly, K q = ω² M q loses the lowest modes to K's stiffest
    # entries (a hinged blade with EI = 10⁸ m Ω² R⁴ got p² = 0.91 instead of 1.375);
    # inverted, they are the best conditioned. s > 0 keeps K + s M positive where K has
    # rigid-body modes; 2 Ω² covers the centrifugal softening of lag, axial and torsion.
    sparse = scipy.sparse.issparse(model.mass)
    rough = _coarse_eigenvalues(model, omega, count) if sparse else None
    shift = _shift(model, stiffness, omega, rough)
    lam = shapes = None
    for _ in range(4):
        try:
            lam, shapes = _lowest(model.mass, stiffness, shift, count)
        except (np.linalg.LinAlgError, RuntimeError):
            shift *= 100.0  # K + s M not positive: a mode below -s (divergent)?
            continue
        break
    if lam is None:
        raise ConvergenceError(
            f"{model.blade.source}: at {rpm:g} rpm the blade eigenproblem has no positive "
            "shift: the blade diverges (stiffness below the centrifugal softening)"
        )
    # Eigenvalues again as Rayleigh quotients of the energy sums (M-orthonormal shapes):
    # accurate to rounding of the mode's own strain, not of K's largest entry.
    lam = model.energy(shapes, omega)
    order = np.argsort(lam)
    lam, shapes = lam[order], shapes[:, order]
    if lam[0] < -1e-8 * max(omega**2, abs(lam[-1])):
        raise ConvergenceError(
            f"{model.blade.source}: at {rpm:g} rpm the blade diverges (ω² = {lam[0]:.3g} "
            "rad²/s² < 0): its stiffness is below the centrifugal softening"
        )
    if rough is not None:
        _check_bound(model, rpm, lam, rough)
    energy = model.field_energy(shapes, omega, np.maximum(lam, 0.0))
    return Modes(rpm=float(rpm), omega=np.sqrt(np.maximum(lam, 0.0)), shapes=shapes, energy=energy)


#: The shift of a sparse model, as a fraction of the coarse model's highest wanted ω².
COARSE_SHIFT_FRACTION = 0.1


#: A sparse model's ω² may exceed the coarse model's by this fraction (rounding) before
#: the solution counts as lost to rounding.
BOUND_SLACK = 1e-6
#: ... and a nearly rigid mode's ω² may differ from it by this fraction either way.
RIGID_SLACK = 1e-4


def _coarse_eigenvalues(model: BladeModel, omega: float, count: int) -> np.ndarray | None:
    """The ``count`` lowest ω² (ascending) of a :data:`COARSE_ELEMENTS`-element model.

    Of the same blade at ``omega`` (rad/s), solved densely; None if that fails. A
    conforming finite element's ω² bound the exact ones from above and fall as the
    mesh is refined, so these bound a fine model's too.
    """
    rough_model = model.coarse
    rough_stiffness = rough_model.stiffness(omega)
    try:
        rough, _ = _lowest(
            rough_model.mass, rough_stiffness, _dense_shift(rough_model, rough_stiffness, omega),
            min(count, rough_model.mass.shape[0]),
        )  # fmt: skip
    except (np.linalg.LinAlgError, RuntimeError):
        return None
    return np.sort(rough)


def _dense_shift(model: BladeModel, stiffness: Any, omega: float) -> float:
    """``2 Ω² + 1e-6 mean(K_ii / M_ii)``: a dense model's shift (see :func:`_shift`)."""
    diag = stiffness.diagonal() / model.mass.diagonal()
    return 2 * omega**2 + 1e-6 * float(np.mean(np.abs(diag)))


def _shift(model: BladeModel, stiffness: Any, omega: float, rough: np.ndarray | None) -> float:
    """The shift s of ``K q = ω² M q`` at ``omega`` (rad/s).

    ``stiffness`` is ``model.stiffness(omega)``; ``rough`` the coarse model's ω² of a
    sparse model (:func:`_coarse_eigenvalues`), None for a dense one.

    Dense models: ``2 Ω² + 1e-6 mean(K_ii / M_ii)``, far above the lowest ω² but harmless
    to a direct solver. That term grows as h⁻⁴ with the mesh, and a Lanczos solver
    converges with the spread of μ = 1/(ω² + s) over the wanted modes: at 1,024
    elements (s ≈ 1.7e9 rad²/s² against ω₁² ≈ 1e3) ARPACK took 3 s a speed, at 2,000
    elements 400 s. Sparse models therefore take ``2 Ω²`` plus a tenth of the highest
    wanted ω² of the coarse model (a few milliseconds): 0.25 s at 1,024 elements and
    1.3 s at 2,000.
    """
    top = float(np.max(rough)) if rough is not None and len(rough) else 0.0
    if top > 0:
        return 2 * omega**2 + COARSE_SHIFT_FRACTION * top
    return _dense_shift(model, stiffness, omega)


def _check_bound(model: BladeModel, rpm: float, lam: np.ndarray, rough: np.ndarray) -> None:
    """Raise ConvergenceError where a sparse model's ω² exceed the coarse bound.

    Fine meshes of blades whose stiffness spans many decades (a stiff hinged blade:
    rigid modes at ω² ≈ Ω², elastic ones at 10¹⁰ Ω²) leave the sparse solver's shapes to
    rounding, and their frequencies rise above what 16 elements give (EI = 10¹⁰ m Ω² R⁴,
    1,000 elements: p = 1.232 instead of 1.0387): an error, not a wrong table.
    """
    k = min(len(lam), len(rough))
    top = float(np.max(rough[:k], initial=0.0))
    strained = rough[:k] > 1e-12 * top
    change = np.where(strained, (lam[:k] - rough[:k]) / np.where(strained, rough[:k], 1.0), 0.0)
    # Modes 10⁶ times below the highest wanted one are those of a nearly rigid blade:
    # any mesh has them to about that ratio, so they may not fall far below it either.
    rigid = strained & (rough[:k] < 1e-6 * top)
    excess = np.where(rigid, np.abs(change) * (BOUND_SLACK / RIGID_SLACK), change)
    worst = int(np.argmax(excess)) if k else 0
    if k and excess[worst] > BOUND_SLACK:
        elements = len(model.nodes) - 1
        raise ConvergenceError(
            f"{model.blade.source}: at {rpm:g} rpm and {elements} elements mode {worst + 1}'s "
            f"ω² came out {change[worst]:+.2g} (relative) from that of a "
            f"{COARSE_ELEMENTS}-element model, which bounds it: the stiffness spans too "
            "many decades for double precision at this mesh; use fewer elements (up to "
            "about 180 are solved densely)"
        )


def _lowest(mass, stiffness, shift: float, count: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``count`` lowest (ω², M-orthonormal shapes) of ``K q = ω² M q``, shifted by s."""
    n = mass.shape[0]
    if scipy.sparse.issparse(mass):
        # Shift-invert Lanczos about -s: the eigenvalues nearest it are the lowest.
        # A fixed start vector: ARPACK's own is random, and the frequencies of a fine,
        # ill-conditioned model differed from run to run (S-5 at 2,000 elements: 41.08356,
        # 41.08405, 41.08392 Hz in three runs).
        start = np.random.default_rng(0).standard_normal(n)
        lam, shapes = scipy.sparse.linalg.eigsh(
            stiffness.tocsc(), k=count, M=mass, sigma=-shift, which="LM", v0=start
        )
        order = np.argsort(lam)
        lam, shapes = lam[order], shapes[:, order]
        shapes = shapes / np.sqrt(np.sum(shapes * (mass @ shapes), axis=0))
        return lam, shapes
    with single_threaded_blas():
        mu, shapes = scipy.linalg.eigh(
            mass, stiffness + shift * mass, subset_by_index=[n - count, n - 1]
        )
    # From (K + s M)- to M-orthonormal shapes, lowest ω² first.
    return 1.0 / mu[::-1] - shift, shapes[:, ::-1] / np.sqrt(mu[::-1])


@dataclass(frozen=True)
class FanData:
    """Modes tracked over rotor speed.

    Attributes
    ----------
    rpm : ndarray, shape (s,)
    omega : ndarray, shape (s, k)
        ``omega[i, j]``: frequency (rad/s) of tracked mode j at ``rpm[i]``; mode j is the
        j-th lowest at the first speed and followed by its shape (not its rank) after.
    types : list of list of str, shape (s, k)
        Each tracked mode's type at each speed.
    """

    rpm: np.ndarray
    omega: np.ndarray
    types: list[list[str]]

    def rigid(self) -> tuple[np.ndarray, np.ndarray]:
        """The equivalent rigid blade's path: (p, ω_ζ) per rev at each speed, shape (s,).

        The lowest tracked flap and lag frequencies over the speed; NaN at 0 rpm or
        where no tracked mode has that type.
        """
        out = np.full((2, len(self.rpm)), np.nan)
        for i, rpm in enumerate(self.rpm):
            if rpm <= 0:
                continue
            for row, kind in enumerate(("flap", "lag")):
                hits = [w for w, t in zip(self.omega[i], self.types[i], strict=True) if t == kind]
                if hits:
                    out[row, i] = min(hits) / (rpm * np.pi / 30.0)
        return out[0], out[1]


def fan(
    model: BladeModel,
    rpms: np.ndarray,
    count: int = 6,
    progress: Callable[[int, int], None] | None = None,
) -> FanData:
    """Track the ``count`` lowest modes over the speeds ``rpms`` (in the given order).

    At each speed ``count + 4`` modes are computed and each tracked mode continues as the
    one whose shape it matches best: the assignment maximizing the summed squared
    M-weighted overlaps (the modal assurance criterion) with the previous speed's shapes,
    so modes that cross or veer keep their identity.

    Parameters
    ----------
    model : BladeModel
    rpms : ndarray, shape (s,)
    count : int
    progress : callable, optional
        ``progress(done, total)`` after each speed (a fine model takes seconds a speed).

    Returns
    -------
    FanData
    """
    rpms = np.asarray(rpms, dtype=float)
    extra = min(count + 4, model.mass.shape[0])
    count = min(count, extra)
    omega = np.empty((len(rpms), count))
    types: list[list[str]] = []
    previous = None
    speeds = []
    with single_threaded_blas():
        for rpm in rpms:
            speeds.append(natural_modes(model, rpm, extra))
            if progress is not None:
                progress(len(speeds), len(rpms))
    for i, modes in enumerate(speeds):
        if previous is None:
            order = np.arange(count)
        else:
            overlap = (previous.T @ (model.mass @ modes.shapes)) ** 2  # (count, extra)
            _, order = linear_sum_assignment(-overlap)
        omega[i] = modes.omega[order]
        kinds = modes.types
        types.append([kinds[j] for j in order])
        previous = modes.shapes[:, order]
    return FanData(rpm=rpms, omega=omega, types=types)
