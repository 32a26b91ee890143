"""Accuracy and speed of the Floquet methods on rotor systems (Wu & Sinha (1994), Tables 1-2).

For each rotor (blade count × advance ratio) a tight reference of the largest real
exponent is computed once; then, for each method, pass scheme and number of correct
digits, the cheapest setting that reaches those digits is searched for and timed.

Reference
    ``cheb-direct`` at ``tol=1e-13`` (automatic terms; ``cheb-ss`` for the first-order
    system of ``inflow: pitt-peters``, where ``cheb-direct`` is left out of the default
    methods and refused when asked for), accepted only when ``dop853``
    at ``rtol = atol = 1e-13`` agrees with it to :data:`REFERENCE_AGREEMENT` (1e-11)
    *and* to a tenth of the error allowed for the most digits asked for. The two are
    independent (a spectral expansion and an explicit 8th-order integrator). Measured
    on Wu & Sinha's (1994) rotor (flap-lag, p = ω_ζ = 1.2, γ = 5, C_T/σ = 0.2, C_d0 = 0.01,
    σ = 0.05): they agree to 1.2e-14 or better for b = 1 ... 5 and μ = 0, 0.1, ... 0.5,
    where ν ≈ 1e-3, so the reference is good to about 11 significant digits.

Correct digits
    ν is right to d significant digits when |ν − ν_ref| ≤ 0.5 × 10^(e − d + 1), e the
    decimal exponent of ν_ref (:func:`correct_digits_threshold`).

Settings searched
    Chebyshev methods: the number of terms q on one interval (:data:`CHEB_TERMS`).
    Integrators: rtol = atol on quarter decades from 1e-2 to 1e-13
    (:data:`INTEGRATOR_RTOLS`). A setting *reaches* the digits only when it and the
    next tighter setting (q + 1 terms, rtol / 10^¼) both do: an integrator at a loose
    tolerance can land within the threshold by luck (its error is not monotonic in
    rtol), and a confirmed hit is much less likely to be luck. The last setting of a
    list needs no confirmation.

Bounded search
    The search walks from a start setting: looser while the digits still hold, else
    tighter until they are reached. The start is the loosest setting for the first
    (fewest) digits of a single-pass or Chebyshev row, the setting found for fewer
    digits for the next digit count, and the single-pass setting for the same digits
    for an N-pass row — so the expensive N-pass scheme (N integrations of N states)
    is only tried near its answer. Every setting is evaluated at most once per row.

Timing
    The settings found for one rotor and digit count are timed side by side, in
    interleaved rounds (:func:`rotorstab.sweep.timing.interleaved`: every method once
    per round, at least 5 rounds and until each has run for ``min_time`` seconds, each
    measurement at least 10 ms long); ``seconds`` is the median over the rounds and
    ``seconds_min``/``seconds_max`` the fastest and slowest round, whose spread says how
    noisy the machine was. The search has already warmed every cache. Everything runs
    in one process, one BLAS thread (see :func:`rotorstab.floquet.single_threaded_blas`).

Interruption
    Ctrl-C raises :class:`CompareInterrupted` carrying the rows timed so far (whole
    rotors), so that the caller can write them.

The multi-blade systems are the full nonrotating MBC systems (4b states; 4b + 3 with
``inflow: pitt-peters``, whose blades are coupled through the wake), whose
coefficients repeat b times per revolution for odd b, b/2 times for even b: every method computes
the transition matrix over that fundamental period, as :func:`rotorstab.floquet.floquet`
always does. With ``full_period=True`` the systems are told they repeat once per
revolution, so that every method integrates over the whole revolution 2π, as Wu & Sinha (1994)
did (its costs then grow with b as in its Fig. 4; the exponents are the same).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rotorstab.errors import ConfigError, RotorstabError
from rotorstab.floquet import (
    APPROXIMATE_METHODS,
    METHODS,
    PeriodicSystem,
    floquet,
    single_threaded_blas,
)
from rotorstab.model import RotorParameters, build_system, trim
from rotorstab.sweep.timing import interleaved

__all__ = [
    "COMPARE_COLUMNS",
    "DEFAULT_BLADES",
    "DEFAULT_DIGITS",
    "DEFAULT_METHODS",
    "DEFAULT_MUS",
    "DEFAULT_PASSES",
    "CompareInterrupted",
    "CompareRow",
    "CompareSpec",
    "Found",
    "Reference",
    "cheapest",
    "correct_digits_threshold",
    "count_rows",
    "is_chebyshev",
    "is_single_pass",
    "reference_exponent",
    "rotor_from_case",
    "rotor_system",
    "run_compare",
]

COMPARE_COLUMNS = [
    "method",
    "passes",
    "blades",
    "states",
    "mu",
    "digits",
    "setting",
    "max_real_exponent",
    "reference",
    "error",
    "threshold",
    "seconds",
    "seconds_min",
    "seconds_max",
    "repeats",
    "evaluations",
]

#: Wu & Sinha's (1994) columns — both Chebyshev formulations, Runge-Kutta, Adams (LSODA runs
#: Adams-Moulton on this non-stiff problem) and Gear (BDF), single- and N-pass — and
#: DOP853, the fastest scipy integrator on these systems.
DEFAULT_METHODS: tuple[str, ...] = ("cheb-direct", "cheb-ss", "rk45", "dop853", "lsoda", "bdf")
DEFAULT_BLADES: tuple[int, ...] = (1, 3, 4, 5)
DEFAULT_MUS: tuple[float, ...] = (0.4,)
DEFAULT_DIGITS: tuple[int, ...] = (4, 7)
DEFAULT_PASSES: tuple[str, ...] = ("single", "n")
PASSES = ("single", "n")
#: Most digits that can be asked for: the references agree to ~1e-14 on ν ~ 1e-3.
MAX_DIGITS = 10

#: Agreement demanded between the two independent reference computations.
REFERENCE_AGREEMENT = 1e-11
#: Chebyshev terms tried, fewest first.
CHEB_TERMS = tuple(range(4, 81))
#: Integrator tolerances rtol = atol tried, loosest first: quarter decades from 1e-2 to
#: 1e-13, rounded to 3 significant digits so that the label in compare.csv (e.g.
#: ``rtol=atol=5.62e-07``) is the exact value used.
INTEGRATOR_RTOLS = tuple(float(f"{10.0 ** (-k / 4):.3g}") for k in range(8, 53))
#: Hill's method: the truncations N tried (|n| ≤ N harmonics), fewest first.
HILL_HARMONICS = tuple(range(1, 61))


def is_chebyshev(method: str) -> bool:
    """Whether ``method`` is one of the Chebyshev methods (terms q, no pass scheme)."""
    return method.startswith("cheb")


def is_single_pass(method: str) -> bool:
    """Whether ``method`` has no pass scheme (Chebyshev, hill, averaged: one row each)."""
    return is_chebyshev(method) or method in ("hill", *APPROXIMATE_METHODS)


@dataclass(frozen=True)
class CompareSpec:
    """What to compare.

    Attributes
    ----------
    rotor : RotorParameters
        The rotor; ``blades`` and ``mu`` are overridden by the lists below.
    methods : tuple of str
        Floquet method names (any of :data:`rotorstab.floquet.METHODS`).
    blades : tuple of int
        Blade counts (full multi-blade systems, 4b states, for b ≥ 2).
    mus : tuple of float
        Advance ratios.
    digits : tuple of int
        Correct significant digits required of the largest real exponent.
    passes : tuple of str
        ``"single"`` and/or ``"n"`` for the integrators (Chebyshev methods have one).
    min_time : float
        Each setting is timed for at least this many seconds, interleaved with the
        others of its rotor and digit count (at least 5 rounds, at most 50); the median
        round is reported.
    full_period : bool
        Integrate every system over the whole revolution instead of its fundamental
        period (see the module docstring).
    """

    rotor: RotorParameters = field(default_factory=RotorParameters)
    methods: tuple[str, ...] = DEFAULT_METHODS
    blades: tuple[int, ...] = DEFAULT_BLADES
    mus: tuple[float, ...] = DEFAULT_MUS
    digits: tuple[int, ...] = DEFAULT_DIGITS
    passes: tuple[str, ...] = DEFAULT_PASSES
    min_time: float = 0.2
    full_period: bool = False

    def __post_init__(self) -> None:
        if not self.methods or not self.blades or not self.mus or not self.digits:
            raise ConfigError("methods, blades, mu and digits must each be non-empty")
        if not self.passes:
            raise ConfigError("passes must be non-empty; allowed: single, n")
        unknown = [m for m in self.methods if m not in METHODS]
        if unknown:
            raise ConfigError(
                f"unknown method {', '.join(map(repr, unknown))}; valid methods: "
                f"{', '.join(METHODS)}"
            )
        bad = [p for p in self.passes if p not in PASSES]
        if bad:
            raise ConfigError(
                f"passes {', '.join(map(repr, bad))} not understood; allowed: single, n"
            )
        bad_digits = [
            d
            for d in self.digits
            if isinstance(d, bool) or not isinstance(d, int) or not 1 <= d <= MAX_DIGITS
        ]
        if bad_digits:
            raise ConfigError(
                f"digits {', '.join(map(repr, bad_digits))} out of range; allowed: integers "
                f"1 to {MAX_DIGITS}"
            )
        if not (math.isfinite(self.min_time) and self.min_time >= 0):
            raise ConfigError(f"min_time must be a non-negative number, got {self.min_time!r}")
        if self.rotor.inflow == "pitt-peters" and "cheb-direct" in self.methods:
            # The coupled blades-plus-inflow system is first order (4b + 3 states).
            if self.methods != DEFAULT_METHODS:
                raise ConfigError(
                    "cheb-direct needs a second-order system; inflow: pitt-peters gives a "
                    "first-order one (4b + 3 states): use cheb-ss"
                )
            object.__setattr__(
                self, "methods", tuple(m for m in self.methods if m != "cheb-direct")
            )
        for b in self.blades:
            self.rotor.replace(blades=b)  # validates the blade count
        for mu in self.mus:
            self.rotor.replace(mu=mu)


@dataclass(frozen=True)
class Reference:
    """The tight reference for one rotor."""

    blades: int
    mu: float
    states: int
    max_real_exponent: float
    check: float  # |cheb-direct − dop853|


@dataclass
class CompareRow:
    """One method at one rotor and accuracy, as written to compare.csv."""

    method: str
    passes: str
    blades: int
    states: int
    mu: float
    digits: int
    setting: str
    max_real_exponent: float
    reference: float
    error: float
    threshold: float
    seconds: float
    repeats: int
    evaluations: int
    kwargs: dict[str, Any] = field(default_factory=dict)
    seconds_min: float = math.nan
    seconds_max: float = math.nan

    @property
    def reached(self) -> bool:
        """Whether a setting reaching the digits was found (and timed)."""
        return math.isfinite(self.seconds)

    def as_dict(self) -> dict[str, object]:
        """Row for compare.csv, keys COMPARE_COLUMNS."""
        return {k: getattr(self, k) for k in COMPARE_COLUMNS}


@dataclass(frozen=True)
class Found:
    """The cheapest setting found by :func:`cheapest`."""

    index: int
    label: str
    kwargs: dict[str, Any]
    value: float
    evaluations: int


def correct_digits_threshold(reference: float, digits: int) -> float:
    """Largest error for which ``reference`` is right to ``digits`` significant digits.

    Half a unit in the last kept digit: 0.5 × 10^(e − digits + 1), e the decimal
    exponent of the reference (for ν = −0.01234 and 4 digits, 5e-6).
    """
    if reference == 0.0:
        return 0.5 * 10.0 ** (-digits)
    e = math.floor(math.log10(abs(reference)))
    return 0.5 * 10.0 ** (e - digits + 1)


def rotor_system(
    rotor: RotorParameters, blades: int, mu: float, *, full_period: bool = False
) -> PeriodicSystem:
    """The full (multi-blade for b ≥ 2) perturbation system of one rotor.

    ``full_period``: declare the coefficients to repeat once per revolution, so that
    the methods integrate over 2π rather than the fundamental period.
    """
    params = rotor.replace(blades=blades, mu=mu)
    system = build_system(params, trim(params), full_mbc=True)
    return dataclasses.replace(system, repeats=1) if full_period else system


def reference_exponent(
    system: PeriodicSystem, blades: int, mu: float, digits: int = MAX_DIGITS
) -> Reference:
    """Tight largest real exponent, from two independent methods that must agree.

    Raises
    ------
    RotorstabError
        When the two differ by more than :data:`REFERENCE_AGREEMENT` or by more than
        a tenth of the error allowed for ``digits`` digits.
    """
    # "cheb": cheb-direct for the second-order systems, cheb-ss for Pitt-Peters inflow.
    cheb = floquet(system, "cheb", tol=1e-13).max_real_exponent
    dop = floquet(system, "dop853", tol=1e-11, rtol=1e-13, atol=1e-13).max_real_exponent
    check = abs(cheb - dop)
    limit = min(REFERENCE_AGREEMENT, 0.1 * correct_digits_threshold(cheb, digits))
    if not check <= limit:
        raise RotorstabError(
            f"reference for b={blades}, mu={mu:g} not established to {digits} digits: "
            f"cheb-direct {cheb!r} and dop853 {dop!r} differ by {check:.2e} (> {limit:.2g})"
        )
    return Reference(blades, mu, system.state_dim, cheb, check)


def _settings(method: str, passes: str) -> list[tuple[str, dict[str, Any]]]:
    """Candidate settings of a method, cheapest first: (label, floquet kwargs)."""
    if is_chebyshev(method):
        return [(f"terms={q}", {"tol": 1e-6, "terms": q, "subintervals": 1}) for q in CHEB_TERMS]
    if method == "hill":
        return [(f"harmonics={n}", {"tol": 1e-6, "harmonics": n}) for n in HILL_HARMONICS]
    if method in APPROXIMATE_METHODS:
        return [("approximate", {"tol": 1e-6})]  # nothing to choose
    return [
        (f"rtol=atol={rtol:.3g}", {"tol": rtol, "rtol": rtol, "atol": rtol, "passes": passes})
        for rtol in INTEGRATOR_RTOLS
    ]


def _run(system: PeriodicSystem, method: str, kwargs: dict[str, Any]) -> float:
    kw = dict(kwargs)
    tol = float(kw.pop("tol"))
    return floquet(system, method, tol=tol, **kw).max_real_exponent


def cheapest(
    system: PeriodicSystem,
    method: str,
    passes: str,
    reference: float,
    digits: int,
    *,
    start: int = 0,
) -> Found | None:
    """The cheapest setting of ``method`` that gets ``digits`` digits, or None.

    A setting counts when it and the next tighter one both reach the digits (see the
    module docstring). The walk starts at index ``start`` of the candidate list.
    """
    candidates = _settings(method, passes)
    threshold = correct_digits_threshold(reference, digits)
    values: dict[int, float] = {}

    def value(i: int) -> float:
        if i not in values:
            try:
                values[i] = _run(system, method, candidates[i][1])
            except RotorstabError:  # e.g. a ConvergenceError at a hopeless setting
                values[i] = math.nan
        return values[i]

    def hit(i: int) -> bool:
        return abs(value(i) - reference) <= threshold  # False for NaN

    def confirmed(i: int) -> bool:
        return hit(i) and (i + 1 >= len(candidates) or hit(i + 1))

    start = min(max(start, 0), len(candidates) - 1)
    found: int | None = None
    if confirmed(start):
        found = start
        while found > 0 and hit(found - 1):
            found -= 1
    else:
        for i in range(start + 1, len(candidates)):
            if confirmed(i):
                found = i
                break
    if found is None:
        return None
    label, kwargs = candidates[found]
    return Found(found, label, dict(kwargs), values[found], len(values))


def _passes_for(method: str, passes: Iterable[str]) -> list[str]:
    # The Chebyshev methods solve for every initial condition at once: one "pass".
    return ["single"] if is_single_pass(method) else list(passes)


class CompareInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`run_compare`: the rows and references of the rotors finished."""

    def __init__(self, rows: list[CompareRow], references: list[Reference]) -> None:
        super().__init__()
        self.rows, self.references = rows, references


def count_rows(spec: CompareSpec) -> int:
    """Number of rows :func:`run_compare` makes for ``spec``."""
    per_rotor = sum(len(_passes_for(m, spec.passes)) for m in spec.methods)
    return per_rotor * len(set(spec.digits)) * len(spec.blades) * len(spec.mus)


def run_compare(
    spec: CompareSpec, *, progress: Callable[[str], None] | None = None
) -> tuple[list[CompareRow], list[Reference]]:
    """Run the comparison.

    Returns
    -------
    rows : list of CompareRow
        In the order blades, mu, digits, method, passes (each as given in ``spec``).
    references : list of Reference
        One per (blades, mu), in that order.

    Raises
    ------
    CompareInterrupted
        On Ctrl-C, with the rows of the rotors already finished.
    """
    rows: list[tuple[tuple[int, ...], CompareRow]] = []
    references: list[Reference] = []
    total = count_rows(spec)
    rotors = len(spec.blades) * len(spec.mus)
    clock = time.perf_counter()
    try:
        for ib, blades in enumerate(spec.blades):
            for imu, mu in enumerate(spec.mus):
                if progress:
                    progress(f"b={blades} mu={mu:g}: reference (cheb-direct and dop853)")
                system = rotor_system(spec.rotor, blades, mu, full_period=spec.full_period)
                ref = reference_exponent(system, blades, mu, max(spec.digits))
                rotor_rows = _rotor_rows(system, spec, ref, (ib, imu), len(rows), total, progress)
                rows += rotor_rows
                references.append(ref)
                finished = len(references)
                if progress and finished < rotors:
                    # Rotors with more blades cost more: a lower bound, said to be one.
                    left = (time.perf_counter() - clock) / finished * (rotors - finished)
                    progress(f"{finished}/{rotors} rotors done; at least {left:.0f} s to go")
    except KeyboardInterrupt:
        rows.sort(key=lambda kr: kr[0])
        raise CompareInterrupted([r for _, r in rows], references) from None
    rows.sort(key=lambda kr: kr[0])
    return [r for _, r in rows], references


def _rotor_rows(
    system: PeriodicSystem,
    spec: CompareSpec,
    ref: Reference,
    rotor_key: tuple[int, int],
    done: int,
    total: int,
    progress: Callable[[str], None] | None,
) -> list[tuple[tuple[int, ...], CompareRow]]:
    """Every row of one rotor: the searches, then one interleaved timing per digit count."""
    out: list[tuple[tuple[int, ...], CompareRow]] = []
    for im, method in enumerate(spec.methods):
        starts: dict[str, int] = {}  # passes -> index found for fewer digits
        for digits in sorted(set(spec.digits)):
            single_index: int | None = None
            for ip, passes in enumerate(_passes_for(method, spec.passes)):
                done += 1
                if progress:
                    progress(
                        f"[{done}/{total}] b={ref.blades} mu={ref.mu:g} {digits} digits: "
                        f"{method}{'' if is_single_pass(method) else ' ' + passes}"
                    )
                start = starts.get(passes, 0)
                if passes == "n" and single_index is not None:
                    start = single_index
                row, index = _search(system, method, passes, ref, digits, start)
                if index is not None:
                    starts[passes] = index
                    if passes == "single":
                        single_index = index
                out.append(((*rotor_key, spec.digits.index(digits), im, ip), row))
    for digits in sorted(set(spec.digits)):
        group = [row for _, row in out if row.digits == digits and row.reached]
        _time_side_by_side(system, group, spec.min_time)
    return out


def _time_side_by_side(system: PeriodicSystem, group: list[CompareRow], min_time: float) -> None:
    # One BLAS limit around all runs: every call inside is then spared setting it.
    with single_threaded_blas():
        timings = interleaved(
            [functools.partial(_run, system, row.method, row.kwargs) for row in group], min_time
        )
    for row, timing in zip(group, timings, strict=True):
        row.seconds, row.repeats = timing.median, timing.runs
        row.seconds_min, row.seconds_max = timing.low, timing.high


def _search(
    system: PeriodicSystem,
    method: str,
    passes: str,
    ref: Reference,
    digits: int,
    start: int,
) -> tuple[CompareRow, int | None]:
    """The row of the cheapest setting (``seconds`` 0 until timed; NaN when not reached)."""
    threshold = correct_digits_threshold(ref.max_real_exponent, digits)
    common = {
        "method": method,
        "passes": passes,
        "blades": ref.blades,
        "states": ref.states,
        "mu": ref.mu,
        "digits": digits,
        "reference": ref.max_real_exponent,
        "threshold": threshold,
    }
    if method in APPROXIMATE_METHODS:
        return _approximate(system, method, common), None
    found = cheapest(system, method, passes, ref.max_real_exponent, digits, start=start)
    if found is None:
        row = CompareRow(
            **common, setting="not reached", max_real_exponent=math.nan, error=math.nan,
            seconds=math.nan, repeats=0, evaluations=len(_settings(method, passes)),
        )  # fmt: skip
        return row, None
    row = CompareRow(
        **common,
        setting=found.label,
        max_real_exponent=found.value,
        error=float(np.abs(found.value - ref.max_real_exponent)),
        seconds=0.0,
        repeats=0,
        evaluations=found.evaluations,
        kwargs=dict(found.kwargs),
    )
    return row, found.index


def _approximate(system: PeriodicSystem, method: str, common: dict[str, Any]) -> CompareRow:
    """An approximation has no setting to search: its error against the reference.

    ``setting`` is ``approximate``; ``error`` may exceed ``threshold`` (the digits are
    then not there, and no setting could bring them). Timed side by side with the
    others (``seconds`` 0 until then).
    """
    kwargs = _settings(method, "single")[0][1]
    value = _run(system, method, kwargs)
    return CompareRow(
        **common, setting="approximate", max_real_exponent=value,
        error=abs(value - common["reference"]), seconds=0.0, repeats=0, evaluations=1,
        kwargs=dict(kwargs),
    )  # fmt: skip


# ----------------------------------------------------------------------- case files
def rotor_from_case(
    path: str | Path,
) -> tuple[RotorParameters, tuple[int, ...] | None, tuple[float, ...] | None]:
    """The rotor of a case file, and its blade counts and advance ratios if it gives them.

    Every fixed parameter of the case is taken. ``blades`` and ``mu`` may be lists
    (they become the comparison's lists unless overridden on the command line) and are
    returned only when the file names them; any other swept parameter is refused, as
    the comparison is of one rotor. The case's ``solver`` and ``output`` sections are
    not used.

    Raises
    ------
    ConfigError
        (a :class:`~rotorstab.sweep.case.CaseError` for a bad file) naming the swept
        parameters.
    """
    import yaml

    from rotorstab.sweep.case import load_case

    case = load_case(path)
    from rotorstab.sweep.blade_case import refuse_blade

    refuse_blade(case, "compare")
    swept = [k for k in case.swept() if k not in ("blades", "mu")]
    if swept:
        listing = ", ".join(f"{k} ({len(case.parameters[k])} values)" for k in swept)
        raise ConfigError(
            f"{path}: compare needs one rotor, but the case file sweeps {listing}; give "
            "each a single value (only blades and mu may be lists)"
        )
    fixed = {k: v[0] for k, v in case.parameters.items() if k not in ("blades", "mu")}
    rotor = RotorParameters(**fixed)
    # Which keys the file names (load_case fills in the defaults of the others).
    raw = yaml.safe_load(Path(path).read_text(encoding="utf-8")) or {}
    named = set((raw.get("parameters") or {}) if isinstance(raw, dict) else {})
    blades = tuple(case.parameters["blades"]) if "blades" in named else None
    mus = tuple(case.parameters["mu"]) if "mu" in named else None
    return rotor, blades, mus


def describe(spec: CompareSpec) -> dict[str, Any]:
    """The spec as a JSON-able dict (for run.json)."""
    return {
        "rotor": {k: getattr(spec.rotor, k) for k in spec.rotor.__dataclass_fields__},
        "methods": list(spec.methods),
        "blades": list(spec.blades),
        "mu": list(spec.mus),
        "digits": list(spec.digits),
        "passes": list(spec.passes),
        "min_time": spec.min_time,
        "full_period": spec.full_period,
        "reference": (
            "cheb-direct tol=1e-13, checked against dop853 rtol=atol=1e-13 "
            f"(agreement <= {REFERENCE_AGREEMENT:g})"
        ),
        "search": "cheapest setting whose next tighter setting also reaches the digits",
    }


def row_order(rows: Sequence[CompareRow]) -> list[str]:
    """Column labels of the rows in first-seen order (``method`` or ``method passes``)."""
    seen: list[str] = []
    for row in rows:
        label = row.method if is_single_pass(row.method) else f"{row.method} {row.passes}"
        if label not in seen:
            seen.append(label)
    return seen
