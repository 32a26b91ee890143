"""Sweep throughput: a single-blade 100 × 100 p–ω_ζ map at μ = 0.4, tol 1e-8.

Measures, each configuration in a fresh Python process (so "cold" includes the
process's imports, Chebyshev caches and, with 2 workers, the loky pool start) and
then again in the same process ("warm": caches filled, the loky executor reused):

(a) points/s of the ``cheb`` sweep on 2 workers;
(b) the same map with ``rk45``, timed on a 20 × 20 subset of the same ranges and
    extrapolated per point (rk45 is ~100× slower: the full map would take minutes);
(c) the ``cheb`` sweep on 1 worker (in-process), for the 1 → 2 worker speed-up;
(d) the per-point cost of the ``cheb`` batch path against its LAPACK calls alone
    (:func:`lapack_floor`); ``--floor`` measures only that, ``--runs`` times (median
    and range), and ``--beside COMMIT`` times that commit's code in turn in the same
    process (before and after side by side).

"points/s" is grid points over the wall time of the points stage of
:func:`~rotorstab.sweep.runner.run_sweep` (journal included; the boundary refinement,
timed separately, and the output files are not). Writes benchmarks/out/sweep_results.md
(ignored by git; ``make bench-update`` copies it over benchmarks/sweep_results.md).

    python benchmarks/bench_sweep.py
    python benchmarks/bench_sweep.py --floor --runs 7 --beside fcdc385
"""

from __future__ import annotations

import argparse
import importlib
import io
import json
import os
import platform
import re
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
CASE = """
name: bench-sweep
parameters:
  blades: 1
  p: {{start: 1.0, stop: 1.5, num: {n}}}
  omega_zeta: {{start: 0.6, stop: 2.0, num: {n}}}
  mu: 0.4
solver:
  method: {method}
  tol: 1.0e-8
"""
TARGETS = {"points_per_s": 5000.0, "vs_rk45": 50.0, "speedup": 1.7}
#: lapack_floor of commit fcdc385, measured beside this code (``--floor --runs 7
#: --beside fcdc385``, benchmarks/README.md, "Per-point cost against the LAPACK floor"),
#: beside which the report puts today's figures.
BEFORE_FLOOR = (
    "0.173–0.190 ms a point against a floor of 0.056–0.061 ms in CPU time, 2.96–3.22× "
    "(median 3.12×; wall 3.12–3.24×)"
)


def one(method: str, n: int, workers: int) -> dict:
    """Child process: the sweep twice (cold, warm); its timings as a dict."""
    started = time.perf_counter()
    from rotorstab.sweep.case import parse_case
    from rotorstab.sweep.runner import run_sweep

    imports = time.perf_counter() - started
    case = parse_case(CASE.format(n=n, method=method), "bench.yaml")
    out = {"method": method, "n": n, "points": n * n, "workers": workers, "imports_s": imports}
    with tempfile.TemporaryDirectory() as tmp:
        for run in ("cold", "warm"):
            t0 = time.perf_counter()
            result = run_sweep(case, Path(tmp) / run, workers=workers)
            out[run] = {
                "points_s": result.timings["points_s"],
                "boundary_s": result.timings["boundary_s"],
                "wall_s": time.perf_counter() - t0,
                "counts": result.counts,
            }
    return out


#: numpy.linalg functions that call LAPACK (all of them the batch path uses).
LAPACK = ("solve", "inv", "eig", "eigvals", "eigh", "svd", "slogdet", "det", "lstsq")


def package_at(commit: str) -> str:
    """The ``rotorstab`` package of a git commit, importable beside today's under another name.

    ``git archive`` of the commit's ``rotorstab/`` into a temporary folder, renamed
    ``rotorstab_<commit>`` (every ``rotorstab`` identifier in its sources too) and put on
    ``sys.path``: :func:`lapack_floor` then times it and today's code in turn in one
    process, the "before" and "after" of a change side by side.
    """
    name = "rotorstab_" + re.sub(r"\W", "_", commit)
    tmp = Path(tempfile.mkdtemp(prefix="rotorstab-before-"))
    archive = subprocess.run(
        ["git", "-C", str(HERE.parent), "archive", commit, "rotorstab"],
        check=True, capture_output=True,
    ).stdout  # fmt: skip
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(tmp, filter="data")
    (tmp / "rotorstab").rename(tmp / name)
    for path in (tmp / name).rglob("*.py"):
        path.write_text(re.sub(r"\brotorstab\b", name, path.read_text()))
    sys.path.insert(0, str(tmp))
    return name


def lapack_floor(n: int = 32, repeats: int = 7, packages: tuple[str, ...] = ("rotorstab",)) -> dict:
    """Per-point cost of the ``cheb`` batch path against its LAPACK calls alone.

    On an n × n subset of the map's ranges, in this process and with one BLAS thread
    (as the sweep runs its batches: :func:`rotorstab.floquet.single_threaded_blas`):
    the batch evaluator on the sweep's batches, once to fill the caches and once with
    every numpy.linalg LAPACK call recorded (its arguments copied, memory layout kept);
    then, ``repeats`` times in turn, the batch evaluator and the recorded calls alone
    replayed on the same stacks, the best of each. Interleaving them lets both see the
    same load of a busy machine. The ratio says how far the per-point cost is from what
    LAPACK itself needs. With several ``packages`` (e.g. one of :func:`package_at`),
    each is measured so, all in turn in every repeat; the result is that of the first,
    the others' under ``"beside"``.
    """
    from rotorstab.floquet import single_threaded_blas
    from rotorstab.sweep.workers import vector_batch_size

    originals = {name: getattr(np.linalg, name) for name in LAPACK}
    runs = []
    for package in packages:
        evaluate = importlib.import_module(f"{package}.sweep.batch").evaluate_items
        parse_case = importlib.import_module(f"{package}.sweep.case").parse_case
        case = parse_case(CASE.format(n=n, method="cheb"), "bench.yaml")
        grid = importlib.import_module(f"{package}.sweep.lazygrid").Grid(case)
        items = [(i, grid[i]) for i in range(len(grid))]
        # The batches of the map's sweep (10⁴ points, 2 workers), not of this subset.
        size = vector_batch_size(10_000, 2)
        batches = [items[k : k + size] for k in range(0, len(items), size)]
        args = (case.method, case.tol, dict(case.options), case.full_mbc)
        runs.append({"package": package, "evaluate": evaluate, "batches": batches,
                     "args": args, "calls": [], "points": len(items), "batch": size,
                     "best": np.inf, "floor": np.inf, "best_cpu": np.inf,
                     "floor_cpu": np.inf})  # fmt: skip

    def recorder(name: str, calls: list):
        def call(*a, **k):
            copied = [x.copy(order="K") if isinstance(x, np.ndarray) else x for x in a]
            calls.append((name, copied, k))
            return originals[name](*a, **k)

        return call

    with single_threaded_blas():
        for run in runs:
            for batch in run["batches"]:  # fills the caches
                run["evaluate"](batch, *run["args"])
            for name in LAPACK:
                setattr(np.linalg, name, recorder(name, run["calls"]))
            try:
                for batch in run["batches"]:
                    run["evaluate"](batch, *run["args"])
            finally:
                for name, function in originals.items():
                    setattr(np.linalg, name, function)
        for _ in range(repeats):
            for run in runs:
                t0, c0 = time.perf_counter(), time.process_time()
                for batch in run["batches"]:
                    run["evaluate"](batch, *run["args"])
                run["best"] = min(run["best"], time.perf_counter() - t0)
                run["best_cpu"] = min(run["best_cpu"], time.process_time() - c0)
                t0, c0 = time.perf_counter(), time.process_time()
                for name, a, k in run["calls"]:
                    originals[name](*a, **k)
                run["floor"] = min(run["floor"], time.perf_counter() - t0)
                run["floor_cpu"] = min(run["floor_cpu"], time.process_time() - c0)
    results = [_floor_result(run) for run in runs]
    return {**results[0], "beside": results[1:]}


def _floor_result(run: dict) -> dict:
    counts: dict[str, int] = {}
    for name, _, _ in run["calls"]:
        counts[name] = counts.get(name, 0) + 1
    points, best, floor = run["points"], run["best"], run["floor"]
    return {
        "package": run["package"], "points": points, "batch": run["batch"],
        "point_ms": best / points * 1e3, "floor_ms": floor / points * 1e3,
        "ratio": best / floor,
        # CPU time of this process (one BLAS thread): what other jobs on a loaded
        # machine take of the wall time is not in it.
        "point_cpu_ms": run["best_cpu"] / points * 1e3,
        "floor_cpu_ms": run["floor_cpu"] / points * 1e3,
        "ratio_cpu": run["best_cpu"] / run["floor_cpu"], "calls": counts,
    }  # fmt: skip


def floor_runs(runs: int, beside: str | None) -> None:
    """``--floor``: :func:`lapack_floor` ``runs`` times; median and range of each ratio."""
    packages = ("rotorstab", package_at(beside)) if beside else ("rotorstab",)
    found = []
    for k in range(runs):
        result = lapack_floor(packages=packages)
        found.append([result, *result["beside"]])
        print(f"run {k + 1}: " + "; ".join(
            f"{r['package']} {r['point_cpu_ms']:.3f} / {r['floor_cpu_ms']:.3f} ms = "
            f"{r['ratio_cpu']:.2f}x CPU ({r['ratio']:.2f}x wall)" for r in found[-1]
        ), file=sys.stderr)  # fmt: skip
    for j, package in enumerate(packages):
        rows = [run[j] for run in found]
        print(f"{package}: calls {rows[0]['calls']}")
        for key, label in (("point_cpu_ms", "per point, CPU ms"), ("floor_cpu_ms", "floor, CPU ms"),
                           ("ratio_cpu", "ratio, CPU"), ("point_ms", "per point, wall ms"),
                           ("floor_ms", "floor, wall ms"), ("ratio", "ratio, wall")):  # fmt: skip
            values = [r[key] for r in rows]
            print(f"  {label:20s} median {np.median(values):.3f}  range {min(values):.3f}–"
                  f"{max(values):.3f}")  # fmt: skip


def measure(method: str, n: int, workers: int) -> dict:
    """Run :func:`one` in a fresh interpreter."""
    code = (
        f"import json, sys; sys.path.insert(0, {str(HERE)!r}); import bench_sweep as b; "
        f"print(json.dumps(b.one({method!r}, {n}, {workers})))"
    )
    proc = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _rate(m: dict, run: str) -> float:
    return m["points"] / m[run]["points_s"]


def main() -> None:
    print("bench_sweep: cheb 100x100 on 2 workers ...", file=sys.stderr)
    cheb2 = measure("cheb", 100, 2)
    print("bench_sweep: cheb 100x100 on 1 worker ...", file=sys.stderr)
    cheb1 = measure("cheb", 100, 1)
    print("bench_sweep: rk45 20x20 on 2 workers ...", file=sys.stderr)
    rk2 = measure("rk45", 20, 2)

    print("bench_sweep: cheb per-point cost against its LAPACK calls ...", file=sys.stderr)
    floor = lapack_floor()

    rows = []
    summary = {}
    for run in ("cold", "warm"):
        r2, r1, rk = _rate(cheb2, run), _rate(cheb1, run), _rate(rk2, run)
        summary[run] = {"cheb2": r2, "cheb1": r1, "rk45": rk, "ratio": r2 / rk, "speedup": r2 / r1}
        rows.append(
            f"| {run} | {r2:,.0f} | {r1:,.0f} | {r2 / r1:.2f}× | {rk:,.1f} | {r2 / rk:,.0f}× "
            f"| {cheb2[run]['points_s']:.2f} s | {cheb2[run]['boundary_s']:.2f} s |"
        )

    def verdict(value: float, target: float) -> str:
        return "met" if value >= target else "**missed**"

    warm, cold = summary["warm"], summary["cold"]
    text = f"""# Sweep benchmark (benchmarks/bench_sweep.py)

Single-blade 100 × 100 p–ω_ζ map (p 1.0–1.5, ω_ζ 0.6–2.0), μ = 0.4, tol 1e-8, the
Wu & Sinha (1994) rotor defaults. Each configuration runs in a fresh Python process, twice:
**cold** (first sweep of the process: imports done, but Chebyshev caches empty and,
on 2 workers, the loky pool started and each worker importing numpy/scipy/rotorstab)
and **warm** (a second sweep in the same process: caches filled, executor reused).
points/s = 10⁴ grid points / wall time of the points stage (journal writes included;
the boundary refinement is timed separately and output files are not written).
rk45 was timed on a 20 × 20 subset of the same ranges (400 points) and is reported
per point (its 10⁴-point map would take minutes).

| run | cheb 2 workers (pt/s) | cheb 1 worker (pt/s) | 1 → 2 | rk45 2 workers (pt/s) |\
 cheb / rk45 | cheb 2w points stage | boundary (2w) |
|---|---|---|---|---|---|---|---|
{chr(10).join(rows)}

Targets (issue 6), warm / cold:

- ≥ 5,000 points/s on 2 workers: {warm["cheb2"]:,.0f} / {cold["cheb2"]:,.0f} —
  {verdict(warm["cheb2"], TARGETS["points_per_s"])} warm,
  {verdict(cold["cheb2"], TARGETS["points_per_s"])} cold.
- ≥ 50× faster than rk45: {warm["ratio"]:,.0f}× / {cold["ratio"]:,.0f}× —
  {verdict(warm["ratio"], TARGETS["vs_rk45"])} warm,
  {verdict(cold["ratio"], TARGETS["vs_rk45"])} cold.
- ≥ 1.7× from 1 to 2 workers: {warm["speedup"]:.2f}× / {cold["speedup"]:.2f}× —
  {verdict(warm["speedup"], TARGETS["speedup"])} warm,
  {verdict(cold["speedup"], TARGETS["speedup"])} cold.

Cold 2-worker runs pay the loky pool start (two worker processes importing numpy,
scipy and rotorstab, ~1 s on this machine) inside the points stage: on a 10⁴-point
map that is a large share of the ~2 s; on 10⁵–10⁶ points it is negligible.
Imports of the parent process: {cheb2["imports_s"]:.2f} s (not in any number above).

## Per-point cost against the LAPACK floor

The `cheb` batch path on a {floor["points"]}-point subset of the same ranges, batches of
{floor["batch"]} as a 1-worker sweep makes them, one BLAS thread, in one process:
{floor["point_ms"]:.3f} ms a point; the numpy.linalg LAPACK calls it makes (recorded, then
replayed alone on the same stacks, alternating with the evaluator, best of 7 each:
{", ".join(f"{k} ×{v}" for k, v in floor["calls"].items())}) take {floor["floor_ms"]:.3f} ms a
point: **{floor["ratio"]:.2f}×** the floor (target ≤ 3×). In CPU time of the process (what
other jobs take of a loaded machine is not in it): {floor["point_cpu_ms"]:.3f} against
{floor["floor_cpu_ms"]:.3f} ms, **{floor["ratio_cpu"]:.2f}×**. Before the mode analysis
took its samples from the Chebyshev solutions (commit fcdc385, the same measurement beside
this code, seven runs on the loaded machine, 2026-12-18): {BEFORE_FLOOR}.

## Memory (measured by hand with `/usr/bin/time -v`, not by this script)

`rotorstab sweep` of a single-blade p 100 × ω_ζ 100 × μ grid, `cheb`, tol 1e-6,
`--workers 2`, all outputs written (peak RSS of the largest process):

| points | peak RSS | wall time | points stage | boundaries | journal / points.csv / exponents.csv |
|---|---|---|---|---|---|
| 10⁵ (μ × 10), before streaming (commit 8862f75) | 569 MB | 44 s | | | |
| 10⁵ (μ × 10) | 142 MB | 36 s | 15.8 s | 3.3 s | 94 / 36 / 41 MB |
| 10⁶ (μ × 100) | 286 MB | 273 s | 150 s | 22 s | 955 / 368 / 469 MB |

The sweep keeps ~19 bytes per point in memory (journal offset, ν, status, exponent
count); points.csv and exponents.csv are streamed from the journal in grid order.
About 100 s of the 10⁶-point wall time is writing the two CSV files (two passes over
the 955 MB journal: JSON parsing and float formatting in Python).

Machine: {platform.platform()}, Python {platform.python_version()}, numpy {np.__version__},
{os.cpu_count()} CPUs.

Raw: `{json.dumps({"cheb2": cheb2, "cheb1": cheb1, "rk45": rk2, "floor": floor})}`
"""
    # The committed table is updated deliberately (make bench-update), never by a run.
    out = HERE / "out"
    out.mkdir(exist_ok=True)
    (out / "sweep_results.md").write_text(text)
    print(text)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--floor", action="store_true", help="only the LAPACK-floor ratio")
    parser.add_argument("--runs", type=int, default=5, help="--floor: runs (default 5)")
    parser.add_argument("--beside", metavar="COMMIT", help="--floor: also a commit's code")
    options = parser.parse_args()
    if options.floor:
        floor_runs(options.runs, options.beside)
    else:
        main()
