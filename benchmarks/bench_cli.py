"""The whole command as a user times it: ``rotorstab sweep`` end to end, 1 against 2 workers.

Every run is a fresh process (imports, caches, the pool's start-up, the boundary
refinement and the output files all included), its wall time measured from outside.
The configurations are interleaved (w=1, w=2, w=1, ...) so that a change of the
machine's load hits both alike; each figure is the median of the repeats, with the
spread (min–max) beside it.

Also timed, for the fixed costs: the bare ``import numpy, scipy.linalg,
matplotlib.pyplot`` (the floor of any command that computes and draws), and
``rotorstab --version`` / ``--help``.

    python benchmarks/bench_cli.py [--repeats 3] [--sizes 1,96,1600,10000]

Writes benchmarks/out/cli_results.md (``make bench``; the committed table in
benchmarks/README.md is updated by hand from it).
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROTORSTAB = [sys.executable, "-m", "rotorstab"]

CASE = """
name: bench-cli
parameters:
  p: {p}
  omega_zeta: {omega_zeta}
  mu: 0.4
solver:
  method: cheb
  tol: 1.0e-9
"""


#: Speed-ups (``--workers 1`` wall over ``--workers 2`` wall) measured before, beside
#: which each run prints its own: the issue's report (a user's 2-core machine, loky
#: workers started at once), the head start (loky workers started once the timed work
#: outweighs them), the fork pool (workers forked from the sweep, figures drawn
#: beside the tables) and the easel (workers encoding their results, the figure's
#: imports ahead of it), all of 2026-12-18 (benchmarks/README.md).
BEFORE = {
    1: ("–", "1.01×", "0.91×", "0.96×"),
    96: ("0.83× (smoke)", "0.95×", "0.95×", "1.18×"),
    1600: ("0.72×", "0.99×", "0.92×", "1.14×"),
    10000: ("1.3×", "1.11×", "1.21×", "1.48×"),
}


def _grid(points: int) -> str:
    """A p–ω_ζ grid of about ``points`` points (square), or one point."""
    if points == 1:
        return CASE.format(p=1.2, omega_zeta=1.2)
    n = max(2, round(math.sqrt(points)))
    return CASE.format(
        p=f"{{start: 1.0, stop: 1.5, num: {n}}}",
        omega_zeta=f"{{start: 0.6, stop: 2.0, num: {n}}}",
    )


def _wall(command: list[str]) -> float:
    started = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - started


def _stats(times: list[float]) -> str:
    return f"{statistics.median(times):.2f} s ({min(times):.2f}–{max(times):.2f})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--sizes", default="1,96,1600,10000")
    args = parser.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    lines = [
        "# `rotorstab sweep` end to end, 1 against 2 workers",
        "",
        f"{platform.node()}, {os.cpu_count()} cores, Python {platform.python_version()},"
        f" {time.strftime('%Y-%m-%d %H:%M')}; median of {args.repeats} cold runs"
        " (min–max), interleaved.",
        "",
    ]
    fixed = {
        "python -c 'import numpy, scipy.linalg, matplotlib.pyplot'": [
            sys.executable,
            "-c",
            "import numpy, scipy.linalg, matplotlib.pyplot",
        ],
        "rotorstab --version": [*ROTORSTAB, "--version"],
        "rotorstab --help": [*ROTORSTAB, "--help"],
    }
    times: dict[str, list[float]] = {k: [] for k in fixed}
    for _ in range(args.repeats):
        for name, command in fixed.items():
            times[name].append(_wall(command))
    lines += ["| command | wall |", "|---|---|"]
    lines += [f"| `{name}` | {_stats(t)} |" for name, t in times.items()]
    floor = statistics.median(times[next(iter(fixed))])
    lines += [
        "",
        "| points | --workers 1 | --workers 2 | speed-up (paired: median, min–max) |"
        " before: reported | before: head start | before: fork pool | before: easel |",
        "|---|---|---|---|---|---|---|---|",
    ]
    with tempfile.TemporaryDirectory() as tmp:
        for size in sizes:
            case = Path(tmp) / f"case{size}.yaml"
            case.write_text(_grid(size))
            runs: dict[int, list[float]] = {1: [], 2: []}
            for repeat in range(args.repeats):
                for workers in (1, 2):
                    out = Path(tmp) / f"out{size}-{workers}-{repeat}"
                    command = [*ROTORSTAB, "sweep", str(case), "--out", str(out), "-q", "-j"]
                    runs[workers].append(_wall([*command, str(workers)]))
            # Each repeat's pair ran back to back: its ratio is less moved by the
            # machine's load drifting than the ratio of the medians.
            ratios = [one / two for one, two in zip(runs[1], runs[2], strict=True)]
            ratio = f"{statistics.median(ratios):.2f}× ({min(ratios):.2f}–{max(ratios):.2f})"
            before = " | ".join(BEFORE.get(size, ("", "", "", "")))
            lines.append(f"| {size} | {_stats(runs[1])} | {_stats(runs[2])} | {ratio} | {before} |")
            print(lines[-1], flush=True)
            if size == 1:
                one = statistics.median(runs[2])
    if 1 in sizes:
        lines += [
            "",
            f"A 1-point sweep (default 2 workers) takes {one / floor:.2f}× the bare imports"
            " (1.76× before, 2026-12-18; the target is ≤ 1.5×).",
        ]
    out = HERE / "out"
    out.mkdir(exist_ok=True)
    (out / "cli_results.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
