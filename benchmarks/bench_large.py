"""A large map end to end: wall time, the output stage's share, peak memory, journal size.

Runs ``rotorstab sweep`` (a fresh process, ``--workers 2 --no-cache``) on a single-blade
p 100 × ω_ζ 100 × μ grid of about ``--points`` points (cheb, tol 1e-6) and reports:

- the wall time of the command, run.json's sweep time (points, refinement, boundaries)
  and its ``outputs_s`` (writing the files before run.json), and their share of the
  wall time (the rest is the process's start-up and the run.json itself);
- the peak RSS of the largest process (``getrusage`` of the children);
- the journal's size per point (run.json ``journal``).

Then, in this process and on the finished folder (resumed: nothing computed), the two
CSV writers side by side, interleaved, best of ``--repeats``: the one-pass block writer
(:func:`rotorstab.output.tables.write_point_tables`) against write_csv of the lazy rows
(the previous writer, row by row, over the same journal), with a check that their bytes
are equal; and the cost of parsing the same entries as JSON lines (what the previous
journal format paid per pass, twice).

    python benchmarks/bench_large.py [--points 20000] [--repeats 2]

Not part of ``make bench`` (20,000 points take about half a minute; 10⁶ about five).
Writes benchmarks/out/large_results.md.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

CASE = """
name: bench-large
parameters:
  blades: 1
  p: {{start: 1.0, stop: 1.5, num: 100}}
  omega_zeta: {{start: 0.3, stop: 1.8, num: 100}}
  mu: {mu}
solver:
  method: cheb
  tol: 1.0e-6
"""


def _case(points: int) -> str:
    n_mu = max(1, round(points / 10_000))
    mu = "0.3" if n_mu == 1 else f"{{start: 0.0, stop: 0.45, num: {n_mu}}}"
    return CASE.format(mu=mu)


def _command_run(case_file: Path, out: Path) -> dict:
    command = [sys.executable, "-m", "rotorstab", "sweep", str(case_file), "--out", str(out)]
    command += ["--workers", "2", "--no-cache", "-q"]
    started = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - started
    peak_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    record = json.loads((out / "run.json").read_text())
    sweep = record["timings"]["total_s"]
    outputs = record["timings"]["outputs_s"]
    return {
        "points": record["n_points"],
        "refined": record["refinement"].get("added", 0),
        "wall_s": wall,
        "sweep_s": sweep,
        "points_s": record["timings"]["points_s"],
        "outputs_s": outputs,
        "outputs_share": outputs / wall,
        "other_s": wall - sweep - outputs,
        "peak_rss_mb": peak_kb / 1024,
        "journal": record["journal"],
        "sizes_mb": {
            name: (out / name).stat().st_size / 1e6 for name in ("points.csv", "exponents.csv")
        },
    }


def _side_by_side(case_file: Path, out: Path, repeats: int) -> dict:
    from rotorstab.output.csvfiles import write_csv
    from rotorstab.output.tables import write_point_tables
    from rotorstab.sweep.case import load_case
    from rotorstab.sweep.point import PARAMETER_COLUMNS, POINT_COLUMNS
    from rotorstab.sweep.refined import exponent_rows, point_rows
    from rotorstab.sweep.runner import exponent_columns, run_sweep

    case = load_case(case_file)
    result = run_sweep(case, out, workers=1)  # everything resumed from the journal
    columns = ([*POINT_COLUMNS, "refined"], exponent_columns(case))
    fast, slow = out / "fast", out / "rows"
    fast.mkdir(exist_ok=True)
    slow.mkdir(exist_ok=True)

    def block_writer() -> None:
        write_point_tables(result, fast, *columns, [], [])

    def row_writer() -> None:
        write_csv(slow / "points.csv", point_rows(result), columns[0])
        write_csv(slow / "exponents.csv", exponent_rows(result, PARAMETER_COLUMNS), columns[1])

    times: dict[str, list[float]] = {"block": [], "rows": []}
    for _ in range(repeats):
        for name, writer in (("block", block_writer), ("rows", row_writer)):
            started = time.perf_counter()
            writer()
            times[name].append(time.perf_counter() - started)
    same = all(
        (fast / name).read_bytes() == (slow / name).read_bytes()
        for name in ("points.csv", "exponents.csv")
    )
    # The same entries as JSON lines (the previous journal format), parsed once.
    lines = out / "entries.jsonl"
    with lines.open("w") as handle:
        for entry in result.store.entries():
            handle.write(json.dumps(entry, separators=(",", ":")) + "\n")
    started = time.perf_counter()
    with lines.open("rb") as handle:
        for line in handle:
            json.loads(line)
    parse = time.perf_counter() - started
    size = lines.stat().st_size
    lines.unlink()
    return {
        "block_s": min(times["block"]),
        "rows_s": min(times["rows"]),
        "ratio": min(times["rows"]) / min(times["block"]),
        "identical": same,
        "json_parse_grid_s": parse,
        "json_bytes_per_point": size / len(result.points),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=20_000)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--keep", type=Path, help="output folder to keep (default: a temp one)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.keep or Path(tmp) / "out"
        case_file = Path(tmp) / "large.yaml"
        case_file.write_text(_case(args.points))
        run = _command_run(case_file, folder)
        side = _side_by_side(case_file, folder, args.repeats)
    journal = run["journal"]
    header = (
        "| wall | sweep | of which points | output files | share of wall | start-up, rest "
        "| peak RSS | journal |\n|---|---|---|---|---|---|---|---|"
    )
    row = (
        f"| {run['wall_s']:.1f} s | {run['sweep_s']:.1f} s | {run['points_s']:.1f} s "
        f"| {run['outputs_s']:.1f} s | {100 * run['outputs_share']:.0f} % "
        f"| {run['other_s']:.1f} s "
        f"| {run['peak_rss_mb']:.0f} MB "
        f"| {journal['bytes'] / 1e6:.0f} MB, {journal['bytes_per_point']:.0f} B/point |"
    )
    text = f"""# Large map: output stage, memory, journal (bench_large.py)

`rotorstab sweep`, single blade, p 100 × ω_ζ 100 × μ, cheb, tol 1e-6, `--workers 2
--no-cache`: {run["points"]:,} grid points + {run["refined"]:,} refined.

{header}
{row}

The two CSV writers on the finished folder, side by side (best of {args.repeats}):
block writer {side["block_s"]:.2f} s, row by row {side["rows_s"]:.2f} s
(**{side["ratio"]:.1f}×**); identical bytes: {side["identical"]}. Parsing the grid's entries as
JSON lines (the previous journal, {side["json_bytes_per_point"]:.0f} B/point) takes
{side["json_parse_grid_s"]:.2f} s a pass; the previous writer made two passes.

Machine: {platform.platform()}, Python {platform.python_version()}, {os.cpu_count()} CPUs,
load average {os.getloadavg()[0]:.1f} at the end.

Raw: `{json.dumps({"run": run, "side_by_side": side})}`
"""
    out_dir = HERE / "out"
    out_dir.mkdir(exist_ok=True)
    (out_dir / "large_results.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
