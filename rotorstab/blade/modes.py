"""Natural modes of a rotating blade: solve, classify by energy, track over speed."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from scipy.optimize import linear_sum_assignment

from rotorstab.blade.fe import FIELDS, BladeModel
from rotorstab.errors import ConfigError, ConvergenceError

__all__ = ["MODE_TYPES", "FanData", "Modes", "fan", "natural_modes"]

#: Mode types, named after the field holding most of the mode's kinetic energy.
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
        Each mode's kinetic energy fractions in the fields of :data:`MODE_TYPES`.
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
    try:
        lam, shapes = scipy.linalg.eigh(stiffness, model.mass, subset_by_index=[0, count - 1])
    except np.linalg.LinAlgError as exc:
        raise ConvergenceError(f"blade eigenproblem at {rpm:g} rpm failed: {exc}") from None
    # Eigenvalues again as Rayleigh quotients of the energy sums (M-orthonormal shapes):
    # accurate to rounding of the mode's own strain, not of K's largest entry (a hinged
    # blade's flapping under EI = 10⁶ m Ω² R⁴ gets its p² to 1e-8, not to 1e-2).
    lam = model.energy(shapes, omega)
    order = np.argsort(lam)
    lam, shapes = lam[order], shapes[:, order]
    if lam[0] < -1e-8 * max(omega**2, abs(lam[-1])):
        raise ConvergenceError(
            f"{model.blade.source}: at {rpm:g} rpm the blade diverges (ω² = {lam[0]:.3g} "
            "rad²/s² < 0): its stiffness is below the centrifugal softening"
        )
    energy = np.stack(
        [np.einsum("ik,ij,jk->k", shapes * (model.field == f)[:, None], model.mass,
                   shapes * (model.field == f)[:, None]) for f in range(len(FIELDS))],
        axis=1,
    )  # fmt: skip
    energy /= energy.sum(axis=1, keepdims=True)
    return Modes(rpm=float(rpm), omega=np.sqrt(np.maximum(lam, 0.0)), shapes=shapes, energy=energy)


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


def fan(model: BladeModel, rpms: np.ndarray, count: int = 6) -> FanData:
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
    for i, rpm in enumerate(rpms):
        modes = natural_modes(model, rpm, extra)
        if previous is None:
            order = np.arange(count)
        else:
            overlap = (previous.T @ model.mass @ modes.shapes) ** 2  # (count, extra)
            _, order = linear_sum_assignment(-overlap)
        omega[i] = modes.omega[order]
        kinds = modes.types
        types.append([kinds[j] for j in order])
        previous = modes.shapes[:, order]
    return FanData(rpm=rpms, omega=omega, types=types)
