"""Files and tables of ``rotorstab compare``: compare.csv, compare.png, the stdout table."""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from rotorstab.output.atomic import atomic_write_bytes
from rotorstab.output.csvfiles import write_csv
from rotorstab.sweep.compare import COMPARE_COLUMNS, CompareRow, Reference

__all__ = ["format_table", "write_compare"]


def _label(row: CompareRow) -> str:
    return row.method if row.method.startswith("cheb") else f"{row.method} {row.passes}"


def _columns(rows: Sequence[CompareRow]) -> list[str]:
    seen: list[str] = []
    for row in rows:
        if _label(row) not in seen:
            seen.append(_label(row))
    return seen


def _baseline(columns: Sequence[str]) -> str:
    """The column other times are divided by: cheb, else the first Chebyshev one."""
    for name in ("cheb", "cheb-direct", "cheb-ss"):
        if name in columns:
            return name
    return columns[0]


def format_table(rows: Sequence[CompareRow], references: Sequence[Reference]) -> str:
    """Plain-text tables laid out like seed 000 Tables 1-2, one per digit count.

    Each cell is the best time in milliseconds and, in brackets, the ratio to the
    baseline column (``cheb`` when compared). "n/r": the digits were not reached.
    """
    columns = _columns(rows)
    base = _baseline(columns)
    out = []
    for digits in sorted({r.digits for r in rows}):
        out.append(f"{digits} correct digits in the largest real exponent: time in ms (× {base})")
        head = ["blades", "mu", "FTM", "reference ν", *columns]
        body = []
        for ref in references:
            cells = {
                _label(r): r
                for r in rows
                if r.blades == ref.blades and r.mu == ref.mu and r.digits == digits
            }
            base_row = cells.get(base)
            line = [str(ref.blades), f"{ref.mu:g}", f"{ref.states}", f"{ref.max_real_exponent:.9f}"]
            for col in columns:
                r = cells.get(col)
                if r is None or not math.isfinite(r.seconds):
                    line.append("n/r")
                    continue
                ratio = ""
                if base_row is not None and math.isfinite(base_row.seconds) and base_row.seconds:
                    ratio = f" ({r.seconds / base_row.seconds:.1f})"
                line.append(f"{r.seconds * 1e3:.3f}{ratio}")
            body.append(line)
        widths = [max(len(x) for x in col) for col in zip(head, *body, strict=True)]
        out.append("  ".join(h.rjust(w) for h, w in zip(head, widths, strict=True)))
        out.extend(
            "  ".join(c.rjust(w) for c, w in zip(line, widths, strict=True)) for line in body
        )
        out.append("")
    return "\n".join(out).rstrip() + "\n"


def _plot(rows: Sequence[CompareRow]) -> bytes:
    digits = sorted({r.digits for r in rows})
    mus = sorted({r.mu for r in rows})
    blades = sorted({r.blades for r in rows})
    by_mu = len(mus) > 1
    ncols = len(digits)
    nrows = 2 if by_mu and len(blades) > 1 else 1
    fig = Figure(figsize=(5.2 * ncols, 4.2 * nrows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False)
    for j, d in enumerate(digits):
        if len(blades) > 1 or not by_mu:
            ax = axes[0][j]
            mu0 = mus[-1]
            for col in _columns(rows):
                pts = sorted(
                    (r.blades, r.seconds)
                    for r in rows
                    if _label(r) == col
                    and r.digits == d
                    and r.mu == mu0
                    and math.isfinite(r.seconds)
                )
                if pts:
                    ax.plot(*zip(*pts, strict=True), marker="o", label=col)
            ax.set_yscale("log")
            ax.set_xlabel("number of blades b (FTM dimension 4b)")
            ax.set_ylabel("time per FTM (s)")
            ax.set_title(f"{d} digits, μ = {mu0:g} (cf. seed 000 Fig. 4)")
            ax.set_xticks(blades)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize="small")
        if by_mu:
            ax = axes[nrows - 1][j]
            b0 = blades[0]
            for col in _columns(rows):
                pts = sorted(
                    (r.mu, r.seconds)
                    for r in rows
                    if _label(r) == col
                    and r.digits == d
                    and r.blades == b0
                    and math.isfinite(r.seconds)
                )
                if pts:
                    ax.plot(*zip(*pts, strict=True), marker="o", label=col)
            ax.set_yscale("log")
            ax.set_xlabel("advance ratio μ")
            ax.set_ylabel("time per FTM (s)")
            ax.set_title(f"{d} digits, b = {b0} (cf. seed 000 Figs. 2-3)")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize="small")
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=120)
    return buffer.getvalue()


def write_compare(
    rows: Sequence[CompareRow], references: Sequence[Reference], out_dir: Path
) -> list[Path]:
    """Write compare.csv and compare.png into ``out_dir`` (created if needed)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    csv_path = write_csv(out_dir / "compare.csv", [r.as_dict() for r in rows], COMPARE_COLUMNS)
    png_path = atomic_write_bytes(out_dir / "compare.png", _plot(rows))
    return [csv_path, Path(png_path)]
