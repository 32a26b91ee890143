"""Command-line option values: parsing comma lists and ranges, checking their limits.

The case file checks its own values (:mod:`rotorstab.sweep.case`); these are the
overrides and lists given on the command line, refused with a
:class:`~rotorstab.errors.ConfigError` that names the option and what it allows.
"""

from __future__ import annotations

import math

from rotorstab.cli.typer_app import _method_names
from rotorstab.errors import ConfigError

__all__ = ["max_workers"]


def _check_options(workers: int, method: str | None, tol: float | None) -> None:
    """Validate the command-line overrides (the case file validates its own values)."""
    most = max_workers()
    if not 1 <= workers <= most:
        raise ConfigError(
            f"--workers {workers} is not allowed; allowed: 1…{most} (4 per core here)"
        )
    from rotorstab.floquet import METHODS

    if method is not None and method not in METHODS:
        raise ConfigError(f"unknown --method {method!r}; allowed: {_method_names()}")
    if tol is not None and not (math.isfinite(tol) and 0.0 < tol < 1.0):
        raise ConfigError(f"--tol {tol!r} is not allowed; allowed: a number in (0, 1)")


def max_workers() -> int:
    """Most worker processes a sweep starts: 4 per core (at least 8); more only queue."""
    import os

    return max(8, 4 * (os.cpu_count() or 1))


def _check_compare_lists(
    methods: tuple[str, ...], blades: tuple[int, ...], mus: tuple[float, ...],
    digits: tuple[int, ...] | None, passes: tuple[str, ...], max_digits: int,
) -> None:  # fmt: skip
    """Each compare option's values, with the option named and what it allows."""
    from rotorstab.floquet import METHODS
    from rotorstab.model import PARAMETERS

    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        raise ConfigError(
            f"--methods: unknown method {', '.join(map(repr, unknown))}; allowed: {_method_names()}"
        )
    for b in blades:
        if not 1 <= b <= 12:
            raise ConfigError(f"--blades: {b} is out of range; allowed: integers 1…12")
    for mu in mus:
        if not 0.0 <= mu < 1.0:
            raise ConfigError(f"--mu: {mu:g} is out of range; allowed: {PARAMETERS['mu'].allowed}")
    for d in digits or ():
        if not 1 <= d <= max_digits:
            raise ConfigError(f"--digits: {d} is out of range; allowed: integers 1…{max_digits}")
    bad = [p for p in passes if p not in ("single", "n")]
    if bad:
        raise ConfigError(f"--passes: {', '.join(map(repr, bad))} not known; allowed: single, n")


def _check_backend(backend: str, scheduler: str | None) -> None:
    """Validate --backend/--scheduler; for dask, that dask.distributed is installed."""
    from rotorstab.sweep.workers import check_backend, require_distributed

    check_backend(backend, scheduler)
    if backend == "dask":
        require_distributed()


def _split(text: str, option: str) -> list[str]:
    items = [part.strip() for part in text.split(",")]
    if not items or any(not part for part in items):
        raise ConfigError(
            f"{option}: {text!r} is not a comma-separated list; allowed: e.g. 'a,b,c'"
        )
    return list(dict.fromkeys(items))  # drop repeats, keep the order


def _int_list(text: str, option: str) -> tuple[int, ...]:
    out = []
    for part in _split(text, option):
        try:
            out.append(int(part))
        except ValueError:
            raise ConfigError(
                f"{option}: {part!r} is not an integer; allowed: integers, comma-separated"
            ) from None
    return tuple(out)


def _float_list(text: str, option: str) -> tuple[float, ...]:
    out = []
    for part in _split(text, option):
        try:
            value = float(part)
        except ValueError:
            value = math.nan
        if not math.isfinite(value):
            raise ConfigError(
                f"{option}: {part!r} is not a finite number; allowed: numbers, comma-separated"
            )
        out.append(value)
    return tuple(out)


def _range_option(text: str | None) -> tuple[float, float] | None:
    if text is None:
        return None
    parts = _split(text, "--range")
    try:
        values = [float(part) for part in parts]
    except ValueError:
        values = []
    if len(values) != 2 or not all(math.isfinite(v) for v in values):
        raise ConfigError(f"--range {text!r} is not allowed; allowed: two numbers LO,HI")
    return values[0], values[1]
