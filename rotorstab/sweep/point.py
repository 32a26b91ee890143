"""One grid point: trim, perturbation system, Floquet exponents, health checks → one row.

:func:`evaluate_point` is what every worker runs for every grid point. It never raises
for the model's or the numerics' failures (no trim convergence, a singular matrix, a
non-finite result): the row gets status ``"failed"`` and a short reason, and the sweep
goes on. Programming errors still raise, so they are not hidden behind a status.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rotorstab.errors import RotorstabError
from rotorstab.floquet import FloquetResult, floquet
from rotorstab.model.parameters import CONTROLS, PARAMETERS
from rotorstab.sweep.approximate import APPROXIMATE_REASON

__all__ = [
    "LIOUVILLE_LIMIT",
    "MODEL_KEYS",
    "PARAMETER_COLUMNS",
    "POINT_COLUMNS",
    "TIGHTER_TOL_FACTOR",
    "TRIM_ANGLE_LIMIT",
    "TRIM_RESIDUAL_LIMIT",
    "compute_exponents",
    "empty_row",
    "evaluate_point",
    "exponent_entries",
    "liouville_limit",
    "max_real_exponent_at",
    "method_that_ran",
    "shape_rows",
]

#: The rotor parameters, in :data:`rotorstab.model.PARAMETERS` order (also the row's
#: leading columns after ``index``). The controls theta0, theta1c, theta1s of
#: ``trim: fixed`` are not among them: they are the row's trim columns, given or computed.
PARAMETER_COLUMNS: list[str] = [k for k in PARAMETERS if k not in CONTROLS]
#: Every key a point may carry into :class:`~rotorstab.model.RotorParameters`.
MODEL_KEYS: list[str] = list(PARAMETERS)

#: Columns of one row of ``points`` (and of points.csv).
POINT_COLUMNS: list[str] = [
    "index", *PARAMETER_COLUMNS,
    "theta0", "theta1c", "theta1s", "beta0", "zeta0", "lambda",
    "max_real_exponent", "critical_frequency", "critical_damping_ratio", "critical_mode",
    "stable", "status", "reason",
    "method", "work", "error_estimate", "liouville", "trim_residual",
]  # fmt: skip

#: Health limits: a result beyond them is recomputed at ``tol / TIGHTER_TOL_FACTOR``
#: and marked ``"suspect"`` if it is still beyond them.
LIOUVILLE_LIMIT = 1e-6
_EPS = float(np.finfo(float).eps)
TRIM_RESIDUAL_LIMIT = 1e-10
TIGHTER_TOL_FACTOR = 100.0
#: Steady flap or lag beyond ±π/2 (the blade folded past the hub plane) is flagged.
TRIM_ANGLE_LIMIT = 0.5 * math.pi

#: Failures of the model or the numerics that make a point "failed" rather than
#: stopping the sweep. ArithmeticError covers ConvergenceError, LinAlgError is a
#: ValueError, and scipy reports several numerical breakdowns as ValueError.
_NUMERICAL_FAILURES = (RotorstabError, ArithmeticError, ValueError, np.linalg.LinAlgError)

_REASON_LENGTH = 200


def _finite(value: Any) -> float | None:
    """A float, or None for anything missing or non-finite (rows never hold NaN/inf)."""
    if value is None:
        return None
    try:
        value = float(value)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def _reason(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    text = f"{type(exc).__name__}: {text}"
    return text if len(text) <= _REASON_LENGTH else text[: _REASON_LENGTH - 3] + "..."


def _work_text(work: dict[str, Any]) -> str:
    # A flat text keeps points.csv one value per cell: "nfev=350;passes=1".
    return ";".join(f"{k}={work[k]}" for k in sorted(work))


def _system(point: dict[str, Any], full_mbc: bool):
    """Rotor parameters, trim and periodic system of a point (raises on failure)."""
    import rotorstab.model as model

    params = model.RotorParameters(**{k: point[k] for k in MODEL_KEYS if k in point})
    trim_state = model.trim(params)
    system = model.build_system(params, trim_state, full_mbc=full_mbc)
    return params, trim_state, system


def compute_exponents(
    point: dict[str, Any], method: str, tol: float, options: dict[str, Any], full_mbc: bool
) -> tuple[Any, FloquetResult]:
    """Trim state and Floquet result of one point (raises on any failure).

    Parameters
    ----------
    point : dict
        Parameter values (any missing key takes the model default).
    method, tol, options, full_mbc
        As in :class:`~rotorstab.sweep.case.Case`.

    Returns
    -------
    trim_state : TrimState
    result : FloquetResult
    """
    _, trim_state, system = _system(point, full_mbc)
    return trim_state, floquet(system, method, tol, **options)


def max_real_exponent_at(
    point: dict[str, Any], method: str, tol: float, options: dict[str, Any], full_mbc: bool
) -> float:
    """The largest real part of the exponents at one point; raises if it cannot be had.

    Used by the boundary refinement as the function whose zero is sought.
    """
    _, result = compute_exponents(point, method, tol, options, full_mbc)
    value = float(result.max_real_exponent)
    if not math.isfinite(value):
        raise FloatingPointError(f"max real exponent is {value}")
    return value


def evaluate_point(
    point: dict[str, Any], method: str, tol: float, options: dict[str, Any], full_mbc: bool
) -> dict[str, Any]:
    """One grid point → one row of ``points`` (keys :data:`POINT_COLUMNS`).

    Parameters
    ----------
    point : dict
        Every parameter key (as from :func:`~rotorstab.sweep.grid.grid_points`); an
        optional ``"index"`` entry is copied into the row.
    method : str
        Floquet method name.
    tol : float
        Target accuracy of the exponents' real parts.
    options : dict
        Method options.
    full_mbc : bool
        Full multi-blade system for b ≥ 2 (else the single blade).

    Returns
    -------
    dict
        The row. ``status`` is ``"ok"`` (stable), ``"unstable"``
        (max real exponent ≥ 0), ``"suspect"`` (a health check failed even at a
        tighter tolerance; ``reason`` says which) or ``"failed"`` (``reason`` says why).
        Missing or non-finite numbers are None.
    """
    row, _ = evaluate_point_full(point, method, tol, options, full_mbc)
    return row


def evaluate_point_full(
    point: dict[str, Any], method: str, tol: float, options: dict[str, Any], full_mbc: bool
) -> tuple[dict[str, Any], list[list[float | None]]]:
    """Like :func:`evaluate_point`, also returning the exponents.

    Returns
    -------
    row : dict
    exponents : list of [real, imag, modulus, frequency, damping_ratio, mode, shape]
        Every characteristic exponent (sorted by decreasing real part) with the
        modulus of its multiplier, its resolved frequency, damping ratio and mode name
        and its mode shape (see :func:`exponent_entries`); empty for a failed point.
    """
    row = empty_row(point.get("index"), point, method)
    trim_state = None
    try:
        import rotorstab.model as model

        params = model.RotorParameters(**{k: point[k] for k in MODEL_KEYS if k in point})
        trim_state = model.trim(params)
        _fill_trim(row, trim_state)
        system = model.build_system(params, trim_state, full_mbc=full_mbc)
        result = floquet(system, method, tol, **options)
    except _NUMERICAL_FAILURES as exc:
        return _failed(row, _reason(exc)), []

    reasons = _health(result, trim_state, tol)
    if reasons:
        # A tighter tolerance often cures a marginal transition matrix; only a result
        # that stays unhealthy is flagged.
        try:
            retry = floquet(system, method, tol / TIGHTER_TOL_FACTOR, **options)
        except _NUMERICAL_FAILURES as exc:
            reasons.append(f"recompute at tol/{TIGHTER_TOL_FACTOR:g} failed ({_reason(exc)})")
        else:
            if math.isfinite(retry.max_real_exponent):
                result = retry
                reasons = _health(result, trim_state, tol)
    if not math.isfinite(result.max_real_exponent):
        return _failed(row, f"non-finite max real exponent ({result.max_real_exponent})"), []

    stable = bool(result.max_real_exponent < 0.0)
    exponents, multipliers, frequency, damping, names, shapes = degenerate_sorted(
        result.exponents, result.multipliers, *_modes(params, system, result)
    )
    row.update(
        max_real_exponent=float(result.max_real_exponent),
        critical_frequency=_finite(abs(frequency[0])),
        critical_damping_ratio=_finite(damping[0]),
        critical_mode=names[0] or None,
        stable=stable,
        status="ok" if stable else "unstable",
        method=method_that_ran(result.method, result.work),
        work=_work_text(result.work),
        error_estimate=_finite(result.error_estimate),
        liouville=_finite(result.liouville),
    )
    # Outside the small-angle model (docs/model-options.md, "Validity"): no tighter tolerance cures
    # that, so it is added after the retry.
    reasons += list(getattr(trim_state, "validity", ()))
    if reasons:
        row["status"] = "suspect"
    if result.approximate:
        reasons.insert(0, APPROXIMATE_REASON)
    if reasons:
        row["reason"] = "; ".join(reasons)[:_REASON_LENGTH]
    return row, exponent_entries(exponents, multipliers, frequency, damping, names, shapes)


def _modes(params: Any, system: Any, result: FloquetResult) -> tuple[Any, Any, list[str], Any]:
    """Resolved frequencies, damping ratios, names and shapes (NaN/"" if they fail)."""
    from rotorstab.model.modes import rotor_modes

    size = len(result.exponents)
    try:
        with np.errstate(all="ignore"):
            modes = rotor_modes(params, system, result)
    except _NUMERICAL_FAILURES:
        nan = np.full(size, np.nan)
        return nan, nan, [""] * size, [[] for _ in range(size)]
    return modes.frequency, modes.damping_ratio, modes.names, shape_rows(modes.modes.shape)[0]


#: Decimals of the mode shapes kept in the journal (for tracking by MAC; the shapes have
#: unit norm, so this is their absolute accuracy).
SHAPE_DECIMALS = 6


def shape_rows(shapes: ArrayLike) -> list[list[list[float]]]:
    """Mode shapes (P, N, n) complex → per point, per mode ``[re₀, im₀, re₁, …]``.

    Rounded to SHAPE_DECIMALS; an empty list for a shape that is not finite.
    """
    shapes = np.asarray(shapes, dtype=complex)
    points, count = shapes.shape[:2]
    pairs = np.stack([shapes.real, shapes.imag], axis=-1).reshape(points, count, -1)
    good = np.all(np.isfinite(pairs), axis=2) & (pairs.shape[2] > 0)
    rounded = np.round(np.where(good[..., None], pairs, 0.0), SHAPE_DECIMALS).tolist()
    return [
        [r if g else [] for r, g in zip(rows, flags, strict=True)]
        for rows, flags in zip(rounded, good.tolist(), strict=True)
    ]


def exponent_entries(
    exponents: ArrayLike,
    multipliers: ArrayLike,
    frequency: ArrayLike,
    damping_ratio: ArrayLike,
    names: list[str],
    shapes: list[list[float]],
) -> list[list[Any]]:
    """The journal's exponent rows of one point.

    Each is ``[real, imag, modulus, frequency, damping_ratio, mode, shape]``: the
    principal exponent, the multiplier's modulus, the resolved frequency (per rev),
    the damping ratio −ν/|s|, the mode's name and its shape (the displacement part of
    the eigenvector, unit norm, as ``[re₀, im₀, re₁, im₁, …]`` rounded to
    SHAPE_DECIMALS: one item of :func:`shape_rows`). Missing numbers are None.
    """
    s = np.asarray(exponents, dtype=complex)
    columns = zip(
        s.real.tolist(), s.imag.tolist(), np.abs(np.asarray(multipliers)).tolist(),
        np.asarray(frequency, dtype=float).tolist(),
        np.asarray(damping_ratio, dtype=float).tolist(), strict=True,
    )  # fmt: skip
    return [
        [*(v if math.isfinite(v) else None for v in values), name or None, shape]
        for values, name, shape in zip(columns, names, shapes, strict=True)
    ]


def method_that_ran(method: str, work: dict[str, Any]) -> str:
    """The ``method`` column: the method, and ``/expm`` when it took the matrix exponential.

    The Chebyshev methods compute a constant system (hover) as Φ = expm(T A) (their
    ``expm_constant`` option; work ``terms=0``): the row says so.
    """
    if method.startswith("cheb") and work.get("terms") == 0:
        return f"{method}/expm"
    return method


def degenerate_sorted(
    exponents: ArrayLike,
    multipliers: ArrayLike,
    frequency: ArrayLike,
    damping_ratio: ArrayLike,
    names: list[str],
    shapes: list[list[float]],
) -> tuple[Any, Any, Any, Any, list[str], list[list[float]]]:
    """The exponents of one point and their modes, equal multipliers in a fixed order.

    See :func:`rotorstab.model.modes.degenerate_order`: the critical mode of identical
    blades in multi-blade coordinates is then the same whatever the rounding (and on
    the batch path and the one-point path). The identity for distinct multipliers.
    """
    from rotorstab.model.modes import degenerate_order

    order = degenerate_order(np.asarray(multipliers), names)
    return (
        np.asarray(exponents)[order], np.asarray(multipliers)[order],
        np.asarray(frequency)[order], np.asarray(damping_ratio)[order],
        [names[i] for i in order], [shapes[i] for i in order],
    )  # fmt: skip


def empty_row(index: int | None, point: dict[str, Any], method: str) -> dict[str, Any]:
    """A row of ``points`` with the point's parameters and every result column None."""
    row: dict[str, Any] = dict.fromkeys(POINT_COLUMNS)
    row["index"] = index
    for key in PARAMETER_COLUMNS:
        row[key] = point.get(key)
    for key in CONTROLS:  # given controls (trim: fixed) are known before any trim
        if point.get(key) is not None:
            row[key] = point[key]
    if "rpm" in point:  # a blade case (sweep/blade_case.py): its swept key
        row["rpm"] = point["rpm"]
    row["method"] = method
    return row


def _fill_trim(row: dict[str, Any], trim_state: Any) -> None:
    if trim_state.orbit is not None and trim_state.ct_sigma is not None:
        # trim: fixed produces its thrust; the row reports it (docs/model-options.md).
        row["ct_sigma"] = _finite(trim_state.ct_sigma)
    row.update(
        theta0=_finite(trim_state.theta0),
        theta1c=_finite(trim_state.theta1c),
        theta1s=_finite(trim_state.theta1s),
        beta0=_finite(trim_state.beta0),
        zeta0=_finite(trim_state.zeta0),
        # The trim's inflow ratio λ (positive up), named as in docs/model.md.
        **{"lambda": _finite(trim_state.inflow)},
        trim_residual=_finite(trim_state.residual),
    )


def liouville_limit(multipliers: ArrayLike) -> NDArray[np.float64]:
    """The Liouville check's limit: LIOUVILLE_LIMIT, or what double precision allows.

    det Φ is the product of the multipliers, each computed to about eps·‖Φ‖ absolute
    (‖Φ‖ ≈ max |λ|): a multiplier far below the largest (a strongly damped mode) is
    known to a relative accuracy of only eps·max|λ|/|λ_i|, and so is det Φ. The limit
    is the larger of LIOUVILLE_LIMIT and 64·eps·Σ_i max|λ|/|λ_i|, and inf (no check)
    when a multiplier is below √eps·max|λ|: its computed value is rounding noise, and
    so is det Φ. Such points are not flagged for what no method can do; their
    exponents are still checked by the method's own error estimate.

    Parameters
    ----------
    multipliers : array_like of complex, shape (..., N)

    Returns
    -------
    ndarray, shape (...)
    """
    mod = np.abs(np.asarray(multipliers))
    top = mod.max(axis=-1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        spread = np.where(mod >= math.sqrt(_EPS) * top, top / mod, np.inf).sum(axis=-1)
    return np.maximum(LIOUVILLE_LIMIT, 64.0 * _EPS * spread)


def _health(result: FloquetResult, trim_state: Any, tol: float) -> list[str]:
    """Why a result cannot be trusted at the accuracy ``tol`` the sweep asked for."""
    reasons = []
    estimate = result.error_estimate
    if not math.isnan(estimate) and not estimate <= tol:
        # The method's own convergence estimate says it missed the target (NaN: the
        # caller fixed an integrator's rtol/atol, and nothing was estimated).
        reasons.append(f"error estimate {estimate:.2g} > tol {tol:g}")
    liouville = result.liouville
    limit = float(liouville_limit(result.multipliers))
    # An approximation's Φ belongs to another system than the one Liouville is checked on;
    # an infinite limit means the check is inconclusive (det Φ is rounding noise for
    # every method): it is skipped, not failed.
    checked = not result.approximate and math.isfinite(limit)
    if checked and not (math.isfinite(liouville) and liouville <= limit):
        reasons.append(f"Liouville check {liouville:.2g} > {limit:.2g}")
    residual = float(trim_state.residual)
    if not (math.isfinite(residual) and residual <= TRIM_RESIDUAL_LIMIT):
        reasons.append(f"trim residual {residual:.2g} > {TRIM_RESIDUAL_LIMIT:g}")
    reasons += _trim_angle_reasons(trim_state.beta0, trim_state.zeta0)
    return reasons


def _trim_angle_reasons(beta0: float, zeta0: float) -> list[str]:
    """A trim root with the blade folded past the hub plane is no equilibrium of a rotor.

    The trim equations are periodic in β₀ and ζ₀ and have such roots (β₀ = 18.8 rad was
    found at p = 0.2, C_T/σ = 0.3, γ = 20 in hover); docs/model.md's numbers there are
    right but mean nothing, so the row is ``suspect`` rather than ok or unstable.
    """
    out = []
    for name, value in (("beta0", beta0), ("zeta0", zeta0)):
        if not abs(float(value)) <= TRIM_ANGLE_LIMIT:
            out.append(f"trim {name} = {float(value):.3g} rad beyond ±π/2")
    return out


def _failed(row: dict[str, Any], reason: str) -> dict[str, Any]:
    row.update(
        status="failed", reason=reason, stable=None, max_real_exponent=None,
        critical_frequency=None, critical_damping_ratio=None, critical_mode=None,
    )  # fmt: skip
    return row
