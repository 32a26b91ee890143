"""The ``rotorstab`` command line: a thin typer layer over :mod:`rotorstab.sweep`.

No numerics here. Each command parses its options, calls the library, and turns the
library's exceptions into exit codes at this edge:

- a :class:`~rotorstab.errors.RotorstabError` (bad case file, bad option, a sweep that
  cannot start) prints ``rotorstab: error: <message>`` on one line to stderr, exit 2;
- a file-system failure (:class:`OSError`: output folder not writable, disk full, ...)
  prints the same one-line form naming the file and what to do, exit 1; a sweep
  stopped by it keeps its journal, so the same command resumes once the cause is fixed;
- a sweep of more than 10⁶ points without ``--yes`` when stdin is not a terminal (or
  not confirmed at the prompt when it is) is refused before any work, exit 2;
- Ctrl-C prints how many points are saved in the journal and how to resume, exit 130;
- a failed expectation of the case (``expect:``) prints one line each, exit 1 (after
  every output is written); ``rotorstab diff`` exits 0 equal, 1 different, 2 not
  comparable;
- usage errors (unknown option, missing argument) are click's, exit 2.

Modules, one job each:

* :mod:`~rotorstab.cli.typer_app` — the typer app, ``--version`` and ``-h/--help``.
* :mod:`~rotorstab.cli.edge` — exit codes, one-line errors, interruptions, :func:`main`.
* :mod:`~rotorstab.cli.options` — option values parsed and checked.
* :mod:`~rotorstab.cli.sweep_command` — ``rotorstab sweep``.
* :mod:`~rotorstab.cli.compare_command` — ``rotorstab compare``.
* :mod:`~rotorstab.cli.small_commands` — ``rotorstab diff``, ``frequencies``, ``onset``.

The names below are re-exported so that ``rotorstab.cli.<name>`` still finds them; a
test that patches a name must patch the module that defines it (the one listed above).
"""

from __future__ import annotations

from rotorstab.cli.edge import EXIT_ERROR as EXIT_ERROR
from rotorstab.cli.edge import EXIT_FAILED as EXIT_FAILED
from rotorstab.cli.edge import EXIT_INTERRUPTED as EXIT_INTERRUPTED
from rotorstab.cli.edge import EXIT_OS_ERROR as EXIT_OS_ERROR
from rotorstab.cli.edge import main
from rotorstab.cli.options import max_workers as max_workers
from rotorstab.cli.typer_app import FLAG as FLAG
from rotorstab.cli.typer_app import METHOD_NAMES as METHOD_NAMES
from rotorstab.cli.typer_app import HelpFlag as HelpFlag
from rotorstab.cli.typer_app import app

# isort: off
# The commands register on `app` as they are imported: this order is their order in
# `rotorstab --help`.
from rotorstab.cli.sweep_command import sweep as sweep
from rotorstab.cli.compare_command import COMPARE_OUT as COMPARE_OUT
from rotorstab.cli.compare_command import compare as compare
from rotorstab.cli.small_commands import diff as diff
from rotorstab.cli.small_commands import frequencies as frequencies
from rotorstab.cli.small_commands import onset as onset
# isort: on

__all__ = ["app", "main"]
