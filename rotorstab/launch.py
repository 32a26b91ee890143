"""The ``rotorstab`` command's entry point, and ``python -m rotorstab``'s.

A Ctrl-C while the tool still imports (its first tenth of a second or so) ended it
with a traceback, killed by SIGINT; here that exits 130 with one line too, as a Ctrl-C
does later (:data:`rotorstab.cli.edge.EXIT_INTERRUPTED`). This module imports nothing heavy:
the window it cannot cover is the interpreter's own start.
"""

from __future__ import annotations

import sys

from rotorstab.errors import (
    forget_handled_interrupt,
    from_ctrl_c,
    install_interrupt_handlers,
    interrupt_reported,
    raise_if_interrupted,
)

__all__ = ["main"]


def main() -> None:
    """Import the command-line tool and run it (see :func:`rotorstab.cli.main`)."""
    install_interrupt_handlers()  # SIGTERM takes the Ctrl-C path here too
    try:
        from rotorstab.cli import main as cli_main

        raise_if_interrupted()  # one dropped while importing (as unraisable)
    except (KeyboardInterrupt, RuntimeError) as error:
        if not from_ctrl_c(error):
            raise
        sys.stderr.write("rotorstab: interrupted\n")
        interrupt_reported()
        forget_handled_interrupt()
        sys.exit(130)
    cli_main()
