"""Files and tables of ``rotorstab compare``: compare.csv, compare.png, run.json, the table.

- compare.csv: one row per method × pass scheme × blades × μ × digits, columns
  :data:`rotorstab.sweep.compare.COMPARE_COLUMNS` (``seconds`` the median of the
  interleaved rounds, ``seconds_min``/``seconds_max`` the fastest and slowest); a row
  whose digits were not reached has ``setting = not reached`` and empty value, error
  and seconds.
- compare.png: time per transition matrix (log scale) against the blade count, one line
  per method, one panel per digit count (Wu & Sinha (1994) Fig. 4); when several μ are compared,
  also time against μ for each blade count (Wu & Sinha (1994) Figs. 2-3).
- run.json: what was compared, the references, versions, machine and command.
- :func:`format_table`: the stdout table, laid out like Wu & Sinha (1994) Tables 1-2.
"""

from __future__ import annotations

import datetime as _dt
import io
import json
import math
import os
import platform
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

import rotorstab
from rotorstab.output.atomic import atomic_write_bytes, atomic_write_text
from rotorstab.output.csvfiles import write_csv
from rotorstab.output.provenance import git_commit, library_versions
from rotorstab.sweep.compare import (
    COMPARE_COLUMNS,
    CompareRow,
    Reference,
    is_chebyshev,
    is_single_pass,
    row_order,
)

__all__ = [
    "baseline",
    "compare_record",
    "format_table",
    "noise_line",
    "speedups",
    "write_compare",
]


def _label(row: CompareRow) -> str:
    return row.method if is_single_pass(row.method) else f"{row.method} {row.passes}"


def baseline(columns: Sequence[str]) -> str:
    """The column other times are divided by: ``cheb``, else the first Chebyshev one."""
    if "cheb" in columns:
        return "cheb"
    for name in columns:
        if is_chebyshev(name):
            return name
    return columns[0]


def format_table(rows: Sequence[CompareRow], references: Sequence[Reference]) -> str:
    """Plain-text tables laid out like Wu & Sinha (1994) Tables 1-2, one per digit count.

    One line per rotor (blades, μ), one column per method and pass scheme; each cell
    is the median time in milliseconds and, in brackets, the ratio to the baseline
    column (:func:`baseline`). "n/r": the digits were not reached. Under each table,
    per rotor, the fastest Chebyshev method against the fastest integrator and against
    rk45 (:func:`speedups`), and a line saying how noisy the timings were.
    """
    columns = row_order(rows)
    base = baseline(columns)
    several_mu = len({ref.mu for ref in references}) > 1
    out = []
    for digits in sorted({r.digits for r in rows}):
        out.append(
            f"{digits} correct digits in the largest real exponent: median time in ms"
            f" (ratio to {base})"
        )
        head = ["blades", *(["mu"] if several_mu else []), "FTM", "reference nu", *columns]
        body = []
        for ref in references:
            cells = {
                _label(r): r
                for r in rows
                if r.blades == ref.blades and r.mu == ref.mu and r.digits == digits
            }
            base_row = cells.get(base)
            line = [str(ref.blades), *([f"{ref.mu:g}"] if several_mu else [])]
            line += [f"{ref.states}", f"{ref.max_real_exponent:.9f}"]
            for col in columns:
                r = cells.get(col)
                if r is None or not r.reached:
                    line.append("n/r")
                    continue
                ratio = ""
                if base_row is not None and base_row.reached and base_row.seconds > 0:
                    ratio = f" ({r.seconds / base_row.seconds:.1f})"
                if r.setting == "approximate":  # no digits to reach: its error instead
                    ratio += f" err {r.error:.1e}"
                line.append(f"{r.seconds * 1e3:.3f}{ratio}")
            body.append(line)
        widths = [max(len(x) for x in col) for col in zip(head, *body, strict=True)]
        out.append("  ".join(h.rjust(w) for h, w in zip(head, widths, strict=True)))
        out.extend(
            "  ".join(c.rjust(w) for c, w in zip(line, widths, strict=True)) for line in body
        )
        same = [r for r in rows if r.digits == digits]
        out.extend(speedups(same, references))
        out.append(noise_line(same))
        out.append("")
    return "\n".join(out).rstrip() + "\n"


def speedups(rows: Sequence[CompareRow], references: Sequence[Reference]) -> list[str]:
    """Per rotor: the fastest Chebyshev time against the fastest integrator and rk45.

    The integrators are the methods present that have pass schemes (the solve_ivp
    ones, whatever the registry holds: the list is read from the rows), each pass
    scheme a candidate; hill and the averaged approximation are neither.
    """
    lines = []
    for ref in references:
        mine = [r for r in rows if r.blades == ref.blades and r.mu == ref.mu and r.reached]
        cheb = min((r for r in mine if is_chebyshev(r.method)), key=_seconds, default=None)
        others = [r for r in mine if not is_single_pass(r.method)]
        fastest = min(others, key=_seconds, default=None)
        if cheb is None or fastest is None or cheb.seconds <= 0:
            continue
        text = (
            f"  b={ref.blades} mu={ref.mu:g}: {_label(cheb)} is "
            f"{fastest.seconds / cheb.seconds:.1f}x faster than the fastest integrator "
            f"({_label(fastest)})"
        )
        rk45 = min((r for r in others if r.method == "rk45"), key=_seconds, default=None)
        if rk45 is not None:
            text += f", {rk45.seconds / cheb.seconds:.1f}x than {_label(rk45)}"
        lines.append(text)
    return lines


def _seconds(row: CompareRow) -> float:
    return row.seconds


def noise_line(rows: Sequence[CompareRow]) -> str:
    """How noisy the machine was: the spread of the interleaved rounds."""
    spreads = sorted(
        (r.seconds_max - r.seconds_min) / r.seconds
        for r in rows
        if r.reached and r.seconds > 0 and math.isfinite(r.seconds_min)
    )
    if not spreads:
        return "  timing: no row was timed"
    median = spreads[len(spreads) // 2]
    return (
        f"  timing: median of interleaved rounds; round-to-round spread (slowest - fastest)"
        f" / median {100 * median:.0f}% typical, {100 * spreads[-1]:.0f}% worst"
        " (the machine's noise: ratios within it are not significant)"
    )


_STYLE = {"cheb": "-", "single": "--", "n": ":"}


def _draw(ax: Any, rows: Sequence[CompareRow], columns: Sequence[str], x: str) -> None:
    for k, col in enumerate(columns):
        pts = sorted((getattr(r, x), r.seconds) for r in rows if _label(r) == col and r.reached)
        if not pts:
            continue
        style = _STYLE["cheb"] if is_single_pass(col) else _STYLE[col.rsplit(" ", 1)[-1]]
        ax.plot(*zip(*pts, strict=True), marker="o", linestyle=style, color=f"C{k % 10}", label=col)
    ax.set_yscale("log")
    ax.set_ylabel("time per FTM (s)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")


def _plot(rows: Sequence[CompareRow]) -> bytes:
    digits = sorted({r.digits for r in rows})
    mus = sorted({r.mu for r in rows})
    blades = sorted({r.blades for r in rows})
    columns = row_order(rows)
    by_mu = len(mus) > 1
    by_blades = len(blades) > 1 or not by_mu
    nrows = (1 if by_blades else 0) + (len(blades) if by_mu else 0)
    ncols = len(digits)
    fig = Figure(figsize=(5.4 * ncols, 4.2 * nrows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False)
    for j, d in enumerate(digits):
        i = 0
        if by_blades:
            # Fig. 4 of Wu & Sinha (1994) is at μ = 0.4: use it when compared, else the largest μ.
            mu0 = 0.4 if 0.4 in mus else mus[-1]
            ax = axes[i][j]
            _draw(ax, [r for r in rows if r.digits == d and r.mu == mu0], columns, "blades")
            ax.set_xlabel("number of blades b (FTM dimension 4b)")
            ax.set_xticks(blades)
            ax.set_title(f"{d} digits, μ = {mu0:g} (cf. Wu & Sinha (1994) Fig. 4)")
            i += 1
        if by_mu:
            for b in blades:
                ax = axes[i][j]
                _draw(ax, [r for r in rows if r.digits == d and r.blades == b], columns, "mu")
                ax.set_xlabel("advance ratio μ")
                ax.set_title(f"{d} digits, b = {b} (cf. Wu & Sinha (1994) Figs. 2-3)")
                i += 1
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=120)
    return buffer.getvalue()


def _plain(value: Any) -> Any:
    """JSON-able copy: tuples to lists, NaN/inf to None, numpy scalars to Python."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, str | bytes):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Path):
        return str(value)
    return value


def compare_record(
    rows: Sequence[CompareRow],
    references: Sequence[Reference],
    *,
    spec: Mapping[str, Any] | None = None,
    command: Sequence[str] = (),
    started: _dt.datetime | None = None,
    files: Sequence[str | os.PathLike[str]] = (),
) -> dict[str, Any]:
    """The run.json record of a comparison (JSON-able)."""
    finished = _dt.datetime.now(_dt.UTC)
    started = started or finished
    record = {
        "kind": "compare",
        "rotorstab_version": rotorstab.__version__,
        "git_commit": git_commit(),
        "command": list(command),
        "spec": dict(spec or {}),
        "references": [
            {
                "blades": ref.blades,
                "mu": ref.mu,
                "states": ref.states,
                "max_real_exponent": ref.max_real_exponent,
                "cheb_direct_vs_dop853": ref.check,
            }
            for ref in references
        ],
        "rows": len(rows),
        "not_reached": sum(not r.reached for r in rows),
        "started": started.astimezone().isoformat(timespec="seconds"),
        "finished": finished.astimezone().isoformat(timespec="seconds"),
        "seconds": (finished - started).total_seconds(),
        "files": [Path(f).name for f in files],
        "versions": library_versions(),
        "platform": {
            "system": platform.platform(),
            "machine": platform.machine(),
            "processor": platform.processor(),
            "python_implementation": platform.python_implementation(),
            "executable": sys.executable,
            "cpu_count": os.cpu_count(),
        },
    }
    return _plain(record)


def write_compare(
    rows: Sequence[CompareRow],
    references: Sequence[Reference],
    out_dir: Path,
    *,
    spec: Mapping[str, Any] | None = None,
    command: Sequence[str] = (),
    started: _dt.datetime | None = None,
) -> list[Path]:
    """Write compare.csv, compare.png and run.json (last) into ``out_dir``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    csv_path = write_csv(out_dir / "compare.csv", [r.as_dict() for r in rows], COMPARE_COLUMNS)
    png_path = Path(atomic_write_bytes(out_dir / "compare.png", _plot(rows)))
    run_path = out_dir / "run.json"
    record = compare_record(
        rows, references, spec=spec, command=command, started=started,
        files=[csv_path, png_path, run_path],
    )  # fmt: skip
    text = json.dumps(record, indent=2, allow_nan=False, ensure_ascii=False) + "\n"
    return [csv_path, png_path, Path(atomic_write_text(run_path, text))]
