"""rotorstab: flap-lag stability maps of helicopter rotor blades in forward flight.

The library's front door: :class:`PeriodicSystem` and :func:`floquet` (the generic
Floquet numerics), and the rotor model in :mod:`rotorstab.model`.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from rotorstab import floquet  # the subpackage, callable as floquet(system, ...)
from rotorstab.errors import ConfigError, ConvergenceError, FloquetInputError, RotorstabError
from rotorstab.floquet import METHODS, FloquetResult, FourierSeries, PeriodicSystem

try:
    __version__ = version("rotorstab")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0.0.0+unknown"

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
