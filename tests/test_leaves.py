"""The compact leaf cells of refinement against the plain one (a set for every grid cell).

:class:`rotorstab.sweep.leaves.Leaves` stores only the grid cells that were split; the
reference below stores every grid cell's set, as refinement did before. Random splits,
undos and queries on a plane and on a line must give the same leaves in the same order
(the order of ``around`` decides the order of refinement's requests, hence the indices
of the refined points in points.csv).
"""

from __future__ import annotations

import numpy as np
import pytest

from rotorstab.sweep.leaves import Leaves


class _Reference:
    """Every grid cell's leaves in a set (the previous implementation)."""

    def __init__(self, cells, sx, sy):
        self.sx, self.sy = sx, sy
        self.by_coarse: dict = {}
        self.parents: dict = {}
        for cell in cells:
            self.by_coarse.setdefault(self._key(cell), set()).add(cell)

    def _key(self, cell):
        return cell[0] // self.sx, cell[2] // self.sy

    def replace(self, cell, children):
        group = self.by_coarse[self._key(cell)]
        group.discard(cell)
        group.update(children)
        self.parents[cell] = children

    def undo(self, cell):
        group = self.by_coarse[self._key(cell)]
        group.difference_update(self.parents.pop(cell))
        group.add(cell)

    def around(self, node):
        x, y = node
        out = []
        for cx in {x // self.sx, (x - 1) // self.sx}:
            for cy in {y // self.sy, (y - 1) // self.sy}:
                for cell in sorted(self.by_coarse.get((cx, cy), ())):
                    i0, i1, j0, j1 = cell
                    if i0 <= x <= i1 and j0 <= y <= j1 and (x in (i0, i1) or y in (j0, j1)):
                        out.append(cell)
        return out

    def all(self):
        return sorted(c for group in self.by_coarse.values() for c in group)


def _split(cell, two, rng):
    i0, i1, j0, j1 = cell
    sx = i1 - i0 >= 2 and (not two or rng.random() < 0.7)
    sy = two and j1 - j0 >= 2 and (not sx or rng.random() < 0.5)
    xs = [i0, (i0 + i1) // 2, i1] if sx else [i0, i1]
    ys = [j0, (j0 + j1) // 2, j1] if sy else [j0, j1]
    return [(xs[a], xs[a + 1], ys[b], ys[b + 1]) for b in range(len(ys) - 1)
            for a in range(len(xs) - 1)]  # fmt: skip


@pytest.mark.parametrize("two", [True, False])
def test_compact_leaves_answer_as_the_plain_ones(two):
    rng = np.random.default_rng(3 if two else 4)
    sx, sy = 16, (8 if two else 1)
    nx, ny = 9, (6 if two else 1)
    cells = [(i * sx, (i + 1) * sx, *((j * sy, (j + 1) * sy) if two else (0, 0)))
             for j in range(ny) for i in range(nx)]  # fmt: skip
    compact, plain = Leaves(list(cells), sx, sy, two), _Reference(cells, sx, sy)
    split_cells: list = []
    for _ in range(300):
        leaves = plain.all()
        assert compact.all() == leaves
        action = rng.random()
        if action < 0.5:
            cell = leaves[rng.integers(len(leaves))]
            if cell[1] - cell[0] < 2 and (not two or cell[3] - cell[2] < 2):
                continue
            children = _split(cell, two, rng)
            compact.replace(cell, children)
            plain.replace(cell, children)
            split_cells.append(cell)
        elif action < 0.6 and split_cells:
            # undo takes back the last level's splits (their children still leaves)
            cell = split_cells.pop()
            if all(c in leaves for c in plain.parents[cell]):
                compact.undo(cell)
                plain.undo(cell)
        else:
            x = int(rng.integers(-1, nx * sx + 2))
            y = int(rng.integers(-1, ny * sy + 2)) if two else 0
            assert compact.around((x, y)) == plain.around((x, y))
    assert len(compact.split) < len(plain.by_coarse)  # unsplit grid cells are not stored
