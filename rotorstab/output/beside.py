"""The figures of a sweep, drawn beside its tables: in a forked child, matplotlib preloaded.

A figure costs matplotlib's import (about half a second) and the drawing itself (as much
again for a 10⁴-point map), all of it Python in one process. With a second core to
spare (``--workers 2`` or more), :class:`Beside` draws the figures in a child forked
once the results are in, while this process writes points.csv and exponents.csv, then
waits for it. A child that fails (for any reason) is not trusted: the figures are drawn
again here, so that an error is this process's, reported as without the child.

(Importing matplotlib on a thread while the workers compute was tried: on 2 cores the
two workers have no core to spare for it, and it slowed the refinement rounds, which
this process shares with them.)

It needs a fork start (:func:`rotorstab.sweep.forkpool.use_fork`); elsewhere the
figures are drawn in turn, as before. The files are the same either way: the same code
draws them from the same results, and each is written atomically.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rotorstab.output.easel import Drawing
from rotorstab.sweep import forkpool

__all__ = ["Beside", "Figure", "draw_all"]

#: A figure: the function that draws it, ``draw(result, path) -> path``, and its path.
Figure = tuple[Callable[[Any, Path], Path], Path]


class Beside:
    """The figures of ``result`` drawn in a forked child; :meth:`result` waits for it.

    Parameters
    ----------
    result : SweepResult
        What to draw (the child has it already: it is a copy of this process).
    figures : list of (draw, path)
        Each figure's function and file (written atomically).
    """

    def __init__(self, result: Any, figures: list[Figure]) -> None:
        self._result, self._figures = result, figures
        # The child draws, then leaves at once, without running the parent's atexit
        # handlers or flushing its buffers.
        self._drawing = Drawing(forkpool.fork_child(self._child), figures)

    def _child(self) -> None:
        code = 1
        try:
            forkpool.child_signals()  # Ctrl-C is the parent's; SIGTERM ends it
            self._draw()
            code = 0
        except BaseException:  # the parent draws again, and reports what failed
            pass
        finally:
            os._exit(code)

    def result(self) -> list[Path]:
        """The figures' paths once the child has drawn them (drawn here if it failed)."""
        drawn = self._drawing.result()
        return drawn if drawn is not None else self._draw()

    def cancel(self) -> None:
        """End the child (the tables failed, or Ctrl-C): no figure without its tables."""
        self._drawing.cancel()

    def _draw(self) -> list[Path]:
        return [draw(self._result, path) for draw, path in self._figures]


def draw_all(result: Any, figures: list[Figure]) -> list[Path]:
    """The figures drawn in this process, in turn."""
    return [draw(result, path) for draw, path in figures]
