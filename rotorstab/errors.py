"""The project's exceptions: one base class, turned into exit code 2 only at the CLI edge.

Also :func:`from_ctrl_c`, which tells an error that a Ctrl-C caused, and
:func:`forget_handled_interrupt`, for the exit status after one.
"""

from __future__ import annotations


class RotorstabError(Exception):
    """Base of every error that rotorstab raises on purpose.

    The CLI prints ``str(error)`` on one line and exits with code 2; library callers
    can catch this one class.
    """


class ConfigError(RotorstabError, ValueError):
    """A parameter, case-file entry or option is missing, malformed or out of range."""


class FloquetInputError(RotorstabError, ValueError):
    """A periodic system or a Floquet method was given input it cannot work with."""


class ConvergenceError(RotorstabError, ArithmeticError):
    """An iteration (trim, adaptive expansion, integrator) did not reach its tolerance."""


def from_ctrl_c(error: BaseException) -> bool:
    """Whether ``error`` is a KeyboardInterrupt, or an error raised because of one.

    Python turns a KeyboardInterrupt raised while a class is made (a dataclass field's
    ``__set_name__``, as a module imports) into ``RuntimeError: Error calling
    __set_name__``, with the interrupt as its cause.
    """
    seen: set[int] = set()
    cause: BaseException | None = error
    while cause is not None and id(cause) not in seen:
        if isinstance(cause, KeyboardInterrupt):
            return True
        seen.add(id(cause))
        cause = cause.__cause__ or cause.__context__
    return False


def forget_handled_interrupt() -> None:
    """Make the exit status ours even after a Ctrl-C inside exec'd source.

    CPython notes a KeyboardInterrupt that leaves source run by ``exec`` (a dataclass's
    methods are made so, while a module imports) as unhandled, even once it is caught,
    and at the exit of ``python -m`` then kills itself with SIGINT (status -2) instead of
    exiting with ours (130): 2 of 60 sweeps interrupted during their imports did. Running
    any exec'd source clears that note.
    """
    exec("None", {})
