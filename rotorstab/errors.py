"""The project's exceptions: one base class, turned into exit code 2 only at the CLI edge."""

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
