"""Result files of a sweep: CSV tables, a PNG figure and the run.json provenance record.

:func:`write_outputs` is the one entry point. Every file is written atomically (a
temporary file in the same folder, then :func:`os.replace`), so an interrupted or failed
write leaves the previous version of that file intact. This is the only package that
imports matplotlib.
"""

from __future__ import annotations

import datetime as _dt
import time
from collections.abc import Sequence
from pathlib import Path

from rotorstab.output.bladepath import plot_blade_path
from rotorstab.output.csvfiles import boundary_columns, boundary_rows, write_csv
from rotorstab.output.modeplots import plot_modes
from rotorstab.output.plots import plot_boundary
from rotorstab.output.provenance import provenance, write_run_json
from rotorstab.output.reports import write_reports
from rotorstab.output.tables import write_point_tables
from rotorstab.sweep.blade_case import point_columns
from rotorstab.sweep.point import PARAMETER_COLUMNS
from rotorstab.sweep.refined import exponent_rows, point_rows
from rotorstab.sweep.runner import POINT_COLUMNS, SweepResult, exponent_columns

__all__ = ["write_outputs"]

#: The stability plane; boundary.csv and boundary.png exist when both are swept.
PLANE = ("p", "omega_zeta")


def write_outputs(
    result: SweepResult,
    *,
    command: Sequence[str],
    started: _dt.datetime | None = None,
) -> list[Path]:
    """Write the result files of a sweep into ``result.out_dir``.

    Parameters
    ----------
    result : SweepResult
        The finished sweep (see :mod:`rotorstab.sweep.runner`).
    command : sequence of str
        The command line, recorded in run.json.
    started : datetime, optional
        Wall-clock start of the run, for run.json (default: now less the sweep's
        total time).

    Returns
    -------
    list of Path
        The files written, in this order: points.csv, exponents.csv, boundary.csv (only
        when p and ω_ζ are both swept), boundary.png (p–ω_ζ plane) or exponents.png
        (the tracked modes against the fastest continuous swept parameter,
        :mod:`rotorstab.output.modeplots`; no figure when nothing is swept),
        junit.xml and summary.md (only when the case has an ``expect:`` section),
        run.json (last, so that its presence says the folder is complete).
    """
    began = time.perf_counter()
    out = Path(result.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    # points.csv: the grid rows, then the points refinement added (``refined``);
    # exponents.csv: theirs. One pass over the journal (rotorstab.output.tables).
    written = write_point_tables(
        result,
        out,
        point_columns(result.case, [*POINT_COLUMNS, "refined"]),  # + rpm: blade cases
        exponent_columns(result.case),
        point_rows(result),
        exponent_rows(result, PARAMETER_COLUMNS),
    )
    swept = list(result.case.swept())
    if result.plane_axes is not None:
        plane = tuple(result.plane_axes)
        # Every parameter but the plane's, swept or fixed: a row is a whole operating point.
        others = [k for k in PARAMETER_COLUMNS if k in result.case.parameters and k not in plane]
        constants = {k: v[0] for k, v in result.case.parameters.items() if len(v) == 1}
        rows = boundary_rows(result.boundaries, others, plane, constants)
        written.append(write_csv(out / "boundary.csv", rows, boundary_columns(others, plane)))
        written.append(plot_boundary(result, out / "boundary.png"))
    elif swept:
        written.append(plot_modes(result, out / "exponents.png"))
    if result.case.blade is not None and swept:  # the blade's path in the p–ω_ζ plane
        written.append(plot_blade_path(result, out / "path.png"))
    written += write_reports(result, out, written)  # junit.xml, summary.md: with expect:
    record = provenance(
        result, command=command, files=[*written, out / "run.json"], started=started
    )
    record["timings"]["outputs_s"] = time.perf_counter() - began  # the files before run.json
    written.append(write_run_json(out / "run.json", record))
    return written
