"""Ending a fork pool (rotorstab.sweep.forkpool) never hangs, whatever its children were
doing when they were killed."""

from __future__ import annotations

import multiprocessing
import os
import struct
import threading
import time

import pytest

from rotorstab.sweep import forkpool

pytestmark = pytest.mark.skipif(not forkpool.FORK_AVAILABLE, reason="needs a fork start")


def _torn_result(_: int) -> None:
    """A child killed while writing its result: half a message left in the pipe."""
    result_queue = multiprocessing.current_process()._args[1]  # (_process_worker's)
    # The length of a 1 MB message, and a few bytes of it; then the kill finds it here.
    os.write(result_queue._writer.fileno(), struct.pack("!i", 1 << 20) + b"torn")
    time.sleep(60)


def test_a_child_killed_halfway_through_its_result_does_not_hang_the_end():
    pool = forkpool.ForkPool(1)
    pool._executor.submit(_torn_result, 0)
    time.sleep(1.0)  # the child has written half its message; the manager reads it
    ended = threading.Thread(target=pool.terminate, daemon=True)
    ended.start()
    ended.join(timeout=20)
    # Before, the manager thread waited for the rest of the message for ever: terminate
    # took its 30 s join and the interpreter's exit hung on the thread.
    assert not ended.is_alive()
    manager = pool._executor._executor_manager_thread
    assert manager is None or not manager.is_alive()
