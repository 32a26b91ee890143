"""Per-point cost of the model options, side by side in one process.

Every configuration evaluates the same 16 × 16 single-blade p–ω_ζ grid at μ = 0.3
(tol 1e-9, ``cheb``) through the sweep's batch entry point
:func:`~rotorstab.sweep.batch.evaluate_items`, in-process (no workers), after one warm-up
call: the baseline, each moment-trim option alone, all of them on, and the
periodic-orbit trims (computed point by point on a 4 × 4 subset, they are slower). Seven
rounds over all configurations, the best round of each. Ratios are against the baseline
measured in the same process, for the wall-clock time and for the process (CPU) time,
which a loaded machine disturbs less (BLAS is single-threaded here, so CPU time is the
work done). Prints a Markdown table (for benchmarks/README.md, section "Model
options").

    python benchmarks/bench_options.py
"""

from __future__ import annotations

import time

import numpy as np

from rotorstab.floquet import single_threaded_blas
from rotorstab.model import RotorParameters
from rotorstab.sweep.batch import evaluate_items

ROUNDS = 7
BASELINE = "baseline (options off)"
CONFIGS = {
    "baseline (options off)": {},
    "precone 0.05": {"precone": 0.05},
    "kp_beta 0.5, kp_zeta 0.2": {"kp_beta": 0.5, "kp_zeta": 0.2},
    "elastic_coupling 0.5": {"elastic_coupling": 0.5},
    "inertia exact": {"inertia": "exact"},
    "all moment-trim options on": {
        "precone": 0.05, "kp_beta": 0.5, "kp_zeta": 0.2, "elastic_coupling": 0.5,
        "inertia": "exact",
    },
    "trim moment-periodic": {"trim": "moment-periodic"},
    "trim moment-periodic, exact": {"trim": "moment-periodic", "inertia": "exact"},
    "trim fixed": {"trim": "fixed", "theta0": 0.25, "theta1c": 0.03, "theta1s": -0.15},
}  # fmt: skip


def _items(options: dict, n: int) -> list:
    grid = [
        RotorParameters(p=float(p), omega_zeta=float(w), mu=0.3, **options).as_dict()
        for p in np.linspace(1.05, 1.5, n)
        for w in np.linspace(0.3, 1.8, n)
    ]
    return list(enumerate(grid))


def _timed(items: list) -> tuple[float, float]:
    """Wall-clock and process (CPU) time of one call, seconds."""
    start, start_cpu = time.perf_counter(), time.process_time()
    evaluate_items(items, "cheb", 1e-9, {}, False)
    return time.perf_counter() - start, time.process_time() - start_cpu


def main() -> None:
    grids = {
        name: _items(options, 4 if options.get("trim", "moment") != "moment" else 16)
        for name, options in CONFIGS.items()
    }
    best = {name: (np.inf, np.inf) for name in CONFIGS}
    with single_threaded_blas():
        for items in grids.values():
            evaluate_items(items[:4], "cheb", 1e-9, {}, False)  # warm-up (caches)
        # Rounds over all configurations, so that a change of the machine's load hits
        # every configuration alike; the best round of each counts.
        for _ in range(ROUNDS):
            for name, items in grids.items():
                wall, cpu = _timed(items)
                best[name] = (min(best[name][0], wall), min(best[name][1], cpu))
    base, base_cpu = (t / len(grids[BASELINE]) for t in best[BASELINE])
    print("| configuration | points | ms/point | × baseline | CPU ms/point | × baseline (CPU) |")
    print("|---|---|---|---|---|---|")
    for name, (wall, cpu) in best.items():
        count = len(grids[name])
        cost, cpu = wall / count, cpu / count
        print(f"| {name} | {count} | {1e3 * cost:.3f} | {cost / base:.2f} "
              f"| {1e3 * cpu:.3f} | {cpu / base_cpu:.2f} |")  # fmt: skip


if __name__ == "__main__":
    main()
