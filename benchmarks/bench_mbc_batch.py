"""Per-point cost of full-MBC sweeps (b = 3, 4, 5): the batched path against one call a point.

For each b, a 5 × 5 p–ω_ζ grid (p 1.0–1.4, ω_ζ 0.4–1.6, flap-lag, tol 1e-8, ``cheb``)
in hover (μ = 0) and forward flight (μ = 0.3) is evaluated in one process, one BLAS
thread, side by side:

- **batch**: :func:`rotorstab.sweep.batch.evaluate_items` with ``full_mbc`` on, the
  sweep workers' entry point, in batches of 64 points (what
  :func:`~rotorstab.sweep.workers.vector_batch_size` gives a 1,000-point sweep);
- **one call**: :func:`rotorstab.sweep.point.evaluate_point_full` per point (the
  scalar path every full-MBC point took before), with today's mode analysis;
- **one call (before)**: the same, with the cluster separation of the mode analysis
  done one cluster at a time, as before this path was added (the rest of the one-point
  path is unchanged), i.e. the one-call cost a user had.

The three take turns, five rounds, and each is timed best of the five; the ratio
columns are per-point cost over the one-call cost. Also checked: the batched rows
have the status and critical mode of the one-call rows, and their largest real
exponents agree within tol. Writes benchmarks/out/mbc_batch_results.md (ignored; the
committed benchmarks/mbc_batch_results.md is updated by hand).

    python benchmarks/bench_mbc_batch.py
"""

from __future__ import annotations

import contextlib
import platform
import time
from pathlib import Path

import numpy as np

import rotorstab.floquet.modes as floquet_modes
from rotorstab.floquet import single_threaded_blas
from rotorstab.sweep.batch import evaluate_items
from rotorstab.sweep.point import evaluate_point_full

HERE = Path(__file__).resolve().parent
TOL = 1e-8
GRID = 5
BATCH = 64
ROUNDS = 5


def points(blades: int, mu: float) -> list[dict]:
    return [
        dict(blades=blades, p=float(p), omega_zeta=float(w), mu=mu)
        for p in np.linspace(1.0, 1.4, GRID)
        for w in np.linspace(0.4, 1.6, GRID)
    ]


@contextlib.contextmanager
def one_cluster_at_a_time():
    """The mode analysis' cluster separation as it was: a Python loop over clusters."""
    batched = floquet_modes._separate_many

    def loop(basis, phis, s, t, n, groups):
        return np.stack(
            [floquet_modes._separate(basis[i], phis[i], s[i], t, n, groups) for i in range(len(s))]
        )

    floquet_modes._separate_many = loop
    try:
        yield
    finally:
        floquet_modes._separate_many = batched


def interleaved(runs: dict, rounds: int = ROUNDS) -> dict[str, float]:
    """Best time of each run over ``rounds`` rounds, the runs taking turns in each round.

    On a shared machine the load moves within seconds; taking turns exposes every run
    to the same load, and the best of the rounds is the least disturbed.
    """
    times: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(rounds):
        for name, run in runs.items():
            start = time.perf_counter()
            run()
            times[name].append(time.perf_counter() - start)
    return {name: min(t) for name, t in times.items()}


def main() -> None:
    lines = [
        "# Full-MBC sweeps: batched path against one call a point",
        "",
        f"{GRID}×{GRID} p–ω_ζ grid per row, flap-lag, tol {TOL:g}, cheb; ms per point, "
        "best of 5 interleaved rounds, one process, one BLAS thread. "
        f"Python {platform.python_version()}, numpy {np.__version__}.",
        "",
        "| b | μ | batch | one call | one call (before) | batch / one call | "
        "batch / one call (before) | same verdicts and critical modes | max Δν |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    with single_threaded_blas():
        for blades in (3, 4, 5):
            for mu in (0.0, 0.3):
                pts = points(blades, mu)
                items = list(enumerate(pts))

                def batched(items=items):
                    out = []
                    for i in range(0, len(items), BATCH):
                        out += evaluate_items(items[i : i + BATCH], "cheb", TOL, {}, True)
                    return out

                def scalar(items=items):
                    return [
                        evaluate_point_full({**p, "index": i}, "cheb", TOL, {}, True)
                        for i, p in items
                    ]

                batched(items[:4])  # warm the caches (Chebyshev tables, imports)
                scalar(items[:2])

                def before(scalar=scalar):
                    with one_cluster_at_a_time():
                        scalar()

                best = interleaved({"batch": batched, "one": scalar, "before": before})
                t_batch, t_one, t_before = (best[k] / len(pts) for k in ("batch", "one", "before"))
                rows_b, rows_s = batched(), scalar()
                same = all(
                    e["row"]["status"] == r["status"]
                    and e["row"]["critical_mode"] == r["critical_mode"]
                    for e, (r, _) in zip(rows_b, rows_s, strict=True)
                )
                dnu = max(
                    abs(e["row"]["max_real_exponent"] - r["max_real_exponent"])
                    for e, (r, _) in zip(rows_b, rows_s, strict=True)
                )
                line = (
                    f"| {blades} | {mu:g} | {1e3 * t_batch:.2f} | {1e3 * t_one:.2f} | "
                    f"{1e3 * t_before:.2f} | {t_batch / t_one:.2f} | {t_batch / t_before:.2f} | "
                    f"{'yes' if same else 'NO'} | {dnu:.1e} |"
                )
                print(line, flush=True)
                lines.append(line)
    # benchmarks/out/ (ignored): the committed table is updated by hand, never by a run.
    (HERE / "out").mkdir(exist_ok=True)
    (HERE / "out" / "mbc_batch_results.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
