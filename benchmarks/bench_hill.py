"""Hill's method and the constant-coefficient approximation on the Wu & Sinha (1994) rotors.

1. Cost: ``hill`` against ``cheb-direct``, each at its cheapest setting (truncation N,
   Chebyshev terms q) that gets the largest real exponent right to 4 and 7 significant
   digits, b = 1 … 5 (full multi-blade systems), μ = 0.4, p = ω_ζ = 1.2 and the other
   defaults of Wu & Sinha (1994) — timed side by side in this one process
   (rotorstab/sweep/compare.py for the reference, the search and the timing). Also
   ``hill`` choosing N itself for tol = the error the digits allow.
2. Error of ``averaged`` (Kaza & Kvaternik 1979) against μ for b = 3, 4, 5: its largest
   real exponent minus the Floquet one (``cheb`` at tol 1e-11), μ = 0 … 0.5, and the
   same for the averaged rotating single blade (b = 1) for contrast. Written as a
   table and a picture, benchmarks/averaged_error.png.

Writes benchmarks/hill_results.md.

    python benchmarks/bench_hill.py [--quick]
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
from rotorstab.model import RotorParameters, build_system, trim
from rotorstab.sweep.compare import (
    CompareSpec,
    correct_digits_threshold,
    rotor_system,
    run_compare,
)

HERE = Path(__file__).resolve().parent
ROTOR = RotorParameters(p=1.2, omega_zeta=1.2)


def automatic(blades: int, digits: int, reference: float) -> tuple[float, float, int]:
    """hill with N chosen for tol = the error the digits allow: (best s, error, N)."""
    system = rotor_system(ROTOR, blades, 0.4)
    tol = correct_digits_threshold(reference, digits)
    best = math.inf
    with single_threaded_blas():
        for _ in range(3):
            start = time.perf_counter()
            r = floquet(system, "hill", tol=tol)
            best = min(best, time.perf_counter() - start)
    return best, abs(r.max_real_exponent - reference), r.work["harmonics"]


def averaged_errors(blades: int, mus: np.ndarray) -> np.ndarray:
    """ν_averaged − ν_Floquet at each μ (full multi-blade system; b = 1 a single blade)."""
    out = []
    for mu in mus:
        params = ROTOR.replace(blades=blades, mu=float(mu))
        system = build_system(params, trim(params), full_mbc=True)
        exact = floquet(system, "cheb", tol=1e-11).max_real_exponent
        out.append(floquet(system, "averaged").max_real_exponent - exact)
    return np.array(out)


def plot(mus: np.ndarray, errors: dict[int, np.ndarray], path: Path) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.4), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    for b, err in errors.items():
        label = f"b = {b} (multi-blade)" if b >= 3 else f"b = {b} (rotating frame)"
        ax.semilogy(mus, np.maximum(np.abs(err), 1e-16), marker="o", label=label,
                    linestyle="-" if b >= 3 else "--")  # fmt: skip
    ax.set_xlabel("advance ratio μ")
    ax.set_ylabel("|ν_averaged − ν_Floquet| (per rev)")
    ax.set_title("Constant-coefficient approximation: error of the largest real exponent\n"
                 "p = ω_ζ = 1.2, γ = 5, C_T/σ = 0.2 (Floquet: cheb, tol 1e-11)",
                 fontsize="medium")  # fmt: skip
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.savefig(path, dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer blades and μ")
    args = parser.parse_args()
    blades = (1, 3) if args.quick else (1, 2, 3, 4, 5)
    started = time.perf_counter()
    spec = CompareSpec(
        rotor=ROTOR, methods=("cheb-direct", "hill"), blades=blades, mus=(0.4,),
        digits=(4, 7), min_time=0.05 if args.quick else 0.2,
    )  # fmt: skip
    rows, refs = run_compare(spec)
    lines = [
        "# Hill's method and the constant-coefficient approximation",
        "",
        f"rotorstab {__version__}, Python {platform.python_version()}, numpy "
        f"{np.__version__}, scipy {scipy.__version__}, {os.cpu_count()} cores, "
        f"one BLAS thread; `python benchmarks/bench_hill.py{' --quick' if args.quick else ''}`"
        f" ({sys.platform}). The machine was shared with other jobs: times are noisy, "
        "the ratios (measured side by side) less so.",
        "",
    ]
    for digits in spec.digits:
        lines += [
            f"## {digits} correct digits: best time per transition matrix (ms)",
            "",
            "| b | states | ν_ref | cheb-direct (q) | hill (N) | hill / cheb-direct "
            "| hill, own N: ms (error, N) |",
            "|---|---|---|---|---|---|---|",
        ]
        for ref in refs:
            cell = {r.method: r for r in rows if r.blades == ref.blades and r.digits == digits}
            c, h = cell["cheb-direct"], cell["hill"]
            ratio = h.seconds / c.seconds if c.reached and h.reached else math.nan
            t_auto, e_auto, n_auto = automatic(ref.blades, digits, ref.max_real_exponent)
            lines.append(
                f"| {ref.blades} | {ref.states} | {ref.max_real_exponent:.9f} "
                f"| {c.seconds * 1e3:.2f} ({c.setting}) | {h.seconds * 1e3:.2f} ({h.setting}) "
                f"| {ratio:.1f}× | {t_auto * 1e3:.2f} ({e_auto:.0e}, N = {n_auto}) |"
            )
        lines.append("")
    mus = np.linspace(0.0, 0.5, 6 if args.quick else 11)
    errors = {b: averaged_errors(b, mus) for b in ((1, 3) if args.quick else (1, 3, 4, 5))}
    png = HERE / "averaged_error.png"
    plot(mus, errors, png)
    lines += [
        "## Error of `averaged` against μ (ν_averaged − ν_Floquet, per rev)",
        "",
        "| μ | " + " | ".join(f"b = {b}" for b in errors) + " |",
        "|---" * (len(errors) + 1) + "|",
    ]
    for i, mu in enumerate(mus):
        lines.append(f"| {mu:.2f} | " + " | ".join(f"{e[i]:+.2e}" for e in errors.values()) + " |")
    lines += ["", f"Picture: `{png.name}`. Total {time.perf_counter() - started:.0f} s.", ""]
    text = "\n".join(lines)
    (HERE / "hill_results.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
