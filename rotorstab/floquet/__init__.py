"""Generic numerics of linear periodic systems: transition matrices and Floquet exponents.

Call it as ``rotorstab.floquet(system, method="cheb", tol=1e-10, **options)``: the
package is callable as :func:`floquet`, the driver every caller uses, documented under
FUNCTIONS below. This layer knows nothing of rotors; ``METHODS`` is the one registry of
Floquet methods. The classes it re-exports (``PeriodicSystem``, ``FloquetResult``,
``FloquetMethod``, ``Transition``, ``FourierSeries``) are documented in their modules:
``help(rotorstab.floquet.PeriodicSystem)``.
"""

from __future__ import annotations

import inspect
import math
import sys
import types
from typing import Any

import numpy as np

from rotorstab.errors import FloquetInputError
from rotorstab.floquet.averaged import Averaged
from rotorstab.floquet.base import FloquetMethod, FloquetResult, analyse
from rotorstab.floquet.base import Transition as Transition  # re-exported
from rotorstab.floquet.cheb import ChebAuto, ChebDirect, ChebStateSpace
from rotorstab.floquet.fourier import FourierSeries as FourierSeries  # re-exported
from rotorstab.floquet.hill import Hill
from rotorstab.floquet.integrators import BDF, DOP853, LSODA, RK45, Radau, tolerances_for
from rotorstab.floquet.system import PeriodicSystem
from rotorstab.floquet.threads import single_threaded_blas

# Only the call and the registries: pydoc documents every class named in __all__ in
# full, which buried the function's documentation under 26 kB of class pages. The
# classes stay importable from here (and from rotorstab itself).
__all__ = [
    "APPROXIMATE_METHODS",
    "METHODS",
    "floquet",
    "method_names",
    "single_threaded_blas",
    "tolerances_for",
]

#: Every Floquet method, by name. ``cheb`` is the default.
METHODS: dict[str, type[FloquetMethod]] = {
    cls.name: cls
    for cls in (
        ChebAuto,
        ChebStateSpace,
        ChebDirect,
        RK45,
        DOP853,
        Radau,
        BDF,
        LSODA,
        Hill,
        Averaged,
    )
}
#: Methods that approximate the periodic system rather than solve it: their results
#: carry ``approximate=True`` and no error estimate.
APPROXIMATE_METHODS: frozenset[str] = frozenset({Averaged.name})


def method_names() -> list[str]:
    """Registered method names, default first."""
    return list(METHODS)


def get_method(method: str | type[FloquetMethod] | FloquetMethod, **options: Any) -> FloquetMethod:
    """Instantiate a method by name (or accept a user's own subclass or instance)."""
    if isinstance(method, FloquetMethod):
        if options:
            raise FloquetInputError("options cannot be given with a method instance")
        return method
    if isinstance(method, type) and issubclass(method, FloquetMethod):
        if inspect.isabstract(method):
            raise FloquetInputError(
                f"{method.__name__} is abstract (it has no transition()); valid methods: "
                f"{', '.join(METHODS)}, or a concrete FloquetMethod subclass"
            )
        return method(**options)
    try:
        cls = METHODS[str(method)]
    except KeyError:
        raise FloquetInputError(
            f"unknown Floquet method {method!r}; valid methods: {', '.join(METHODS)}"
        ) from None
    return cls(**options)


def floquet(
    system: PeriodicSystem,
    method: str | type[FloquetMethod] | FloquetMethod = "cheb",
    tol: float = 1e-10,
    **options: Any,
) -> FloquetResult:
    """Floquet transition matrix and characteristic exponents of a periodic system.

    Parameters
    ----------
    system : PeriodicSystem
        The system, period T.
    method : str or FloquetMethod
        A name from :data:`METHODS` (default ``"cheb"``) or a method subclass/instance.
    tol : float
        Target absolute error in the real parts of the exponents (same time unit as
        T: per rev when T = 2π in azimuth radians).
    **options
        Method options (e.g. ``passes="n"`` for integrators, ``terms=24`` for the
        Chebyshev methods); unknown ones are refused.

    Returns
    -------
    FloquetResult

    Examples
    --------
    >>> import numpy as np
    >>> from rotorstab import PeriodicSystem, floquet
    >>> sys = PeriodicSystem.from_second_order(np.eye(1), [[0.2]], [[1.0]], 2 * np.pi)
    >>> round(floquet(sys).max_real_exponent, 6)
    -0.1
    """
    if not isinstance(system, PeriodicSystem):
        raise FloquetInputError(f"system must be a PeriodicSystem, got {type(system).__name__}")
    # A string or a bool is refused, not converted: "1e-8" or True is a caller's slip.
    if isinstance(tol, (str, bytes, bool, np.bool_)):
        raise FloquetInputError(f"tol must be a number in (0, 1), got {tol!r}")
    try:
        tol = float(tol)
    except (TypeError, ValueError):
        raise FloquetInputError(f"tol must be a number in (0, 1), got {tol!r}") from None
    if not (math.isfinite(tol) and 0 < tol < 1):
        raise FloquetInputError(f"tol must be in (0, 1), got {tol!r}")
    solver = get_method(method, **options)
    t_end = system.period / system.repeats
    with single_threaded_blas():
        transition = solver.transition(system, t_end, tol)
        return analyse(system, transition, solver.name, tol)


class _CallableModule(types.ModuleType):
    """The rotorstab.floquet package, callable as :func:`floquet`.

    ``rotorstab.floquet(system, ...)`` is the documented entry point, and
    ``rotorstab.floquet`` is also this subpackage: making the module itself callable
    lets both hold, so that ``import rotorstab.floquet.cheb`` keeps working.
    """

    def __call__(
        self,
        system: PeriodicSystem,
        method: str | type[FloquetMethod] | FloquetMethod = "cheb",
        tol: float = 1e-10,
        **options: Any,
    ) -> FloquetResult:
        return floquet(system, method, tol, **options)


sys.modules[__name__].__class__ = _CallableModule
