"""The grid of a case: the Cartesian product of every parameter's values.

Order (documented, tested, relied on by the journal and the outputs): parameters in
the order of :data:`rotorstab.model.PARAMETERS`, the **last key varies fastest**, like
nested ``for`` loops or :func:`itertools.product`. Point ``index`` is its position in
this order.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from typing import Any

from rotorstab.sweep.case import Case

__all__ = ["grid_point", "grid_points", "grid_shape", "iter_grid_points"]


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
    return list(iter_grid_points(case))


def iter_grid_points(case: Case) -> Iterator[dict[str, Any]]:
    """The points of :func:`grid_points`, one at a time (no list of every point)."""
    keys = list(case.parameters)
    for combo in itertools.product(*case.parameters.values()):
        yield _derived(case, dict(zip(keys, combo, strict=True)))


def grid_point(case: Case, index: int) -> dict[str, Any]:
    """Point ``index`` of the grid (``grid_points(case)[index]``) without building the grid.

    Raises
    ------
    IndexError
        ``index`` is not in ``range(case.num_points())``.
    """
    total = case.num_points()
    if not 0 <= index < total:
        raise IndexError(f"grid point {index} is not in range({total})")
    chosen: dict[str, Any] = {}
    for key, values in reversed(case.parameters.items()):  # the last key varies fastest
        index, position = divmod(index, len(values))
        chosen[key] = values[position]
    return _derived(case, {key: chosen[key] for key in case.parameters})


def _derived(case: Case, point: dict[str, Any]) -> dict[str, Any]:
    """A blade case's point takes p and omega_zeta from its rpm (sweep/blade_case.py)."""
    blade = getattr(case, "blade", None)
    return point if blade is None else blade.derive(point)


def grid_shape(case: Case) -> tuple[int, ...]:
    """Number of values of each parameter, in table order (the grid's array shape)."""
    return tuple(len(v) for v in case.parameters.values())
