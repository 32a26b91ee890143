"""Many grid points per call: the vectorized path of single-blade Chebyshev sweeps.

Maps of one blade (or of b identical blades with ``full_mbc`` off) with the ``cheb``
or ``cheb-direct`` method are trimmed, linearized and Floquet-analysed a batch at a
time by :mod:`rotorstab.model.batch` and :mod:`rotorstab.floquet.batch`, which cuts the
Python overhead per point by an order of magnitude. Every point the batch path does
not settle cleanly — parameters it refuses, a trim that does not converge, a series
that fails its check, more terms than the batch ladder holds, or a failed health
check — is handed to the one-point path :func:`~rotorstab.sweep.point.evaluate_point_full`
unchanged, which gives it the usual reason, retry and status. A point's row depends
only on the point, not on its batch-mates, so results do not depend on the worker
count or on what a resumed run still had to compute.
"""

from __future__ import annotations

import math
import os
import signal
from typing import Any

import numpy as np

from rotorstab.errors import RotorstabError
from rotorstab.floquet.batch import BatchFloquet, direct_fourier_batch
from rotorstab.floquet.modes import FloquetModes, batch_modes
from rotorstab.model import RotorParameters
from rotorstab.model.batch import ParameterStack, TrimBatch, blade_series_batch, trim_batch
from rotorstab.model.modes import BLADE_COORDINATES, mode_names
from rotorstab.model.parameters import CONTROLS
from rotorstab.model.trim import ANGLE_LIMIT, PITCH_LIMIT
from rotorstab.sweep.point import (
    _NUMERICAL_FAILURES,
    PARAMETER_COLUMNS,
    SHAPE_DECIMALS,
    TRIM_ANGLE_LIMIT,
    TRIM_RESIDUAL_LIMIT,
    empty_row,
    evaluate_point_full,
    exponent_entries,
    liouville_limit,
    method_that_ran,
    shape_rows,
)
from rotorstab.sweep.workers import KILL_INDEX_VARIABLE  # the test hook, see there

__all__ = [
    "BATCH_METHODS",
    "SUBINTERVALS",
    "evaluate_items",
    "max_real_exponents_items",
    "vectorizable",
]

#: Methods whose batch path is the direct Chebyshev formulation.
BATCH_METHODS = ("cheb", "cheb-direct")
#: Quarter periods: see :func:`rotorstab.floquet.batch.direct_fourier_batch`.
SUBINTERVALS = 4

#: Harmonics below this fraction of the system's scale do not count in the first
#: number of Chebyshev terms of elastic-coupling points. Measured on 16 × 16 × 2 p–ω_ζ
#: grids (R = 0.5, 1; μ = 0.3, 0.6, 0.9; tol 1e-6, 1e-9, 1e-11): with 1e-3 almost
#: every point is accepted at its first rung, at the baseline's 18 terms for tol 1e-9
#: (counting every harmonic above rounding: 28–36), its exponents within 1e-12 of the
#: 36-term ones at tol 1e-9 (6e-10 at tol 1e-6); lower thresholds start higher, 1 starts
#: too low (rejected solves).
ELASTIC_BANDWIDTH_RTOL = 1e-3

Item = tuple[int, dict[str, Any]]
#: Point keys that :func:`empty_row` copies into the row as they are (see _fill_entries).
_ROW_KEYS = frozenset([*PARAMETER_COLUMNS, *CONTROLS, "rpm"])
#: The row's columns a batch fills: the trim's, in the order of (θ₀, θ₁c, θ₁s, β₀, ζ₀),
#: λ, residual; the other float columns; then those that are never None.
_RESULT_COLUMNS = (
    "theta0", "theta1c", "theta1s", "beta0", "zeta0", "lambda", "trim_residual",
    "critical_frequency", "critical_damping_ratio", "error_estimate", "liouville",
    "max_real_exponent", "critical_mode", "stable", "status", "method", "work",
)  # fmt: skip


def _test_kill_hook(items: list[Item]) -> None:
    target = os.environ.get(KILL_INDEX_VARIABLE)
    if target is not None and any(index == int(target) for index, _ in items):
        os.kill(os.getpid(), signal.SIGKILL)


def vectorizable(method: str, options: dict[str, Any]) -> bool:
    """Whether a sweep's settings allow the batch path (no method options given)."""
    return method in BATCH_METHODS and not options


def _entry(index: int, row: dict[str, Any], exponents: list) -> dict[str, Any]:
    return {"index": index, "row": row, "exponents": exponents}


def _scalar(item: Item, method: str, tol: float, options: dict, full_mbc: bool) -> dict:
    index, point = item
    row, exponents = evaluate_point_full({**point, "index": index}, method, tol, options, full_mbc)
    return _entry(index, row, exponents)


def evaluate_items(
    items: list[Item], method: str, tol: float, options: dict[str, Any], full_mbc: bool
) -> list[dict[str, Any]]:
    """Journal entries ``{"index", "row", "exponents"}`` of a batch of grid points.

    Parameters
    ----------
    items : list of (index, point)
        Grid indices and parameter dicts.
    method, tol, options, full_mbc
        The sweep's solver settings.

    Returns
    -------
    list of dict
        In the order of ``items``.
    """
    if KILL_INDEX_VARIABLE in os.environ:
        _test_kill_hook(items)
    out: dict[int, dict[str, Any]] = {}
    groups: dict[tuple, list[tuple[int, Item, RotorParameters]]] = {}
    batched = vectorizable(method, options)
    for position, item in enumerate(items):
        _, point = item
        params = None
        if batched:
            try:
                params = RotorParameters.from_mapping(point)
            except RotorstabError:
                params = None
        if params is None or params.trim != "moment" or params.inflow != "uniform":
            # A periodic trim orbit (trim: moment-periodic, fixed) and the coupled
            # Pitt-Peters system (4b + 3 first-order states) are the scalar path's.
            out[position] = _scalar(item, method, tol, options, full_mbc)
        else:
            # Multi-blade systems (full_mbc, b >= 2) are grouped by b: see batch_mbc.
            blades = params.blades if full_mbc and params.blades > 1 else 1
            groups.setdefault((blades, *_group_key(params)), []).append((position, item, params))
    for members in groups.values():
        try:
            # Non-finite values are tested for and sent to the scalar path below; the
            # arithmetic that produced them need not print RuntimeWarnings on the way.
            with np.errstate(all="ignore"):
                if members[0][2].blades > 1 and full_mbc:
                    from rotorstab.sweep.batch_mbc import evaluate_mbc_group

                    entries = evaluate_mbc_group(members, method, tol, _inside_model)
                else:
                    entries = _evaluate_group(members, method, tol)
        except _NUMERICAL_FAILURES:
            # One extreme point (p = 1e300: non-finite coefficients) must not cost the
            # others: each is then computed alone, where its failure is its own row.
            entries = [None] * len(members)
        for (position, item, _), entry in zip(members, entries, strict=True):
            out[position] = entry or _scalar(item, method, tol, options, full_mbc)
    return [out[i] for i in range(len(items))]


def _group_key(params: RotorParameters) -> tuple:
    """Points batched together: one hinge and inertia, and the same options on or off.

    The model's formulas take an option's terms only when some point of a stack has it
    on; grouping by which options are on keeps every point's arithmetic that of its
    own group, whatever its batch-mates (rows depend only on the point).
    """
    return (
        params.hinge,
        params.inertia,
        params.precone != 0.0,
        params.kp_beta != 0.0,
        params.kp_zeta != 0.0,
        params.elastic_coupling != 0.0,
    )


def _evaluate_group(
    members: list[tuple[int, Item, RotorParameters]], method: str, tol: float
) -> list[dict[str, Any] | None]:
    """Batch-evaluate points of one hinge sequence; None marks a scalar fallback."""
    stack = ParameterStack.from_parameters([params for _, _, params in members])
    trim = trim_batch(stack)
    series = blade_series_batch(stack, trim)
    # With elastic coupling the harmonics decay geometrically (1e-6 by the 4th, 1e-13
    # by the 10th): the small ones must not set the first number of terms (the tail
    # test still accepts or refuses each solve). Without it the engine is unchanged.
    elastic = bool(np.any(stack.values["elastic_coupling"] != 0.0))
    settled = (
        trim.converged
        & series.valid
        & (trim.residual <= TRIM_RESIDUAL_LIMIT)
        # Folded-blade trim roots go to the one-point path, which marks them suspect.
        & np.all(np.abs(trim.unknowns[:, 3:5]) <= TRIM_ANGLE_LIMIT, axis=1)
        # So do trims outside the small-angle model (docs/model-options.md, "Validity").
        & _inside_model(stack, trim)
    )
    damping = (series.damping_cos, series.damping_sin)
    stiffness = (series.stiffness_cos, series.stiffness_sin)
    result = direct_fourier_batch(
        damping,
        stiffness,
        2.0 * math.pi,
        tol,
        subintervals=SUBINTERVALS,
        mode_samples=True,
        **({"bandwidth_rtol": ELASTIC_BANDWIDTH_RTOL} if elastic else {}),
    )
    healthy = (
        settled
        & result.ok
        & np.isfinite(result.max_real_exponent)
        & (result.liouville <= liouville_limit(result.multipliers))
    )
    entries: list[dict[str, Any] | None] = [None] * len(members)
    chosen = np.flatnonzero(healthy)
    if chosen.size:
        # The mode analysis of the healthy systems, from the Φ(t) samples of their
        # Chebyshev solutions.
        modes = batch_modes(damping, stiffness, 2.0 * math.pi, result, chosen)
        _fill_entries(entries, members, chosen, trim, result, modes, method)
    return entries


def _fill_entries(
    entries: list[dict[str, Any] | None],
    members: list[tuple[int, Item, RotorParameters]],
    chosen: np.ndarray,
    trim: TrimBatch,
    result: BatchFloquet,
    modes: FloquetModes,
    method: str,
) -> None:
    """The journal entries of the group's points ``chosen``, whose modes are ``modes``."""
    names = mode_names(BLADE_COORDINATES, modes)
    # The exponent rows of all chosen points in one call, then cut per point; the
    # per-point numbers as Python floats in one conversion each (the same values as
    # float() of each element).
    count = result.exponents.shape[1]
    flat = _exponent_rows(
        result.exponents[chosen].ravel(), result.multipliers[chosen].ravel(),
        modes.frequency.ravel(), modes.damping_ratio.ravel(),
        [name for row in names for name in row], _shape_lists(modes.shape),
    )  # fmt: skip
    # The trim columns as _fill_trim fills them for a moment trim (no orbit, the thrust
    # given), without a TrimState per point, and the other float columns: each a
    # Python float or None, as _finite makes them, from one conversion of all points.
    numbers = _finite_rows(
        np.column_stack([
            trim.unknowns[chosen], trim.inflow[chosen], trim.residual[chosen],
            np.abs(modes.frequency[:, 0]), modes.damping_ratio[:, 0],
            result.error_estimate[chosen], result.liouville[chosen],
        ])
    )  # fmt: skip
    nus, terms = result.max_real_exponent[chosen].tolist(), result.terms[chosen].tolist()
    ran = {  # the method and work columns of each number of terms
        q: (method_that_ran(method, {"terms": q}), f"subintervals={SUBINTERVALS if q else 1};"
            f"terms={q}")
        for q in set(terms)
    }  # fmt: skip
    # empty_row of a point whose keys are all columns is this template with the point's
    # values (the same keys in the same order): one copy and one update per point.
    template = empty_row(None, {}, method)
    for k, j in enumerate(chosen.tolist()):
        _, (index, point), _ = members[j]
        if point.keys() <= _ROW_KEYS:
            row = template.copy()
            row["index"] = index
            row.update(point)
        else:
            row = empty_row(index, point, method)
        nu = nus[k]
        stable = nu < 0.0
        row.update(zip(_RESULT_COLUMNS, (
            *numbers[k], nu, names[k][0] or None, stable, "ok" if stable else "unstable",
            *ran[terms[k]],
        ), strict=True))  # fmt: skip
        entries[j] = {"index": index, "row": row, "exponents": flat[k * count : (k + 1) * count]}


def _shape_lists(shapes: np.ndarray) -> list[list[float]]:
    """The items of :func:`~rotorstab.sweep.point.shape_rows` of all modes of (P, N, n) shapes.

    When every shape is finite (the rule for healthy points) the rounded pairs of all
    modes in one conversion (the same numbers); otherwise shape_rows itself.
    """
    modes = shapes.shape[0] * shapes.shape[1]
    pairs = np.stack([shapes.real, shapes.imag], axis=-1).reshape(modes, -1)
    if pairs.shape[1] and np.all(np.isfinite(pairs)):
        return np.round(pairs, SHAPE_DECIMALS).tolist()
    return [shape for rows in shape_rows(shapes) for shape in rows]


def _finite_rows(numbers: np.ndarray) -> list[list[float | None]]:
    """Rows of ``numbers`` (P, k) as Python floats, None where not finite (as _finite)."""
    rows = numbers.tolist()
    finite = np.isfinite(numbers)
    for p in np.flatnonzero(~finite.all(axis=1)).tolist():
        rows[p] = [v if ok else None for v, ok in zip(rows[p], finite[p].tolist(), strict=True)]
    return rows


def _exponent_rows(
    exponents: np.ndarray,
    multipliers: np.ndarray,
    frequency: np.ndarray,
    damping: np.ndarray,
    names: list[str],
    shapes: list[list[float]],
) -> list[list[Any]]:
    """:func:`~rotorstab.sweep.point.exponent_entries` of many exponents (shapes (M,)).

    When every number is finite (the rule for healthy points) the rows are its rows
    without a finiteness test per number; otherwise it makes them.
    """
    columns = np.stack(
        [exponents.real, exponents.imag, np.abs(multipliers), frequency, damping], axis=1
    )
    if not np.all(np.isfinite(columns)):
        return exponent_entries(exponents, multipliers, frequency, damping, names, shapes)
    return [
        [*values, name or None, shape]
        for values, name, shape in zip(columns.tolist(), names, shapes, strict=True)
    ]


def _inside_model(stack: ParameterStack, trim: TrimBatch) -> np.ndarray:
    """Trims within the small-angle limits of docs/model-options.md, "Validity", shape (P,)."""
    th0, th1c, th1s, b0, z0 = trim.unknowns.T
    values = stack.values
    constant = th0 - values["kp_beta"] * b0 - values["kp_zeta"] * z0
    max_theta = np.abs(constant) + np.hypot(th1c, th1s)
    return (np.abs(b0) <= ANGLE_LIMIT) & (np.abs(z0) <= ANGLE_LIMIT) & (max_theta <= PITCH_LIMIT)


def max_real_exponents_items(
    items: list[Item], method: str, tol: float, options: dict[str, Any], full_mbc: bool
) -> list[tuple[int, float | None]]:
    """(index, largest real exponent) of each item; None where the point failed.

    The function whose zero the boundary refinement seeks; a ``suspect`` point counts
    as failed there, since its value is not to be trusted.
    """
    entries = evaluate_items(items, method, tol, options, full_mbc)
    return [
        (
            e["index"],
            e["row"]["max_real_exponent"] if e["row"]["status"] in ("ok", "unstable") else None,
        )
        for e in entries
    ]
