"""A worker process that ends itself once the sweep's process is gone.

A sweep killed with ``kill -9`` cannot stop its workers: left alone they (and, for
loky, its resource trackers) would live on, holding the terminal's stdout/stderr open.
Every local worker therefore runs :func:`watch_parent` when it starts.
"""

from __future__ import annotations

import os
import threading
import time

__all__ = ["ORPHAN_EXIT_CODE", "PARENT_POLL_S", "watch_parent"]

#: How often a worker process checks that the sweep's process still exists (seconds).
PARENT_POLL_S = 0.5
#: Exit status of a worker that ended itself because the sweep's process was gone.
ORPHAN_EXIT_CODE = 70

_watch_lock = threading.Lock()
_watching_pid: int | None = None


def watch_parent(main_pid: int | None) -> None:
    """Worker side: make this process end itself once its parent process is gone.

    ``main_pid`` is the pid of the process that submitted the task (None: do not
    watch, e.g. on dask workers, whose lifetime the nanny manages). Run in that process
    itself (``workers == 1``) this does nothing. Otherwise, once per process, a daemon
    thread notes ``os.getppid()`` — the sweep's process: loky forks its workers from it
    — and polls it every :data:`PARENT_POLL_S`; when it changes (the parent died and
    the worker was re-parented to init or a subreaper) the worker leaves with
    :func:`os._exit`, as the pool would have stopped it. A worker blocked writing a
    result to the dead parent's pipe is ended too: the thread does not need the pipe.
    """
    global _watching_pid
    pid = os.getpid()
    if main_pid is None or pid == main_pid or _watching_pid == pid:
        return
    with _watch_lock:
        if _watching_pid == pid:
            return
        parent = os.getppid()
        if parent != main_pid:
            if not _exists(main_pid):
                os._exit(ORPHAN_EXIT_CODE)  # the sweep died before this task started
            return  # not a direct child of the sweep (an unusual start method): leave it
        thread = threading.Thread(
            target=_orphan_watch, args=(parent,), name="rotorstab-parent-watch", daemon=True
        )
        thread.start()
        _watching_pid = pid  # per process: a forked child starts its own thread


def _exists(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # exists, but not ours to signal
        return True
    return True


def _orphan_watch(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(PARENT_POLL_S)
    os._exit(ORPHAN_EXIT_CODE)
