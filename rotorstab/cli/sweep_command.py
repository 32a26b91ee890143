"""``rotorstab sweep``: run a case file's sweep, report it, and check its expectations.

Also what the command says when it stops: how many points the journal keeps on a
Ctrl-C or a file-system error, the summary line, the confirmation of a large sweep,
and the exit 1 of a failed ``expect:`` (:mod:`rotorstab.sweep.expect`).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from rotorstab.cli.edge import (
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_OS_ERROR,
    _errors_at_the_edge,
    _fail,
    _one_line,
    _os_message,
    _say_interrupted,
    _silence,
)
from rotorstab.cli.options import _check_backend, _check_options
from rotorstab.cli.typer_app import FLAG, METHOD_NAMES, HelpFlag, app
from rotorstab.errors import ConfigError, raise_if_interrupted

__all__ = ["sweep"]


def _command_line(
    case_file: Path,
    *,
    out: str | Path | None,
    workers: int,
    method: str | None,
    tol: float | None,
    full_mbc: bool | None,
    quiet: bool,
    yes: bool = False,
    backend: str = "loky",
    scheduler: str | None = None,
) -> list[str]:
    """The command that reproduces this run, for run.json (pytest's argv is not it)."""
    argv = ["rotorstab", "sweep", str(case_file), "--workers", str(workers)]
    if out is not None:
        argv += ["--out", str(out)]
    if method is not None:
        argv += ["--method", method]
    if tol is not None:
        argv += ["--tol", repr(tol)]
    if full_mbc is not None:
        argv.append("--full-mbc" if full_mbc else "--single-blade")
    if quiet:
        argv.append("--quiet")
    if yes:
        argv.append("--yes")
    if backend != "loky":
        argv += ["--backend", backend]
    if scheduler is not None:
        argv += ["--scheduler", scheduler]
    return argv


def _summary(result: Any, files: list[Path], seconds: float) -> str:
    counts = result.counts
    parts = [f"{counts.get('ok', 0)} ok", f"{counts.get('unstable', 0)} unstable"]
    parts.append(f"{counts.get('failed', 0)} failed")
    if counts.get("suspect", 0):
        parts.append(f"{counts['suspect']} suspect")
    resumed = f" ({result.resumed} resumed)" if result.resumed else ""
    added = (getattr(result, "refinement", None) or {}).get("added", 0)
    resumed += f" + {added} refined" if added else ""
    cached = getattr(result, "cached", 0)
    resumed += f", {cached} of them from the point cache" if cached else ""
    names = ", ".join(f.name for f in files)
    n = len(result.points)
    # Wall time of the command, and the sweep's own time (run.json's total_s), labelled.
    sweep_s = float(getattr(result, "timings", {}).get("total_s", 0.0) or 0.0)
    text = (
        f"rotorstab: {n} {'point' if n == 1 else 'points'}{resumed}: {', '.join(parts)}"
        f" in {seconds:.1f} s (sweep {sweep_s:.1f} s = run.json total_s);"
        f" wrote {result.out_dir}/: {names}"
    )
    if n == 1:
        row = result.points[0]
        nu = row.get("max_real_exponent")
        value = "none" if nu is None else repr(float(nu))
        reason = f" ({row['reason']})" if row.get("reason") else ""
        text += f"\nrotorstab: max real exponent ν/Ω = {value}, status {row['status']}{reason}"
    return text


def _interactive() -> bool:
    """Whether a person can answer a prompt (stdin is a terminal)."""
    isatty = getattr(sys.stdin, "isatty", None)
    return bool(callable(isatty) and isatty())


def _confirm_size(case: Any, workers: int, *, yes: bool, quiet: bool) -> None:
    """Before a sweep of more than 10^6 points: its size and time, and a confirmation.

    Only the point count is used (no grid is built); the time comes from computing a
    few of the points. Without ``--yes``: a prompt on a terminal, else a refusal.
    """
    from rotorstab.sweep.estimate import LARGE_GRID, estimate_seconds, format_duration

    points = case.num_points()
    if points <= LARGE_GRID or (yes and quiet):
        return
    seconds = estimate_seconds(case, workers)
    size = (
        f"the sweep has {points:,} points (more than {LARGE_GRID:,}), estimated"
        f" {format_duration(seconds)} with {workers} worker{'s' if workers > 1 else ''}"
    )
    if yes:
        typer.echo(f"rotorstab: note: {size}", err=True)
    elif not _interactive():
        raise ConfigError(f"{size}; rerun with --yes to start it, or sweep fewer points")
    else:
        try:
            started = typer.confirm(f"rotorstab: {size}. Start it?", default=False, err=True)
        except typer.Abort:  # end of input or Ctrl-C at the prompt
            started = False
        if not started:
            raise ConfigError("not started (not confirmed); --yes starts it without asking")


@app.command(add_help_option=False)
@_errors_at_the_edge
def sweep(
    case_file: Annotated[
        Path,
        typer.Argument(metavar="CASE.yaml", help="Case file (YAML) describing the sweep."),
    ],
    out: Annotated[
        str | None,
        typer.Option(
            "--out",
            "-o",
            metavar="<path>",  # a str (an empty one is refused by name), shown as compare's
            help="Output folder (default: output.dir of the case, else results/NAME"
            " for the case's name).",
        ),
    ] = None,
    workers: Annotated[
        int, typer.Option("--workers", "-j", help="Worker processes, 1 to 4 per core.")
    ] = 2,
    method: Annotated[
        str | None,
        typer.Option(
            help=f"Floquet method, overriding the case file: one of {METHOD_NAMES}. "
            "The case's solver.options must all be options of this method (else exit 2)."
        ),
    ] = None,
    tol: Annotated[
        float | None,
        typer.Option(help="Target accuracy of the exponents' real parts, in (0, 1)."),
    ] = None,
    full_mbc: Annotated[
        bool | None,
        typer.Option(
            "--full-mbc/--single-blade",
            metavar=FLAG,
            help="Compute the full nonrotating multi-blade system for b >= 2, or the single"
            " blade (same multipliers); default: the case file's solver.full_mbc."
            " Not read for inflow: pitt-peters (always the coupled system).",
            show_default=False,
        ),
    ] = None,
    quiet: Annotated[
        bool, typer.Option("--quiet", "-q", metavar=FLAG, help="No progress display.")
    ] = False,
    yes: Annotated[
        bool,
        typer.Option(
            "--yes",
            "-y",
            metavar=FLAG,
            help="Start a sweep of more than 10^6 points without asking.",
        ),
    ] = False,
    backend: Annotated[
        str,
        typer.Option(
            help="Worker pool: loky (local processes) or dask (a dask.distributed cluster;"
            " needs rotorstab[dask])."
        ),
    ] = "loky",
    scheduler: Annotated[
        str | None,
        typer.Option(
            help="With --backend dask: the scheduler address, e.g. tcp://HOST:8786"
            " (default: start a local cluster of --workers processes).",
            show_default=False,
        ),
    ] = None,
    no_cache: Annotated[
        bool,
        typer.Option(
            "--no-cache",
            metavar=FLAG,
            help="Compute every point: neither read nor write the point cache"
            " (points-cache.sqlite in the output folder, or in the folder named by"
            " the ROTORSTAB_CACHE_DIR variable).",
        ),
    ] = False,
    help_: HelpFlag = False,
) -> None:
    """Run a parameter sweep and write points.csv, exponents.csv, boundary.csv, a PNG, run.json.

    An interrupted sweep resumes from its journal when the same command is run again.
    A case with an expect: section also gets junit.xml and summary.md, and exits 1
    when an expectation fails (one line each on stderr; docs/ci.md).

    Case-file keys under `parameters:` (scalar, list or range; default in brackets):
    blades [1], p [1.2 per rev], omega_zeta [1.2 per rev], mu [0.4], gamma [5],
    ct_sigma [0.2], sigma [0.05], cd0 [0.01], hinge [flap-lag | lag-flap],
    zeta_beta, zeta_zeta [0]. Model options: precone [0 rad, |β_pc| ≤ 0.3, up
    positive]; kp_beta [0, |K_Pβ| ≤ 3, tan δ₃: > 0 pitches nose down as the blade
    flaps up]; kp_zeta [0, |K_Pζ| ≤ 3: > 0 nose down as the blade leads];
    elastic_coupling [0, 0 ≤ R ≤ 1, R > 0 needs p > 1]; inertia [second-degree |
    exact]; trim [moment | moment-periodic | fixed]; theta0, theta1c, theta1s
    [rad, |θ| ≤ 0.6, only with trim: fixed, which needs theta0 and takes no
    ct_sigma]; inflow [uniform | pitt-peters: three dynamic inflow states coupling
    the blades, 4b + 3 states for every b]. See README.md, docs/model-options.md and
    docs/dynamic-inflow.md.
    """
    # Imported here so that `rotorstab --help` and `--version` stay fast.
    from rotorstab.output import open_easel, write_outputs
    from rotorstab.output.progress import progress_reporter
    from rotorstab.sweep import runner
    from rotorstab.sweep.boundary import plane_axes
    from rotorstab.sweep.case import default_output_dir, load_case
    from rotorstab.sweep.folder import RunLock, prepare_output_dir
    from rotorstab.sweep.journal import JOURNAL_NAME

    _check_options(workers, method, tol)
    if out is not None and not out.strip():
        raise ConfigError("--out is empty; allowed: a folder path (default results/NAME)")
    _check_backend(backend, scheduler)
    case = load_case(case_file).with_overrides(method=method, tol=tol, full_mbc=full_mbc)
    out_dir = Path(out) if out is not None else Path(default_output_dir(case))
    _confirm_size(case, workers, yes=yes, quiet=quiet)
    out_dir = prepare_output_dir(out_dir)  # an unusable folder fails here, before any work
    command = _command_line(
        case_file, out=out, workers=workers, method=method, tol=tol, full_mbc=full_mbc,
        quiet=quiet, yes=yes, backend=backend, scheduler=scheduler,
    )  # fmt: skip
    started = _dt.datetime.now(_dt.UTC)
    seen = {"done": 0, "total": 0}
    easel = None
    try:
        when_done = "refining the stability boundaries" if plane_axes(case) else None
        reporter = progress_reporter(quiet=quiet, description=case.name, when_done=when_done)
        # The folder stays locked until its output files are written: a second run of
        # the same command must not start on it in between.
        with RunLock(out_dir) as lock:
            with reporter as report:

                def progress(done: int, total: int) -> None:
                    seen["done"], seen["total"] = done, total
                    report(done, total)

                # Looked up at call time (not imported by name) so that tests can patch it.
                pool = {} if backend == "loky" else {"backend": backend, "scheduler": scheduler}
                # With a second worker, the figure modules are imported in a child forked
                # now, on the time the sweep leaves a core idle (rotorstab.output.easel).
                easel = open_easel(case, workers, backend)
                result = runner.run_sweep(
                    case, out_dir, workers=workers, progress=progress, lock=lock,
                    cache=not no_cache, **pool,
                )  # fmt: skip
                raise_if_interrupted()  # one dropped after the last batch
            files = write_outputs(
                result, command=command, started=started, beside=workers > 1, easel=easel
            )
    except KeyboardInterrupt:
        from rotorstab.sweep.forkpool import discard_pool

        discard_pool()  # now, not at the interpreter's exit (whose join races its wake-up)
        journal = out_dir / JOURNAL_NAME
        if journal.is_file():
            # Past the grid, the refinement journals its points too (counted nowhere here).
            done = seen["done"]
            points = (
                f"all {done} grid points and the refined points computed so far"
                if done and done == seen["total"]
                else f"{done} points"
            )
            saved = f"{points} saved in {journal}; rerun the same command to resume"
        else:  # the folder went away under the run
            saved = f"no point is saved ({journal} does not exist)"
        _say_interrupted(f"rotorstab: interrupted; {saved}")
        raise typer.Exit(EXIT_INTERRUPTED) from None
    except OSError as error:  # e.g. the disk filled up: what was journaled stays
        journal = out_dir / JOURNAL_NAME
        if journal.is_file():
            saved = f"{seen['done']} points are" if seen["done"] else "finished points are"
            resume = f"{saved} saved in {journal}; rerun the same command to resume"
        else:  # the folder went away under the run (or never held a journal)
            resume = f"no point is saved ({journal} does not exist)"
        _fail(_os_message(error, resume), EXIT_OS_ERROR)
    finally:
        if easel is not None:  # (write_outputs closed it, unless it did not get that far)
            easel.close()

    seconds = (_dt.datetime.now(_dt.UTC) - started).total_seconds()
    try:
        typer.echo(_summary(result, files, seconds))
    except BrokenPipeError:
        # The reader left (`| head`); the files are written, so the run succeeded.
        # Python's own flush at exit would fail again: point both streams at /dev/null.
        _silence(sys.stdout, sys.stderr)
    except OSError as error:
        # stdout itself refused (a full device): the files are written, but the summary
        # is lost, so the command fails, saying where the results are (not the folder's
        # fault, as the file-system errors of the run say).
        with contextlib.suppress(OSError):
            typer.echo(
                f"rotorstab: error: cannot write the summary to standard output "
                f"({error.strerror or error}); the results are in {out_dir}/",
                err=True,
            )
        _silence(sys.stdout, sys.stderr)
        raise typer.Exit(EXIT_OS_ERROR) from None
    if not quiet:  # (stderr is best effort: edge.main)
        for note in getattr(result, "notes", []):
            typer.echo(f"rotorstab: note: {_one_line(note)}", err=True)
    _exit_on_failed_expectations(result)  # the case's expect: section (at the end)


def _exit_on_failed_expectations(result: Any) -> None:
    """One stderr line per failed expectation of the case, then exit 1 (outputs are written)."""
    from rotorstab.sweep.expect import check_result

    failed = [check for check in check_result(result) if not check.passed]
    for check in failed:
        typer.echo(f"rotorstab: expectation failed: {_one_line(check.message())}", err=True)
    if failed:
        raise typer.Exit(EXIT_FAILED)
