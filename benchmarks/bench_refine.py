"""The extra cost of adaptive refinement on the bundled cases.

Runs each case twice in this process, ``output.refine: off`` then ``auto`` (the
default), on 2 workers into temporary folders, and reports the grid points, the
points refinement added and the wall time of each run (points + refinement +
boundaries; output files not written). The two runs of a case are measured side by
side, so their ratio is meaningful on a loaded machine; the seconds are not.

    python benchmarks/bench_refine.py [configs/smoke.yaml ...]
"""

from __future__ import annotations

import dataclasses
import sys
import tempfile
import time
from pathlib import Path

from rotorstab.sweep.case import load_case
from rotorstab.sweep.runner import run_sweep

HERE = Path(__file__).resolve().parent
CASES = [
    "smoke",
    "wu-sinha-fig1",
    "kaza-kvaternik-fig4",
    "kaza-kvaternik-fig5",
    "kaza-kvaternik-fig6",
]


def measure(path: Path, workers: int = 2) -> dict:
    """Grid size, points added and seconds with refinement off and auto."""
    case = load_case(path)
    out = {"case": case.name, "grid": case.num_points()}
    for mode in ("off", "auto"):
        with tempfile.TemporaryDirectory() as folder:
            started = time.perf_counter()
            result = run_sweep(
                dataclasses.replace(case, refine=mode), Path(folder), workers=workers
            )
            out[f"{mode}_s"] = time.perf_counter() - started
            out[f"{mode}_refine_s"] = result.timings["refine_s"] + result.timings["boundary_s"]
            if mode == "auto":
                out["added"] = result.refinement.get("added", 0)
                out["limited"] = result.refinement.get("limited", 0)
    return out


def main(argv: list[str]) -> None:
    paths = [Path(a) for a in argv] or [HERE.parent / "configs" / f"{c}.yaml" for c in CASES]
    # Warm-up: imports, Chebyshev caches and the worker pool, before the first timing.
    warm = load_case(HERE.parent / "configs" / "smoke.yaml")
    with tempfile.TemporaryDirectory() as folder:
        run_sweep(dataclasses.replace(warm, refine="off"), Path(folder), workers=2)
    print("| case | grid points | added by refinement | off (s) | auto (s) | auto / off |")
    print("|---|---:|---:|---:|---:|---:|")
    for path in paths:
        r = measure(path)
        print(
            f"| {r['case']} | {r['grid']} | {r['added']} ({100 * r['added'] / r['grid']:.0f} %) "
            f"| {r['off_s']:.1f} | {r['auto_s']:.1f} | {r['auto_s'] / r['off_s']:.2f} |",
            flush=True,
        )


if __name__ == "__main__":
    main(sys.argv[1:])
