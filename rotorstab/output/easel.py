"""A child forked ahead of the figures: it imports matplotlib while the sweep still runs.

Importing matplotlib and the figure modules costs more than drawing a 10⁴-point map
(about 0.7 s against 0.35 s on a 2-core machine), and :class:`~rotorstab.output.beside.Beside`
pays it after the results are in, while this process writes the tables. The refinement
and boundary stages that come before leave a core idle for much of their time (rounds of
a few points, and this process's bookkeeping between them). An :class:`Easel` is forked
as the sweep starts (the CLI opens it, ``--workers`` ≥ 2): it imports the figure
modules at a lower priority (:data:`IMPORT_NICENESS`), so that it takes a core mostly
when the sweep leaves one idle, says it is ready, and waits. :meth:`Easel.draw` puts it
back at the sweep's priority where the system allows that (root, or CAP_SYS_NICE: a
user cannot lower a niceness) and sends it the finished result (pickled through a
pipe); it draws, and :meth:`Drawing.result` waits for it.

Nothing is trusted that the child did not finish: if the easel could not start, has not
finished its imports when the results are in and cannot be put back at the sweep's
priority (it had no idle core: a child forked then is as quick), the result cannot be
pickled or is too large to be worth it
(:data:`MAX_PAYLOAD_POINTS`), the pipe breaks, or the child fails, the figures are drawn
as without it (beside the tables in a child forked then, or here). The files are the
same either way: the same code draws them from the same result.

The child ends itself when this process is gone (:func:`~rotorstab.sweep.parentwatch.watch_parent`)
and on :meth:`Easel.close`, which the CLI calls on every way out.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import pickle
import select
import struct
from pathlib import Path
from typing import Any

from rotorstab.sweep import forkpool
from rotorstab.sweep.parentwatch import watch_parent

__all__ = ["MAX_PAYLOAD_POINTS", "Drawing", "Easel"]

#: Results of more points (grid and refined) than this are not sent: pickling them
#: would cost this process more than the import it saves (the figures are then drawn
#: beside the tables, :class:`~rotorstab.output.beside.Beside`).
MAX_PAYLOAD_POINTS = 100_000
#: The child imports this much nicer than the sweep: it takes a core only when the
#: sweep leaves one idle, and slows the refinement rounds it runs beside little.
IMPORT_NICENESS = 10
READY = b"R"
_LENGTH = struct.Struct("<Q")


class Easel:
    """A forked child with the figure modules imported, waiting for what to draw.

    Parameters
    ----------
    modules : list of str
        The modules of ``rotorstab.output`` to import in the child (``"plots"``,
        ``"modeplots"``, ``"bladepath"``).

    Notes
    -----
    Without a fork start (:func:`rotorstab.sweep.forkpool.use_fork`) nothing is
    forked and :meth:`draw` returns None: the caller draws as without an easel.
    """

    def __init__(self, modules: list[str]) -> None:
        self._pid: int | None = None
        self._write: int | None = None
        self._status: int | None = None
        self._ready = False
        if not forkpool.use_fork():
            return
        read, write = os.pipe()
        status, told = os.pipe()  # the child says "ready" on it once imported
        parent = os.getpid()

        def child() -> None:  # never returns into the caller's code
            os.close(write)
            os.close(status)
            _child(read, told, modules, parent)

        try:
            pid = forkpool.fork_child(child)
        except BaseException:
            for fd in (read, write, status, told):
                os.close(fd)
            raise
        os.close(read)
        os.close(told)
        self._pid, self._write, self._status = pid, write, status

    def ready(self, timeout: float = 0.0) -> bool:
        """Whether the child has imported the figure modules (waiting up to ``timeout`` s)."""
        if self._status is None or self._pid is None:
            return False
        if not self._ready and select.select([self._status], [], [], timeout)[0]:
            self._ready = os.read(self._status, 1) == READY
        return self._ready

    def draw(self, result: Any, figures: list[tuple[Any, Path]]) -> Drawing | None:
        """Send ``result`` and ``figures`` (``(draw, path)`` each) to the child.

        Returns None (the caller draws the figures itself) when there is no child, it
        has not finished its imports yet (it had no idle core: a child forked now
        is as quick), the result is too large or does not pickle, or the child is
        gone; the easel is closed then. Each ``draw`` must pickle (a module-level
        function).
        """
        ready = self.ready()
        write, self._write = self._write, None
        pid = self._pid
        if write is None or pid is None:
            return None
        # Back to this process's priority, where the system allows it (root, or
        # CAP_SYS_NICE): then a child still importing is worth waiting for too.
        try:
            os.setpriority(os.PRIO_PROCESS, pid, os.getpriority(os.PRIO_PROCESS, 0))
            boosted = True
        except OSError:
            boosted = False
        try:
            if not (ready or boosted):
                raise ValueError("not ready, and left at its lower priority")
            if _points(result) > MAX_PAYLOAD_POINTS:
                raise ValueError("too large to send")
            payload = pickle.dumps((result, figures), protocol=pickle.HIGHEST_PROTOCOL)
            _write_all(write, _LENGTH.pack(len(payload)) + payload)
        except Exception:  # pickling or the pipe failed: draw without the easel
            os.close(write)
            self.close()
            return None
        os.close(write)
        self._pid = None
        self.close()
        return Drawing(pid, figures)

    def close(self) -> None:
        """End the child if it has nothing to draw (idempotent)."""
        for fd in (self._write, self._status):
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self._write = self._status = None
        pid, self._pid = self._pid, None
        if pid is not None:
            forkpool.end_child(pid)

    def __enter__(self) -> Easel:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class Drawing:
    """Figures being drawn by an :class:`Easel`'s child."""

    def __init__(self, pid: int, figures: list[tuple[Any, Path]]) -> None:
        self._pid: int | None = pid
        self._figures = figures

    def result(self) -> list[Path] | None:
        """The figures' paths once drawn; None if the child failed (draw them again)."""
        pid = self._pid
        if pid is None:
            return None
        try:
            _, status = os.waitpid(pid, 0)
        except BaseException:  # Ctrl-C while it draws: it goes too
            self.cancel()
            raise
        self._pid = None
        if os.waitstatus_to_exitcode(status) != 0:
            return None
        return [Path(path) for _, path in self._figures]

    def cancel(self) -> None:
        """End the child (the tables failed, or Ctrl-C): no figure without its tables."""
        pid, self._pid = self._pid, None
        if pid is not None:
            forkpool.end_child(pid)


def _points(result: Any) -> int:
    """Grid and refined points of a sweep's result (what its pickle grows with)."""
    points = getattr(result, "points", None)
    refinement = getattr(result, "refinement", None) or {}
    return (len(points) if points is not None else 0) + int(refinement.get("added") or 0)


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view) :]


def _read_exactly(fd: int, size: int) -> bytes | None:
    parts, left = [], size
    while left:
        part = os.read(fd, min(left, 1 << 20))
        if not part:
            return None  # the parent closed the pipe without sending (or died)
        parts.append(part)
        left -= len(part)
    return b"".join(parts)


def _child(read: int, told: int, modules: list[str], parent: int) -> None:
    """The easel's child: import, say so, wait, draw; leave with os._exit (0: drawn)."""
    code = 1
    try:
        forkpool.child_signals()  # Ctrl-C is the parent's; SIGTERM ends it
        watch_parent(parent)
        forkpool.name_process(forkpool.EASEL_NAME)
        niceness = os.getpriority(os.PRIO_PROCESS, 0)
        os.setpriority(os.PRIO_PROCESS, 0, min(niceness + IMPORT_NICENESS, 19))
        for module in modules:
            importlib.import_module(f"rotorstab.output.{module}")
        os.write(told, READY)
        head = _read_exactly(read, _LENGTH.size)
        payload = None if head is None else _read_exactly(read, _LENGTH.unpack(head)[0])
        if payload is not None:
            result, figures = pickle.loads(payload)
            for draw, path in figures:
                draw(result, path)
            code = 0
    except BaseException:  # the parent draws again, and reports what failed
        pass
    finally:
        os._exit(code)
