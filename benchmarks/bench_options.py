"""Per-point cost of the model options, side by side in one process.

Every configuration evaluates the same 16 × 16 single-blade p–ω_ζ grid at μ = 0.3
(tol 1e-9, ``cheb``) through the sweep's batch entry point
:func:`~rotorstab.sweep.batch.evaluate_items`, in-process (no workers), after one warm-up
call, best of three: the baseline, each moment-trim option alone, all of them on, and
the periodic-orbit trims (computed point by point on a 4 × 4 subset, they are slower).
Ratios are against the baseline measured in the same process. Prints a Markdown
table (for benchmarks/README.md, section "Model options").

    python benchmarks/bench_options.py
"""

from __future__ import annotations

import time

import numpy as np

from rotorstab.floquet import single_threaded_blas
from rotorstab.model import RotorParameters
from rotorstab.sweep.batch import evaluate_items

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


def _per_point(items: list) -> float:
    evaluate_items(items[:4], "cheb", 1e-9, {}, False)  # warm-up (caches)
    best = np.inf
    for _ in range(3):
        start = time.perf_counter()
        evaluate_items(items, "cheb", 1e-9, {}, False)
        best = min(best, time.perf_counter() - start)
    return best / len(items)


def main() -> None:
    rows = []
    with single_threaded_blas():
        for name, options in CONFIGS.items():
            n = 4 if options.get("trim", "moment") != "moment" else 16
            rows.append((name, n * n, _per_point(_items(options, n))))
    base = rows[0][2]
    print("| configuration | points | ms/point | × baseline |")
    print("|---|---|---|---|")
    for name, count, cost in rows:
        print(f"| {name} | {count} | {1e3 * cost:.3f} | {cost / base:.2f} |")


if __name__ == "__main__":
    main()
