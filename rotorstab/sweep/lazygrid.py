"""The grid of a case as a lazy sequence: point ``i`` computed from ``i``, none stored.

:class:`Grid` has the order of :func:`~rotorstab.sweep.grid.grid_points` (parameters in
table order, the last key varying fastest) but holds only the value lists: ``grid[i]``
decodes ``i`` in the mixed radix of the value counts. A 10⁶-point grid costs the
same few hundred bytes as a 10-point one, where the list of dicts would take ~1 GB.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any, overload

import numpy as np

from rotorstab.sweep.case import Case

__all__ = ["Grid"]


class Grid(Sequence[dict[str, Any]]):
    """The grid points of a case, computed on demand.

    Parameters
    ----------
    case : Case
        The sweep.

    Examples
    --------
    ``Grid(case)[i] == grid_points(case)[i]`` for every ``i``, and
    ``list(Grid(case)) == grid_points(case)``.
    """

    def __init__(self, case: Case) -> None:
        self.keys: list[str] = list(case.parameters)
        self.values: list[tuple[Any, ...]] = [tuple(v) for v in case.parameters.values()]
        self.shape: tuple[int, ...] = tuple(len(v) for v in self.values)
        self._size = int(np.prod(self.shape, dtype=np.int64)) if self.shape else 1
        # A blade case: p and omega_zeta follow each point's rpm (sweep/blade_case.py).
        self._derive = case.blade.derive if getattr(case, "blade", None) is not None else None

    def __len__(self) -> int:
        return self._size

    @overload
    def __getitem__(self, index: int) -> dict[str, Any]: ...

    @overload
    def __getitem__(self, index: slice) -> list[dict[str, Any]]: ...

    def __getitem__(self, index: int | slice) -> dict[str, Any] | list[dict[str, Any]]:
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(self._size))]
        index = int(index)
        if index < 0:
            index += self._size
        if not 0 <= index < self._size:
            raise IndexError(f"grid point {index} is not in range({self._size})")
        positions = [0] * len(self.shape)
        for axis in range(len(self.shape) - 1, -1, -1):  # the last key varies fastest
            index, positions[axis] = divmod(index, self.shape[axis])
        point = {k: v[j] for k, v, j in zip(self.keys, self.values, positions, strict=True)}
        return point if self._derive is None else self._derive(point)

    def __iter__(self) -> Iterator[dict[str, Any]]:
        for i in range(self._size):
            yield self[i]

    def positions(self, key: str) -> np.ndarray:
        """Position of every grid point's ``key`` value in its value list, shape (len,)."""
        axis = self.keys.index(key)
        stride = int(np.prod(self.shape[axis + 1 :], dtype=np.int64))
        return (np.arange(self._size, dtype=np.int64) // stride) % self.shape[axis]

    def flat_index(self, positions: Sequence[int]) -> int:
        """Grid index of the point with value ``positions[k]`` of each key ``k``."""
        return int(np.ravel_multi_index(tuple(positions), self.shape)) if self.shape else 0
