"""The command line's edge: exit codes, one-line errors, interruptions and :func:`main`.

Every command is wrapped in :func:`_errors_at_the_edge`, which turns the library's
errors into ``rotorstab: error: <message>`` and an exit code; :func:`main` runs the app
and does the same for what escapes a command: usage errors, Ctrl-C and SIGTERM.
"""

from __future__ import annotations

import contextlib
import functools
import signal
import sys
from collections.abc import Callable
from typing import Any, NoReturn, TypeVar

import typer

from rotorstab.cli.typer_app import app
from rotorstab.errors import (
    RotorstabError,
    forget_handled_interrupt,
    from_ctrl_c,
    install_interrupt_handlers,
    interrupt_pending,
    interrupt_reported,
    interrupted,
)

__all__ = ["EXIT_ERROR", "EXIT_FAILED", "EXIT_INTERRUPTED", "EXIT_OS_ERROR", "main"]

EXIT_ERROR = 2  # bad input or a domain error: the user can fix the command or the file
EXIT_OS_ERROR = 1  # the file system refused (permissions, disk full, ...)
EXIT_INTERRUPTED = 130  # 128 + SIGINT, the shell convention
EXIT_FAILED = 1  # an expectation failed, or `diff` found differences

F = TypeVar("F", bound=Callable[..., Any])


def _one_line(message: str) -> str:
    return "; ".join(part.strip() for part in str(message).splitlines() if part.strip())


def _silence(*streams: Any) -> None:
    """Point each stream's descriptor at /dev/null: Python's flush at exit must not fail again.

    For streams that refused what they were given (a full device, a reader that left);
    a stream without a descriptor (closed at the start, ``2>&-``) is left alone.
    """
    import os

    with contextlib.suppress(OSError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            for stream in streams:
                with contextlib.suppress(OSError, ValueError, AttributeError):
                    os.dup2(devnull, stream.fileno())
        finally:
            os.close(devnull)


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
            if getattr(error, "stdout", False):
                _fail(f"cannot write to standard output ({error.strerror or error})",
                      EXIT_OS_ERROR)  # fmt: skip
            _fail(_os_message(error), EXIT_OS_ERROR)

    return wrapper  # type: ignore[return-value]


#: What to do about a file-system error, by errno name (the default: check the path).
_OS_HINTS = {
    "ENOSPC": "free disk space or choose another --out",
    "EDQUOT": "free disk space (quota exceeded) or choose another --out",
    "EACCES": "choose a writable --out or fix the folder's permissions",
    "EPERM": "choose a writable --out or fix the folder's permissions",
    "EROFS": "the file system is read-only; choose another --out",
    "ENOTDIR": "choose another --out (a folder, or a path where one can be created)",
    "EEXIST": "choose another --out (a folder, or a path where one can be created)",
    "ENAMETOOLONG": "choose a shorter --out",
    "EIO": "check the disk, then rerun",
}


def _os_message(error: OSError, resume: str = "") -> str:
    """``<strerror>: <file>; <what to do>[; <resume>]`` for an OSError."""
    import errno

    where = f": {error.filename}" if error.filename else ""
    hint = _OS_HINTS.get(errno.errorcode.get(error.errno or 0, ""), "check the path and retry")
    return "; ".join(p for p in (f"{error.strerror or error}{where}", hint, resume) if p)


class _BestEffortStream:
    """stderr for the length of a command: what the device refuses is dropped.

    Progress, notes and status lines tell about the run; they are not its results. With
    stderr on a full device (``2>/dev/full``) or a pipe whose reader left, a command
    used to stop before its tables or exit 1 after writing every file; its exit status
    now says how the work went. Everything else is the wrapped stream's.
    """

    def __init__(self, stream: Any) -> None:
        self._stream = stream
        self.lost = stream is None  # closed at the start (``2>&-``): Python gives None

    def write(self, text: str) -> int:
        if not self.lost:
            try:
                return self._stream.write(text)
            except (OSError, ValueError, AttributeError):
                self.lost = True
        return len(text)

    def flush(self) -> None:
        if not self.lost:
            try:
                self._stream.flush()
            except (OSError, ValueError, AttributeError):
                self.lost = True

    def isatty(self) -> bool:
        return not self.lost and bool(self._stream.isatty())

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


class _MarkedStdout:
    """stdout for the length of a command: a write it refuses raises marked as stdout's.

    The error is the same OSError (a reader that left is still a BrokenPipeError); the
    mark, ``error.stdout = True``, lets the edge say that standard output refused,
    instead of blaming the output folder ("choose another --out").
    """

    def __init__(self, stream: Any) -> None:
        self._stream = stream

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)
        except OSError as error:
            error.stdout = True  # type: ignore[attr-defined]
            raise

    def flush(self) -> None:
        try:
            self._stream.flush()
        except OSError as error:
            error.stdout = True  # type: ignore[attr-defined]
            raise

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``rotorstab`` script and of ``python -m rotorstab``.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name (default ``sys.argv[1:]``).
    """
    # SIGTERM (a batch system's kill, `timeout`) takes the Ctrl-C path: the workers are
    # stopped with the main process instead of being orphaned, the journal is intact.
    # Both are noted as they are raised, so that one Python drops is raised again.
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    hook = sys.unraisablehook
    install_interrupt_handlers()
    _said.clear()
    stderr, stdout = sys.stderr, sys.stdout
    sys.stderr = _BestEffortStream(stderr)
    if stdout is not None:
        sys.stdout = _MarkedStdout(stdout)
    try:
        # standalone_mode=False: usage errors reach us, to be printed as one line
        # (click's own rendering is a framed box of several lines).
        code = app(args=argv, prog_name="rotorstab", standalone_mode=False)
    except _USAGE_ERROR as error:
        if type(error).__name__ == "NoArgsIsHelpError":
            typer.echo(error.ctx.get_help() if error.ctx is not None else error.format_message())
            sys.exit(EXIT_ERROR)
        ctx = error.ctx
        # click raises a missing option value before the command's context exists.
        path = ctx.command_path if ctx is not None else _command_path(argv)
        hint = f"; see '{path} --help'"
        message = _one_line(error.format_message()).rstrip(".")
        typer.echo(f"rotorstab: error: {message}{hint}", err=True)
        sys.exit(EXIT_ERROR)
    except _CLICK_EXCEPTION as error:
        typer.echo(f"rotorstab: error: {_one_line(error.format_message())}", err=True)
        sys.exit(error.exit_code)
    except RotorstabError as error:  # raised outside a command body (e.g. a callback)
        typer.echo(f"rotorstab: error: {_one_line(str(error))}", err=True)
        sys.exit(EXIT_ERROR)
    except (KeyboardInterrupt, typer.Abort):
        _say_interrupted("rotorstab: interrupted", unless_said=True)
        sys.exit(EXIT_INTERRUPTED)
    except RuntimeError as error:
        if not from_ctrl_c(error):
            raise
        _say_interrupted("rotorstab: interrupted", unless_said=True)
        sys.exit(EXIT_INTERRUPTED)
    finally:
        # Restored unless a SIGTERM came (then it stays ignored until the exit).
        for signum, handler in previous.items():
            if handler is not None and signal.getsignal(signum) is interrupted:
                signal.signal(signum, handler)
        sys.unraisablehook = hook
        forget_handled_interrupt()
        lost, sys.stderr, sys.stdout = getattr(sys.stderr, "lost", False), stderr, stdout
        if lost and stderr is not None:
            _silence(stderr)  # (what it kept would fail again at the exit's flush)
    if code == 0 and interrupt_pending():
        # A Ctrl-C or SIGTERM Python dropped after the last checkpoint (as unraisable):
        # the command is done, but it was asked to stop; it says so.
        code = EXIT_INTERRUPTED
    if code == EXIT_INTERRUPTED:
        # typer turns a KeyboardInterrupt outside a command's own handling (while it
        # reads the case, say) into this status, silently.
        _say_interrupted("rotorstab: interrupted", unless_said=True)
    sys.exit(code if isinstance(code, int) else 0)


_said: list[str] = []  # what a command said of its interruption (main clears it)


def _command_path(argv: list[str] | None) -> str:
    """``rotorstab COMMAND`` of the command line (``rotorstab`` without a known one)."""
    words = sys.argv[1:] if argv is None else argv
    names = {c.name or c.callback.__name__ for c in app.registered_commands}
    command = next((w for w in words if not w.startswith("-")), None)
    return f"rotorstab {command}" if command in names else "rotorstab"


def _say_interrupted(message: str, *, unless_said: bool = False) -> None:
    """Tell stderr that the command was interrupted (``unless_said``: if nothing did)."""
    interrupt_reported()
    if not (unless_said and _said):
        typer.echo(message, err=True)
        _said.append(message)


# click's exception classes, found from typer's public BadParameter (typer ≥ 0.2x carries
# its own copy of click, older ones use click itself).
_USAGE_ERROR = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "UsageError")
_CLICK_EXCEPTION = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "ClickException")
