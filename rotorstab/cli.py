"""The ``rotorstab`` command line: a thin typer layer over :mod:`rotorstab.sweep`.

No numerics here. Each command parses its options, calls the library, and turns the
library's exceptions into exit codes at this edge:

- a :class:`~rotorstab.errors.RotorstabError` (bad case file, bad option, a sweep that
  cannot start) prints ``rotorstab: error: <message>`` on one line to stderr, exit 2;
- a file-system failure (:class:`OSError`) prints the same one-line form, exit 1;
- Ctrl-C prints how many points are saved in the journal and how to resume, exit 130;
- usage errors (unknown option, missing argument) are click's, exit 2.
"""

from __future__ import annotations

import datetime as _dt
import functools
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, NoReturn, TypeVar

import typer

from rotorstab import __version__
from rotorstab.errors import ConfigError, RotorstabError
from rotorstab.floquet import METHODS

__all__ = ["app", "main"]

EXIT_ERROR = 2  # bad input or a domain error: the user can fix the command or the file
EXIT_OS_ERROR = 1  # the file system refused (permissions, disk full, ...)
EXIT_INTERRUPTED = 130  # 128 + SIGINT, the shell convention

app = typer.Typer(
    name="rotorstab",
    help="Flap-lag stability maps of rotor blades in forward flight (Chebyshev-Floquet).",
    no_args_is_help=True,
    add_completion=False,
    # A bug should show a plain traceback, not a page of rich-rendered locals.
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)

F = TypeVar("F", bound=Callable[..., Any])


def _one_line(message: str) -> str:
    return "; ".join(part.strip() for part in str(message).splitlines() if part.strip())


def _fail(message: str, code: int = EXIT_ERROR) -> NoReturn:
    typer.echo(f"rotorstab: error: {_one_line(message)}", err=True)
    raise typer.Exit(code)


def _errors_at_the_edge(command: F) -> F:
    """Turn the library's errors into a one-line message and an exit code."""

    @functools.wraps(command)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return command(*args, **kwargs)
        except RotorstabError as error:
            _fail(str(error) or type(error).__name__)
        except OSError as error:
            where = f": {error.filename}" if error.filename else ""
            _fail(f"{error.strerror or error}{where}", EXIT_OS_ERROR)

    return wrapper  # type: ignore[return-value]


def _version_callback(value: bool) -> None:
    if value:
        typer.echo(f"rotorstab {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool | None,
        typer.Option(
            "--version",
            callback=_version_callback,
            is_eager=True,
            help="Print the version and exit.",
        ),
    ] = None,
) -> None:
    """Flap-lag stability maps of rotor blades in forward flight (Chebyshev-Floquet)."""


# ----------------------------------------------------------------------------- sweep


def _check_options(workers: int, method: str | None, tol: float | None) -> None:
    """Validate the command-line overrides (the case file validates its own values)."""
    if workers < 1:
        raise ConfigError(f"--workers must be at least 1, got {workers}")
    if method is not None and method not in METHODS:
        raise ConfigError(f"unknown --method {method!r}; valid methods: {', '.join(METHODS)}")
    if tol is not None and not (math.isfinite(tol) and 0.0 < tol < 1.0):
        raise ConfigError(f"--tol must be in (0, 1), got {tol!r}")


def _command_line(
    case_file: Path,
    *,
    out: Path | None,
    workers: int,
    method: str | None,
    tol: float | None,
    full_mbc: bool | None,
    quiet: bool,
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
    return argv


def _summary(result: Any, files: list[Path], seconds: float) -> str:
    counts = result.counts
    parts = [f"{counts.get('ok', 0)} ok", f"{counts.get('unstable', 0)} unstable"]
    parts.append(f"{counts.get('failed', 0)} failed")
    if counts.get("suspect", 0):
        parts.append(f"{counts['suspect']} suspect")
    resumed = f" ({result.resumed} resumed)" if result.resumed else ""
    names = ", ".join(f.name for f in files)
    return (
        f"rotorstab: {len(result.points)} points{resumed}: {', '.join(parts)}"
        f" in {seconds:.1f} s; wrote {result.out_dir}/: {names}"
    )


@app.command()
@_errors_at_the_edge
def sweep(
    case_file: Annotated[
        Path,
        typer.Argument(metavar="CASE.yaml", help="Case file (YAML) describing the sweep."),
    ],
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            "-o",
            help="Output folder (default: output.dir of the case, else results/<name>).",
        ),
    ] = None,
    workers: Annotated[
        int, typer.Option("--workers", "-j", help="Worker processes (at least 1).")
    ] = 2,
    method: Annotated[
        str | None,
        typer.Option(
            help=f"Floquet method, overriding the case file: one of {', '.join(METHODS)}."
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
            help="Compute the full nonrotating multi-blade system for b >= 2, or the single"
            " blade (same multipliers); default: the case file's solver.full_mbc.",
            show_default=False,
        ),
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress display.")] = False,
) -> None:
    """Run a parameter sweep and write points.csv, exponents.csv, boundary.csv, a PNG, run.json.

    An interrupted sweep resumes from its journal when the same command is run again.
    """
    # Imported here so that `rotorstab --help` and `--version` stay fast.
    from rotorstab.output import write_outputs
    from rotorstab.output.progress import progress_reporter
    from rotorstab.sweep import runner
    from rotorstab.sweep.boundary import plane_axes
    from rotorstab.sweep.case import default_output_dir, load_case
    from rotorstab.sweep.journal import JOURNAL_NAME

    _check_options(workers, method, tol)
    case = load_case(case_file).with_overrides(method=method, tol=tol, full_mbc=full_mbc)
    out_dir = Path(out) if out is not None else Path(default_output_dir(case))
    command = _command_line(
        case_file, out=out, workers=workers, method=method, tol=tol, full_mbc=full_mbc,
        quiet=quiet,
    )  # fmt: skip
    started = _dt.datetime.now(_dt.UTC)
    seen = {"done": 0}
    try:
        when_done = "refining the stability boundaries" if plane_axes(case) else None
        reporter = progress_reporter(quiet=quiet, description=case.name, when_done=when_done)
        with reporter as report:

            def progress(done: int, total: int) -> None:
                seen["done"] = done
                report(done, total)

            # Looked up at call time (not imported by name) so that tests can patch it.
            result = runner.run_sweep(case, out_dir, workers=workers, progress=progress)
        files = write_outputs(result, command=command, started=started)
    except KeyboardInterrupt:
        journal = out_dir / JOURNAL_NAME
        typer.echo(
            f"interrupted; {seen['done']} points saved in {journal};"
            " rerun the same command to resume",
            err=True,
        )
        raise typer.Exit(EXIT_INTERRUPTED) from None

    seconds = (_dt.datetime.now(_dt.UTC) - started).total_seconds()
    typer.echo(_summary(result, files, seconds))
    if not quiet:
        for note in getattr(result, "notes", []):
            typer.echo(f"rotorstab: note: {_one_line(note)}", err=True)


# ----------------------------------------------------------------------------- compare
# `rotorstab compare` (method comparison, rotorstab.sweep.compare) is added here by the
# lead. Decorate it with @app.command() and @_errors_at_the_edge like `sweep`.
# ----------------------------------------------------------------------------- compare


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``rotorstab`` script and of ``python -m rotorstab``.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name (default ``sys.argv[1:]``).
    """
    try:
        app(args=argv, prog_name="rotorstab")
    except RotorstabError as error:  # raised outside a command body (e.g. a callback)
        typer.echo(f"rotorstab: error: {_one_line(str(error))}", err=True)
        sys.exit(EXIT_ERROR)
    except KeyboardInterrupt:
        typer.echo("interrupted", err=True)
        sys.exit(EXIT_INTERRUPTED)
