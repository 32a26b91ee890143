"""What the mode analysis costs the batched sweep path, measured side by side.

Evaluates a single-blade 32 × 32 p–ω_ζ map at μ = 0.4, tol 1e-8 (the grid of
bench_sweep.py, coarser) in this process, in batches of 64 as a sweep's workers do,
alternately with the mode analysis and with it replaced by stand-ins that cost
nothing (no resolved frequencies, names or shapes: the rows of before the analysis).
Eight rounds of each, interleaved, so that a loaded machine slows both alike; prints
the ratio of the fastest rounds and the median ratio. Under a minute.

    python benchmarks/bench_modes.py
"""

from __future__ import annotations

import time

import numpy as np

import rotorstab.sweep.batch as batch
from rotorstab.floquet import single_threaded_blas
from rotorstab.floquet.modes import FloquetModes

REAL = (batch.fourier_modes, batch.mode_names, batch.exponent_entries, batch.shape_rows)


def _no_modes(damping, stiffness, period, exponents, vectors, **_):
    P, N = exponents.shape
    zero = np.zeros((P, N))
    return FloquetModes(exponents, zero, zero, zero.astype(int), zero[..., None], zero[..., None])


def _no_names(coordinates, modes):
    return [[""] * modes.exponents.shape[1] for _ in range(modes.exponents.shape[0])]


def _old_entries(exponents, multipliers, frequency, damping, names, shapes):
    pairs = zip(exponents, multipliers, strict=True)
    return [[float(s.real), float(s.imag), float(abs(m))] for s, m in pairs]


def _no_shapes(shapes):
    return [[[]] * shapes.shape[1]] * shapes.shape[0]


STANDINS = (_no_modes, _no_names, _old_entries, _no_shapes)


def _use(functions) -> None:
    batch.fourier_modes, batch.mode_names, batch.exponent_entries, batch.shape_rows = functions


def main() -> None:
    points = [
        {"p": float(p), "omega_zeta": float(w), "mu": 0.4}
        for p in np.linspace(1.0, 1.5, 32)
        for w in np.linspace(0.6, 2.0, 32)
    ]
    items = list(enumerate(points))

    def run() -> float:
        start = time.perf_counter()
        for k in range(0, len(items), 64):
            batch.evaluate_items(items[k : k + 64], "cheb", 1e-8, {}, False)
        return time.perf_counter() - start

    on, off = [], []
    with single_threaded_blas():
        run()  # warm the caches
        for _ in range(8):
            _use(REAL)
            on.append(run())
            _use(STANDINS)
            off.append(run())
    _use(REAL)
    ratio = np.array(on) / np.array(off)
    print(f"with the mode analysis: {len(items) / min(on):.0f} points/s (fastest round)")
    print(f"without it:             {len(items) / min(off):.0f} points/s")
    print(f"time ratio: fastest rounds {min(on) / min(off):.3f}, median {np.median(ratio):.3f}")


if __name__ == "__main__":
    main()
