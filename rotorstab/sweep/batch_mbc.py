"""Many multi-blade grid points per call: the vectorized path of ``full_mbc`` sweeps.

The counterpart of :mod:`rotorstab.sweep.batch` for b ≥ 2 blades in multi-blade
coordinates: a stack of points of one hinge, inertia and blade count is trimmed and
linearized by :mod:`rotorstab.model.batch`, transformed to the nonrotating system by
:func:`rotorstab.model.mbc_batch.mbc_series_batch`, and Floquet-analysed by
:func:`rotorstab.floquet.batch.direct_fourier_batch` over the reduced period 2π/r of
identical blades (r = b for odd b, b/2 for even b; as the scalar path's ``repeats``).
The exponents are then those of the full revolution, exactly as the scalar path
forms them (:func:`rotorstab.floquet.base.analyse`): real parts from the reduced-period
multipliers, imaginary parts from their r-th powers, sorted the same way. The modes
are analysed over the full revolution and named in multi-blade coordinates
(collective, progressive, regressive, differential).

Every point the batch does not settle cleanly goes back to the caller (None), who
computes it with the one-point path; a row depends only on its point.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rotorstab.floquet.batch import direct_fourier_batch
from rotorstab.floquet.modes import fourier_modes
from rotorstab.model import RotorParameters
from rotorstab.model.batch import ParameterStack, blade_series_batch, trim_batch
from rotorstab.model.mbc_batch import mbc_series_batch
from rotorstab.model.modes import coordinate_groups, mode_names
from rotorstab.model.multiblade import mbc_coordinates
from rotorstab.model.trim import TrimState
from rotorstab.sweep.point import (
    TRIM_ANGLE_LIMIT,
    TRIM_RESIDUAL_LIMIT,
    _fill_trim,
    _finite,
    degenerate_sorted,
    empty_row,
    exponent_entries,
    liouville_limit,
    shape_rows,
)

__all__ = ["evaluate_mbc_group", "subintervals_for"]

TWO_PI = 2.0 * math.pi
Member = tuple[int, tuple[int, dict[str, Any]], RotorParameters]


def subintervals_for(repeats: int) -> int:
    """Subintervals of the reduced period 2π/r: ⌊4/r⌋, at least one.

    Four for r = 1 (the single-blade path's quarter revolutions), two half periods for
    b = 4 (r = 2), one for r ≥ 3. Measured on 5 × 5 grids at μ = 0.3 and 0.6
    (benchmarks/README.md): over the reduced period the Floquet stage costs 2–6 ms
    per point for b = 3–5, against 4–17 ms over the full revolution.
    """
    return max(1, 4 // repeats)


def evaluate_mbc_group(
    members: list[Member], method: str, tol: float, inside_model: Any
) -> list[dict[str, Any] | None]:
    """Batch-evaluate points of one hinge, inertia and blade count; None: scalar path.

    Parameters
    ----------
    members : list of (position, (index, point), RotorParameters)
        The points, all with the same ``blades`` ≥ 2, hinge, inertia and options on.
    method, tol
        The sweep's method name (recorded in the rows) and tolerance.
    inside_model : callable
        (stack, trim) ↦ bool array: trims within the small-angle model.

    Returns
    -------
    list of dict or None
        Journal entries in the order of ``members``.
    """
    blades = members[0][2].blades
    stack = ParameterStack.from_parameters([params for _, _, params in members])
    trim = trim_batch(stack)
    series = mbc_series_batch(blade_series_batch(stack, trim), blades)
    r = series.repeats
    subintervals = subintervals_for(r)
    result = direct_fourier_batch(
        (series.damping_cos, series.damping_sin),
        (series.stiffness_cos, series.stiffness_sin),
        series.period,
        tol,
        subintervals=subintervals,
    )
    # Full-revolution exponents as floquet.base.analyse forms them from the
    # reduced-period map: Re from |λ_sub| over 2π/r, Im from arg(λ_sub^r) over 2π.
    sub = result.multipliers
    multipliers = sub**r
    real = result.exponents.real
    imag = np.angle(multipliers) / TWO_PI
    imag[imag <= -(1.0 - 1e-12) * 0.5] = 0.5
    key_real = -np.where(np.isnan(real), -np.inf, real)
    order = np.lexsort((-np.nan_to_num(imag), key_real), axis=1)
    real = np.take_along_axis(real, order, axis=1)
    imag = np.take_along_axis(imag, order, axis=1)
    multipliers = np.take_along_axis(multipliers, order, axis=1)
    vectors = np.take_along_axis(result.vectors, order[:, None, :], axis=2)
    exponents = real + 1j * imag
    nu = real[:, 0]
    healthy = (
        trim.converged
        & series.valid
        & result.ok
        & np.isfinite(nu)
        & (result.liouville <= liouville_limit(multipliers))
        & (result.error_estimate <= tol)
        & (trim.residual <= TRIM_RESIDUAL_LIMIT)
        & np.all(np.abs(trim.unknowns[:, 3:5]) <= TRIM_ANGLE_LIMIT, axis=1)
        & inside_model(stack, trim)
    )
    chosen = np.flatnonzero(healthy)
    at = {int(j): k for k, j in enumerate(chosen)}
    if chosen.size:
        # Eigenvectors of Φ over 2π/r are those of its r-th power, Φ over 2π.
        (cc, cs), (kc, ks) = series.full_period()
        coordinates = mbc_coordinates(blades)
        modes = fourier_modes(
            (cc[chosen], cs[chosen]),
            (kc[chosen], ks[chosen]),
            TWO_PI,
            exponents[chosen],
            vectors[chosen],
            groups=coordinate_groups(coordinates),
        )
        names = mode_names(coordinates, modes)
        shapes = shape_rows(modes.shape)
    entries: list[dict[str, Any] | None] = []
    for j, (_, (index, point), _) in enumerate(members):
        if not healthy[j]:
            entries.append(None)
            continue
        k = at[j]
        exponents_j, multipliers_j, frequency, damping, names_j, shapes_j = degenerate_sorted(
            exponents[j], multipliers[j], modes.frequency[k], modes.damping_ratio[k],
            names[k], shapes[k],
        )  # fmt: skip
        row = empty_row(index, point, method)
        _fill_trim(
            row,
            TrimState(*map(float, trim.unknowns[j]), inflow=float(trim.inflow[j]),
                      residual=float(trim.residual[j]), iterations=int(trim.iterations[j])),
        )  # fmt: skip
        stable = bool(nu[j] < 0.0)
        terms = int(result.terms[j])
        row.update(
            max_real_exponent=float(nu[j]),
            critical_frequency=_finite(abs(frequency[0])),
            critical_damping_ratio=_finite(damping[0]),
            critical_mode=names_j[0] or None,
            stable=stable,
            status="ok" if stable else "unstable",
            work=f"subintervals={subintervals if terms else 1};terms={terms}",
            error_estimate=_finite(result.error_estimate[j]),
            liouville=_finite(result.liouville[j]),
        )
        entries.append({"index": index, "row": row, "exponents": exponent_entries(
            exponents_j, multipliers_j, frequency, damping, names_j, shapes_j)})  # fmt: skip
    return entries
