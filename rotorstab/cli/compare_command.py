"""``rotorstab compare``: the method comparison of Wu & Sinha (1994).

Parses the lists of methods, blades, advance ratios and digits, runs
:func:`rotorstab.sweep.compare.run_compare` and writes what it found, also the rotors
finished when a Ctrl-C stops it.
"""

from __future__ import annotations

import datetime as _dt
from pathlib import Path
from typing import Annotated, Any

import typer

from rotorstab.cli.edge import _errors_at_the_edge, _say_interrupted
from rotorstab.cli.options import _check_compare_lists, _float_list, _int_list, _split
from rotorstab.cli.typer_app import FLAG, METHOD_NAMES, HelpFlag, app

__all__ = ["COMPARE_OUT", "compare"]

#: Default output folder of `rotorstab compare` (relative to the working directory).
COMPARE_OUT = Path("results/compare")


@app.command(add_help_option=False)
@_errors_at_the_edge
def compare(
    case_file: Annotated[
        Path | None,
        typer.Argument(
            metavar="CASE.yaml",
            help="Case file giving the rotor (default: Wu & Sinha's (1994) rotor). Its fixed"
            " parameters are used; only blades and mu may be lists; solver/output ignored.",
            show_default=False,
        ),
    ] = None,
    methods: Annotated[
        str | None,
        typer.Option(
            help="Comma-separated Floquet methods (default cheb-direct,cheb-ss,rk45,dop853,"
            "lsoda,bdf);"
            f" any of {METHOD_NAMES}.",
            show_default=False,
        ),
    ] = None,
    blades: Annotated[
        str | None,
        typer.Option(help="Blade counts (default: the case's, else 1,3,4,5).", show_default=False),
    ] = None,
    digits: Annotated[
        str | None,
        typer.Option(
            help="Correct significant digits of the largest real exponent (default 4,7).",
            show_default=False,
        ),
    ] = None,
    mu: Annotated[
        str | None,
        typer.Option(help="Advance ratios (default: the case's, else 0.4).", show_default=False),
    ] = None,
    passes: Annotated[
        str,
        typer.Option(help="Integrator pass schemes: single, n, or both."),
    ] = "single,n",
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help=f"Output folder (default {COMPARE_OUT})."),
    ] = None,
    full_period: Annotated[
        bool,
        typer.Option(
            "--full-period",
            metavar=FLAG,
            help="Integrate over the whole revolution (as Wu & Sinha (1994) did), not the"
            " fundamental period of the multi-blade systems (2π/b for odd b, 4π/b for even b).",
        ),
    ] = False,
    quiet: Annotated[
        bool, typer.Option("--quiet", "-q", metavar=FLAG, help="No progress on stderr.")
    ] = False,
    help_: HelpFlag = False,
) -> None:
    """Time the Floquet methods at equal accuracy (Wu & Sinha (1994) Tables 1-2, Figs. 2-4).

    For each blades × mu, a tight reference of the largest real exponent; then for each
    method × pass scheme × digits the cheapest setting that reaches those digits, timed
    (median of interleaved rounds). Writes compare.csv, compare.png and run.json; prints the table.
    """
    from rotorstab.output.compare_report import format_table, write_compare
    from rotorstab.sweep.compare import (
        DEFAULT_BLADES,
        DEFAULT_MUS,
        MAX_DIGITS,
        CompareInterrupted,
        CompareSpec,
        count_rows,
        describe,
        rotor_from_case,
        run_compare,
    )

    started = _dt.datetime.now(_dt.UTC)
    kwargs: dict[str, Any] = {}
    case_blades = case_mus = None
    if case_file is not None:
        kwargs["rotor"], case_blades, case_mus = rotor_from_case(case_file)
    if methods is not None:
        kwargs["methods"] = tuple(_split(methods, "--methods"))
    kwargs["blades"] = (
        _int_list(blades, "--blades") if blades is not None else case_blades or DEFAULT_BLADES
    )
    kwargs["mus"] = _float_list(mu, "--mu") if mu is not None else case_mus or DEFAULT_MUS
    if digits is not None:
        kwargs["digits"] = _int_list(digits, "--digits")
    kwargs["passes"] = tuple(p.lower() for p in _split(passes, "--passes"))
    _check_compare_lists(
        kwargs.get("methods", ()), kwargs["blades"], kwargs["mus"], kwargs.get("digits"),
        kwargs["passes"], MAX_DIGITS,
    )  # fmt: skip
    spec = CompareSpec(**kwargs, full_period=full_period)
    out_dir = Path(out) if out is not None else COMPARE_OUT
    command = ["rotorstab", "compare", *([str(case_file)] if case_file is not None else [])]
    for flag, value in (("--methods", methods), ("--blades", blades), ("--digits", digits),
                        ("--mu", mu), ("--passes", passes), ("--out", out)):  # fmt: skip
        if value is not None:
            command += [flag, str(value)]
    if full_period:
        command.append("--full-period")

    def progress(message: str) -> None:
        if not quiet:
            typer.echo(f"rotorstab compare: {message}", err=True)

    progress(
        f"{count_rows(spec)} rows on {len(spec.blades) * len(spec.mus)} rotors; each found"
        f" setting timed for at least {spec.min_time:g} s: at least"
        f" {count_rows(spec) * spec.min_time:.0f} s (more for many blades and N-pass rows)"
    )
    try:
        rows, references = run_compare(spec, progress=progress)
    except CompareInterrupted as stop:
        # Ctrl-C: the rotors finished are written, then the usual exit 130.
        if stop.rows:
            write_compare(
                stop.rows, stop.references, out_dir, spec=describe(spec), command=command,
                started=started,
            )  # fmt: skip
            _say_interrupted(
                f"rotorstab compare: interrupted; {len(stop.rows)} rows of "
                f"{len(stop.references)} rotors written to {out_dir}/"
            )
        raise KeyboardInterrupt from None
    files = write_compare(
        rows, references, out_dir, spec=describe(spec), command=command, started=started
    )
    typer.echo(format_table(rows, references), nl=False)
    missed = sum(not r.reached for r in rows)
    if missed:
        typer.echo(f"rotorstab: note: {missed} rows did not reach their digits (n/r)", err=True)
    if not quiet:
        names = ", ".join(f.name for f in files)
        seconds = (_dt.datetime.now(_dt.UTC) - started).total_seconds()
        typer.echo(f"rotorstab compare: {len(rows)} rows in {seconds:.1f} s; wrote "
                   f"{out_dir}/: {names}", err=True)  # fmt: skip
