"""rotorstab: flap-lag stability maps of helicopter rotor blades in forward flight.

The library's front door: :class:`PeriodicSystem` and :func:`floquet` (the generic
Floquet numerics), and the rotor model in :mod:`rotorstab.model`.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from rotorstab.errors import ConfigError, ConvergenceError, FloquetInputError, RotorstabError

if TYPE_CHECKING:
    from rotorstab import floquet  # the subpackage, callable as floquet(system, ...)
    from rotorstab.floquet import METHODS, FloquetResult, FourierSeries, PeriodicSystem

__all__ = [
    "METHODS",
    "ConfigError",
    "ConvergenceError",
    "FloquetInputError",
    "FloquetResult",
    "FourierSeries",
    "PeriodicSystem",
    "RotorstabError",
    "__version__",
    "floquet",
]


#: Names this package gives from :mod:`rotorstab.floquet`, imported on first use, so
#: that ``import rotorstab`` (and the command line's ``--help``) does not load numpy.
_FROM_FLOQUET = ("METHODS", "FloquetResult", "FourierSeries", "PeriodicSystem")


def __getattr__(name: str) -> Any:
    if name == "__version__":
        # Looked up on first use: importlib.metadata is a tenth of what the command
        # imports before it can take a Ctrl-C as its own (rotorstab.launch).
        from importlib.metadata import PackageNotFoundError, version

        try:
            found = version("rotorstab")
        except PackageNotFoundError:  # running from a source tree never installed
            found = "0.0.0+unknown"
        globals()["__version__"] = found
        return found
    if name == "floquet":
        return importlib.import_module("rotorstab.floquet")
    if name in _FROM_FLOQUET:
        return getattr(importlib.import_module("rotorstab.floquet"), name)
    raise AttributeError(f"module 'rotorstab' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
