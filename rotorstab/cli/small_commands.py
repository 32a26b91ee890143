"""``rotorstab diff``, ``frequencies`` and ``onset``: the commands that run one computation.

``diff`` compares two sweep result folders (:mod:`rotorstab.sweep.diff`),
``frequencies`` gives a blade's natural frequencies (:mod:`rotorstab.blade`),
``onset`` finds where max ν crosses 0 along one parameter (:mod:`rotorstab.sweep.onset`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from rotorstab.cli.edge import _errors_at_the_edge
from rotorstab.cli.options import _range_option
from rotorstab.cli.typer_app import HelpFlag, app
from rotorstab.errors import ConfigError

__all__ = ["diff", "frequencies", "onset"]

# ----------------------------------------------------------------------------- diff
# `rotorstab diff`: exit 0 equal, 1 different, 2 not comparable (rotorstab.sweep.diff).


@app.command(add_help_option=False)
@_errors_at_the_edge
def diff(
    old: Annotated[Path, typer.Argument(metavar="OLD", help="Result folder, e.g. a baseline.")],
    new: Annotated[Path, typer.Argument(metavar="NEW", help="Result folder to compare.")],
    tol: Annotated[
        float,
        typer.Option(
            "--tol",
            help="T: largest |Δ max_real_exponent| (1/rev) and boundary-point move in the"
            " p-omega_zeta plane (per rev) counted as equal.",
        ),
    ] = 1e-6,
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="Where diff.csv goes (default: NEW/diff.csv)."),
    ] = None,
    help_: HelpFlag = False,
) -> None:
    """Compare two sweep result folders point by point; exit 0 equal, 1 different, 2 not comparable.

    Points are matched by their parameter values. Prints a summary table and writes
    diff.csv (one row per difference). Different grids are said so (exit 2) and their
    common points are still compared.
    """
    from rotorstab.output.reports import format_diff, write_diff_csv
    from rotorstab.sweep.diff import diff_folders

    if not (math.isfinite(tol) and tol >= 0):
        raise ConfigError(f"--tol {tol!r} is not allowed; allowed: a number >= 0, e.g. 1e-6")
    result = diff_folders(old, new, tol)
    path = write_diff_csv(result, out if out is not None else new / "diff.csv")
    typer.echo(format_diff(result), nl=False)
    typer.echo(f"rotorstab diff: wrote {path}", err=True)
    if result.exit_code:
        raise typer.Exit(result.exit_code)


# ----------------------------------------------------------------------------- frequencies


@app.command(add_help_option=False)
@_errors_at_the_edge
def frequencies(
    blade_file: Annotated[
        Path, typer.Argument(metavar="BLADE.yaml", help="Blade file (YAML): see docs/blade.md.")
    ],
    rpm: Annotated[
        str | None,
        typer.Option(
            "--rpm",
            help="Speeds of the fan plot (rev/min): SPEED, START,STOP (41 speeds) or"
            " START,STOP,NUM. Default: 0 to 1.25 × the nominal speed.",
            show_default=False,
        ),
    ] = None,
    out: Annotated[
        str | None,
        typer.Option(
            "--out", "-o", help="Output folder (default: results/NAME).", show_default=False
        ),
    ] = None,
    modes: Annotated[int, typer.Option("--modes", help="Number of modes (1…50).")] = 10,
    elements: Annotated[
        int | None,
        typer.Option("--elements", help="Elements over the span (default 64).", show_default=False),
    ] = None,
    stability_map: Annotated[
        Path | None,
        typer.Option(
            "--map",
            help="A sweep's boundary.csv (or its folder): its stability"
            " boundaries under the blade's path in path.png.",
            show_default=False,
        ),
    ] = None,
    _help: HelpFlag = False,
) -> None:
    """Natural frequencies of a rotating blade, its fan plot and rigid-blade p, ω_ζ.

    Finite element after Magari, Shultz & Murthy 1988. Prints the table at the nominal
    speed with the equivalent rigid blade's p and ω_ζ; writes `frequencies.csv`, the
    fan plot `fan.png`, the rigid blade's path `rigid.csv` and `path.png` (over a map's
    boundaries with `--map`) over the speeds of `--rpm`.
    """
    from rotorstab.blade import DEFAULT_ELEMENTS, build_model, fan, natural_modes
    from rotorstab.output.fanplot import (
        format_modes,
        plot_fan,
        plot_path,
        read_boundary,
        write_frequencies,
        write_rigid,
    )
    from rotorstab.output.progress import progress_reporter
    from rotorstab.sweep.blade_file import load_blade, rpm_values
    from rotorstab.sweep.case import sanitize_name

    if not 1 <= modes <= 50:
        raise ConfigError(f"--modes: {modes}; allowed: an integer 1…50")
    if elements is not None and not 1 <= elements <= 2000:
        raise ConfigError(f"--elements: {elements}; allowed: an integer 1…2000")
    blade = load_blade(blade_file)
    speeds = rpm_values(rpm, blade.rpm)
    if stability_map is not None and stability_map.is_dir():
        stability_map = stability_map / "boundary.csv"
    boundary = read_boundary(stability_map) if stability_map is not None else None
    model = build_model(blade, elements or DEFAULT_ELEMENTS)
    nominal = natural_modes(model, blade.rpm, modes)
    # A bar on a terminal only: a fine model takes a second a speed (2,000 elements),
    # the default milliseconds; logs and pipes get the summary line alone.
    with progress_reporter(description="fan plot", unit="speeds", lines=False) as progress:
        data = fan(model, speeds, modes, progress)
    out_dir = Path(out) if out else Path("results") / sanitize_name(blade.name)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = [
        write_frequencies(out_dir / "frequencies.csv", data),
        plot_fan(out_dir / "fan.png", data, blade),
        write_rigid(out_dir / "rigid.csv", data, blade),
        plot_path(out_dir / "path.png", data, blade, boundary),
    ]
    # The table after the files: a stdout that refuses it (a full device) loses the
    # table, not the results.
    typer.echo(format_modes(nominal, blade), nl=False)
    typer.echo(f"rotorstab frequencies: {len(speeds)} speeds; wrote {out_dir}/: "
               + ", ".join(f.name for f in files), err=True)  # fmt: skip


# ----------------------------------------------------------------------------- onset
# `rotorstab onset`: where max ν crosses 0 as one parameter varies (rotorstab.sweep.onset).


@app.command(add_help_option=False)
@_errors_at_the_edge
def onset(
    case_file: Annotated[
        Path, typer.Argument(metavar="CASE.yaml", help="Case file (YAML): the rotor and solver.")
    ],
    vary: Annotated[
        str, typer.Option("--vary", help="The continuous parameter to vary (e.g. mu, ct_sigma).")
    ],
    value_range: Annotated[
        str | None,
        typer.Option(
            "--range",
            metavar="LO,HI",
            help="Range of the parameter (default: its values in the case file).",
            show_default=False,
        ),
    ] = None,
    num: Annotated[
        int | None,
        typer.Option(
            help="Points of the coarse scan over --range, 3 to 100000 (default 41).",
            show_default=False,
        ),
    ] = None,
    out: Annotated[
        str | None,
        typer.Option("--out", "-o", help="Output folder (default: the case's sweep folder)."),
    ] = None,
    help_: HelpFlag = False,
) -> None:
    """Find every crossing of max ν = 0 as --vary changes, for every other combination.

    Each crossing is bracketed on a coarse scan and refined by Brent's method on the
    model to 1e-9 of the range; writes onset.csv and onset.png and prints the table.
    """
    from rotorstab.output.csvfiles import format_value
    from rotorstab.output.onsetplot import write_onsets
    from rotorstab.sweep.case import default_output_dir, load_case
    from rotorstab.sweep.onset import find_onsets, onset_columns, onset_rows

    bounds = _range_option(value_range)
    case = load_case(case_file)
    out_dir = Path(out) if out is not None else Path(default_output_dir(case))
    result = find_onsets(case, vary, bounds, num=num)
    files = write_onsets(result, out_dir)
    columns = onset_columns(result.others, result.key)
    rows = [[format_value(row[c]) for c in columns] for row in onset_rows(result)]
    widths = [max([len(c), *(len(r[i]) for r in rows)]) for i, c in enumerate(columns)]
    for line in [columns, *rows]:
        typer.echo("  ".join(v.ljust(w) for v, w in zip(line, widths, strict=True)).rstrip())
    combos = len(result.scans)
    quiet = sum(
        1 for fixed, _, _ in result.scans if not any(o.fixed == fixed for o in result.onsets)
    )
    typer.echo(
        f"rotorstab onset: {len(result.onsets)} crossings of max nu = 0 in {vary} over "
        f"[{result.low:g}, {result.high:g}] ({combos} combinations, {quiet} without one"
        f"{f', {result.skipped} brackets not refined' if result.skipped else ''}); "
        f"wrote {out_dir}/: {', '.join(f.name for f in files)}",
        err=True,
    )
