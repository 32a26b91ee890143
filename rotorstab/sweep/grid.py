"""The grid of a case: the Cartesian product of every parameter's values.

Order (documented, tested, relied on by the journal and the outputs): parameters in
the order of :data:`rotorstab.model.PARAMETERS`, the **last key varies fastest**, like
nested ``for`` loops or :func:`itertools.product`. Point ``index`` is its position in
this order.
"""

from __future__ import annotations

import itertools
from typing import Any

from rotorstab.sweep.case import Case

__all__ = ["grid_points", "grid_shape"]


def grid_points(case: Case) -> list[dict[str, Any]]:
    """Every grid point of ``case`` in grid order.

    Parameters
    ----------
    case : Case
        The sweep.

    Returns
    -------
    list of dict
        One dict per point holding every parameter key (table order).

    Examples
    --------
    With ``p: [1.0, 1.1]`` and ``omega_zeta: [0.5, 0.6]`` (p comes first in the table)
    the points run (1.0, 0.5), (1.0, 0.6), (1.1, 0.5), (1.1, 0.6).
    """
    keys = list(case.parameters)
    return [
        dict(zip(keys, combo, strict=True))
        for combo in itertools.product(*case.parameters.values())
    ]


def grid_shape(case: Case) -> tuple[int, ...]:
    """Number of values of each parameter, in table order (the grid's array shape)."""
    return tuple(len(v) for v in case.parameters.values())
