"""The ``rotorstab`` command's entry point, and ``python -m rotorstab``'s.

A Ctrl-C while the tool still imports (its first tenth of a second or so) ended it
with a traceback, killed by SIGINT; here that exits 130 with one line too, as a Ctrl-C
does later (:data:`rotorstab.cli.EXIT_INTERRUPTED`). This module imports nothing heavy:
the window it cannot cover is the interpreter's own start.
"""

from __future__ import annotations

import sys

from rotorstab.errors import from_ctrl_c

__all__ = ["main"]


def main() -> None:
    """Import the command-line tool and run it (see :func:`rotorstab.cli.main`)."""
    try:
        from rotorstab.cli import main as cli_main
    except (KeyboardInterrupt, RuntimeError) as error:
        if not from_ctrl_c(error):
            raise
        sys.stderr.write("rotorstab: interrupted\n")
        exec("None", {})  # clears CPython's note of it: rotorstab.cli._forget_handled_interrupt
        sys.exit(130)
    cli_main()
