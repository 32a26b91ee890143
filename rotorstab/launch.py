"""The ``rotorstab`` command's entry point, and ``python -m rotorstab``'s.

A Ctrl-C while the tool still imports (its first tenth of a second or so) ended it
with a traceback, killed by SIGINT; here that exits 130 with one line too, as a Ctrl-C
does later (:data:`rotorstab.cli.EXIT_INTERRUPTED`). This module imports nothing heavy:
the window it cannot cover is the interpreter's own start.
"""

from __future__ import annotations

import signal
import sys
from typing import Any

from rotorstab.errors import forget_handled_interrupt, from_ctrl_c

__all__ = ["main"]


def main() -> None:
    """Import the command-line tool and run it (see :func:`rotorstab.cli.main`)."""
    # SIGTERM takes the Ctrl-C path here too (rotorstab.cli.main sets its own after).
    default = signal.getsignal(signal.SIGTERM) in (signal.SIG_DFL, None)
    if default:
        signal.signal(signal.SIGTERM, _terminated)
    try:
        from rotorstab.cli import main as cli_main
    except (KeyboardInterrupt, RuntimeError) as error:
        if not from_ctrl_c(error):
            raise
        sys.stderr.write("rotorstab: interrupted\n")
        forget_handled_interrupt()
        sys.exit(130)
    if default and signal.getsignal(signal.SIGTERM) is _terminated:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
    cli_main()


def _terminated(signum: int, frame: Any) -> None:
    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # once, as rotorstab.cli's
    raise KeyboardInterrupt
