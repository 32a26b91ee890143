"""The leaf cells of a mesh during refinement, grouped by the grid cell they lie in.

:func:`~rotorstab.sweep.refine.refine_meshes` splits cells level by level and asks,
for every new sample, which leaves have it on their boundary. Most grid cells of a
map are never split; a set per grid cell (~0.2 kB) and its key made the leaves of a
group of planes (10⁵ grid cells) cost more than the samples themselves. Here a grid
cell that is still its own only leaf is not stored: an array says where it is in the
mesh's list of cells, and only the grid cells holding finer leaves get a set.
"""

from __future__ import annotations

import numpy as np

__all__ = ["Leaves"]

#: A cell of the lattice: (i0, i1, j0, j1); a 1-D mesh's have j0 = j1 = 0.
Cell = tuple[int, int, int, int]


class Leaves:
    """The leaf cells of a mesh, by grid cell (``(i0 // sx, j0 // sy)``).

    Parameters
    ----------
    cells : list of Cell
        The mesh's leaves at the start (kept: an unsplit grid cell is this object).
    sx, sy : int
        The lattice steps of one grid cell (``sy`` 1 on a 1-D mesh).
    two : bool
        Whether the mesh is a plane (its grid cells span ``sy`` in j) or a line.
    """

    def __init__(self, cells: list[Cell], sx: int, sy: int, two: bool) -> None:
        self.sx, self.sy, self.two = sx, sy, two
        self._cells = cells
        #: Grid cells with leaves other than themselves: their leaves.
        self.split: dict[tuple[int, int], set[Cell]] = {}
        self.parents: dict[Cell, list[Cell]] = {}
        size = [0, 0]
        for i0, _, j0, _ in cells:
            size[0] = max(size[0], i0 // sx + 1)
            size[1] = max(size[1], j0 // sy + 1)
        # Where each grid cell that is its own leaf is in ``cells`` (-1: not one).
        self._whole = np.full(size, -1, dtype=np.int64)
        for position, cell in enumerate(cells):
            key = self._key(cell)
            if self._is_grid_cell(cell):
                self._whole[key] = position
            else:
                self.split.setdefault(key, set()).add(cell)
        for key, group in self.split.items():
            whole = self._whole_cell(key)
            if whole is not None:
                group.add(whole)

    def _key(self, cell: Cell) -> tuple[int, int]:
        return cell[0] // self.sx, cell[2] // self.sy

    def _is_grid_cell(self, cell: Cell) -> bool:
        i0, i1, j0, j1 = cell
        if i0 % self.sx or i1 - i0 != self.sx:
            return False
        return (j0 % self.sy == 0 and j1 - j0 == self.sy) if self.two else j0 == j1 == 0

    def _whole_cell(self, key: tuple[int, int]) -> Cell | None:
        cx, cy = key
        if 0 <= cx < self._whole.shape[0] and 0 <= cy < self._whole.shape[1]:
            position = int(self._whole[cx, cy])
            if position >= 0:
                return self._cells[position]
        return None

    def group(self, key: tuple[int, int]) -> set[Cell] | tuple[Cell, ...]:
        """The leaves in grid cell ``key`` (empty outside the mesh)."""
        group = self.split.get(key)
        if group is not None:
            return group
        whole = self._whole_cell(key)
        return () if whole is None else (whole,)

    def replace(self, cell: Cell, children: list[Cell]) -> None:
        """Leaf ``cell`` is split into ``children``."""
        key = self._key(cell)
        group = self.split.get(key)
        if group is None:
            group = self.split[key] = set(self.group(key))
        group.discard(cell)
        group.update(children)
        self.parents[cell] = children

    def undo(self, cell: Cell) -> None:
        """The split of ``cell`` is taken back (its children go, it is a leaf again)."""
        group = self.split[self._key(cell)]
        group.difference_update(self.parents.pop(cell))
        group.add(cell)

    def around(self, node: tuple[int, int]) -> list[Cell]:
        """The leaves with ``node`` on their boundary."""
        x, y = node
        out = []
        for cx in {x // self.sx, (x - 1) // self.sx}:
            for cy in {y // self.sy, (y - 1) // self.sy}:
                for cell in sorted(self.group((cx, cy))):
                    i0, i1, j0, j1 = cell
                    if i0 <= x <= i1 and j0 <= y <= j1 and (x in (i0, i1) or y in (j0, j1)):
                        out.append(cell)
        return out

    def all(self) -> list[Cell]:
        """Every leaf, sorted."""
        leaves = [c for group in self.split.values() for c in group]
        for cx, cy in np.argwhere(self._whole >= 0).tolist():
            if (cx, cy) not in self.split:
                leaves.append(self._cells[int(self._whole[cx, cy])])
        return sorted(leaves)
