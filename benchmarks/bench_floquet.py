"""Wu & Sinha (1994) Tables 1-2 re-measured: Floquet transition matrices of 1-5 blade rotors.

For b = 1, 3, 4, 5 (full multi-blade systems of 4b states), p = ω_ζ = 1.2, μ = 0.4 and
the other defaults, every method's cheapest setting that gets the largest real
exponent right to 4 and 7 significant digits is timed (best of several runs), all in
this one process, so the ratios are side by side (see rotorstab/sweep/compare.py for
the reference, the search and the timing). Writes benchmarks/out/results.md
(ignored by git; ``make bench-update`` copies it over benchmarks/results.md).

    python benchmarks/bench_floquet.py [--quick] [--full-period]

``--full-period`` integrates every system over the whole revolution, as Wu & Sinha (1994) did,
instead of the fundamental period of the multi-blade systems.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
import scipy

from rotorstab import __version__
from rotorstab.floquet import floquet, single_threaded_blas
from rotorstab.model import RotorParameters
from rotorstab.sweep.compare import (
    CompareRow,
    CompareSpec,
    correct_digits_threshold,
    is_chebyshev,
    rotor_system,
    run_compare,
)

METHODS = ("cheb-direct", "cheb-ss", "rk45", "dop853", "radau", "bdf", "lsoda")
HERE = Path(__file__).resolve().parent


def _ratio(rows: dict[tuple[str, str], CompareRow]) -> float:
    base, rk = rows.get(("cheb-direct", "single")), rows.get(("rk45", "single"))
    if base is None or rk is None or not (base.reached and rk.reached) or base.seconds <= 0:
        return math.nan
    return rk.seconds / base.seconds


def automatic(
    rotor: RotorParameters, blades: int, digits: int, reference: float, full_period: bool
) -> tuple[float, float]:
    """`cheb` choosing q itself for tol = the error allowed for ``digits`` digits.

    Returns (best seconds, achieved error): what a user asking for those digits gets,
    without the search that finds each method's cheapest setting.
    """
    system = rotor_system(
        RotorParameters(p=1.2, omega_zeta=1.2), blades, 0.4, full_period=full_period
    )
    tol = correct_digits_threshold(reference, digits)
    value = floquet(system, "cheb", tol=tol).max_real_exponent
    best = math.inf
    with single_threaded_blas():
        for _ in range(50):
            start = time.perf_counter()
            floquet(system, "cheb", tol=tol)
            best = min(best, time.perf_counter() - start)
    return best, abs(value - reference)


def lapack_floor(rows: list[CompareRow], blades: int, digits: int) -> tuple[float, int] | None:
    """Best time of the two LAPACK calls of one cheb-direct transition matrix, alone.

    dgesv of the n·q-row Chebyshev system with 2n right-hand sides and dgeev (both
    eigenvector sets) of a 2n × 2n matrix, at the setting found for ``blades`` and
    ``digits`` — what no implementation of the method on LAPACK can avoid.
    Returns (seconds, n·q) or None when that row is missing.
    """
    from scipy.linalg import lapack

    from rotorstab.floquet import single_threaded_blas

    found = [
        r
        for r in rows
        if r.method == "cheb-direct" and r.blades == blades and r.digits == digits and r.reached
    ]
    if not found:
        return None
    n = 2 * blades
    size = n * int(found[0].kwargs["terms"])
    rng = np.random.default_rng(0)
    W = np.asfortranarray(np.eye(size) + 0.05 * rng.standard_normal((size, size)))
    F = rng.standard_normal((size, 2 * n))
    phi = rng.standard_normal((2 * n, 2 * n))
    best = math.inf
    with single_threaded_blas():
        for _ in range(200):
            start = time.perf_counter()
            lapack.dgesv(W, F)
            lapack.dgeev(phi)
            best = min(best, time.perf_counter() - start)
    return best, size


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="b = 1 and 5 only, 7 digits")
    parser.add_argument(
        "--full-period", action="store_true", help="integrate over 2π for every b (as the seed)"
    )
    args = parser.parse_args()
    spec = CompareSpec(
        methods=METHODS,
        blades=(1, 5) if args.quick else (1, 3, 4, 5),
        digits=(7,) if args.quick else (4, 7),
        passes=("single", "n"),
        full_period=args.full_period,
    )
    start = time.perf_counter()
    rows, refs = run_compare(spec, progress=lambda s: print("  " + s, file=sys.stderr))
    elapsed = time.perf_counter() - start

    columns = [(m, p) for m in METHODS for p in (("single",) if is_chebyshev(m) else spec.passes)]
    lines = [
        "# Floquet methods on the Wu & Sinha (1994) rotor (cf. Wu & Sinha Tables 1-2)",
        "",
        f"rotorstab {__version__}, Python {platform.python_version()}, numpy {np.__version__},"
        f" scipy {scipy.__version__}, {platform.machine()}, {os.cpu_count()} CPUs;"
        f" μ = {spec.mus[0]:g}; total {elapsed:.0f} s (search + timing).",
        "",
        "Times are the best of several runs of one transition matrix over "
        + (
            "the whole revolution 2π (`--full-period`),"
            if args.full_period
            else "the fundamental period of the system (2π for b = 1, 2π/b for odd b, π for b = 4),"
        ),
        "one BLAS thread.",
        "",
    ]
    for digits in spec.digits:
        lines += [f"## {digits} correct digits in the largest real exponent (ms)", ""]
        head = ["b", "states", "ν_ref"]
        head += [m if is_chebyshev(m) else f"{m} {p}" for m, p in columns]
        head += ["rk45 single / cheb-direct", "cheb, own q (error)"]
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for ref in refs:
            by = {
                (r.method, r.passes): r
                for r in rows
                if r.blades == ref.blades and r.mu == ref.mu and r.digits == digits
            }
            cells = [str(ref.blades), str(ref.states), f"{ref.max_real_exponent:.9f}"]
            for key in columns:
                r = by.get(key)
                cells.append(f"{r.seconds * 1e3:.2f}" if r is not None and r.reached else "n/r")
            cells.append(f"{_ratio(by):.1f}×")
            auto_s, auto_err = automatic(
                spec.rotor, ref.blades, digits, ref.max_real_exponent, args.full_period
            )
            cells.append(f"{auto_s * 1e3:.2f} ({auto_err:.0e})")
            lines.append("| " + " | ".join(cells) + " |")
        lines += ["", "Settings found (terms q for Chebyshev, rtol = atol for integrators):", ""]
        for ref in refs:
            parts = [
                f"{r.method}{'' if is_chebyshev(r.method) else '/' + r.passes}: {r.setting}"
                for r in rows
                if r.blades == ref.blades and r.mu == ref.mu and r.digits == digits
            ]
            lines.append(f"- b = {ref.blades}: " + "; ".join(parts))
        lines.append("")
    top = max(spec.blades)
    floor = lapack_floor(rows, top, max(spec.digits))
    if floor is not None:
        seconds, size = floor
        lines += [
            f"LAPACK floor at b = {top}, {max(spec.digits)} digits: dgesv of the {size}-row "
            f"system with {4 * top} right-hand sides plus dgeev of the {4 * top} × {4 * top} "
            f"Φ take {seconds * 1e3:.3f} ms by themselves.",
            "",
        ]
    text = "\n".join(lines)
    # The committed table is updated deliberately (make bench-update), never by a run.
    out = HERE / "out"
    out.mkdir(exist_ok=True)
    (out / "results.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
