"""Result files of a sweep: CSV tables, a PNG figure and the run.json provenance record.

:func:`write_outputs` is the one entry point. Every file is written atomically (a
temporary file in the same folder, then :func:`os.replace`), so an interrupted or failed
write leaves the previous version of that file intact. This is the only package that
imports matplotlib.
"""

from __future__ import annotations

import datetime as _dt
from collections.abc import Sequence
from pathlib import Path

from rotorstab.output.csvfiles import boundary_columns, boundary_rows, write_csv
from rotorstab.output.plots import plot_boundary, plot_exponents
from rotorstab.output.provenance import provenance, write_run_json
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
        (exponents against the first swept parameter; no figure when nothing is swept),
        run.json (last, so that its presence says the folder is complete).
    """
    out = Path(result.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = [
        write_csv(out / "points.csv", result.points, POINT_COLUMNS),
        write_csv(out / "exponents.csv", result.exponents, exponent_columns(result.case)),
    ]
    swept = list(result.case.swept())
    if result.plane_axes is not None:
        others = [k for k in result.case.parameters if k not in PLANE]
        constants = {k: v[0] for k, v in result.case.parameters.items() if len(v) == 1}
        rows = boundary_rows(result.boundaries, others, constants)
        written.append(write_csv(out / "boundary.csv", rows, boundary_columns(others)))
        written.append(plot_boundary(result, out / "boundary.png"))
    elif swept:
        written.append(plot_exponents(result, out / "exponents.png"))
    record = provenance(
        result, command=command, files=[*written, out / "run.json"], started=started
    )
    written.append(write_run_json(out / "run.json", record))
    return written
