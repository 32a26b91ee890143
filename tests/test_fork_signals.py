"""A Ctrl-C that lands while the sweep forks is not lost, and the exit status stays 130.

Both were seen in loops of interrupted sweeps: about 1 in 100 ran on to its end (exit 0)
after a Ctrl-C delivered during the easel's fork, and 2 in 60 ``python -m rotorstab``
runs interrupted during their imports ended killed by SIGINT (status -2) instead of 130.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from rotorstab.sweep import forkpool

# The pending Ctrl-C runs its handler at the next bytecode of this (main) thread: in an
# after-fork hook written in Python (the logging module registers one) it was raised
# inside the hook, printed as unraisable and lost. Blocking the signal did not stop it:
# the kernel gave it to another thread (here the one that sends it), whose C handler
# marked it for the main thread.
#
# Both scripts send the Ctrl-C 0.1 s in, while the parent is in a 0.3 s after-fork hook.
_DURING_A_FORK = """
import os, signal, threading, time
from rotorstab.sweep import forkpool

os.register_at_fork(after_in_parent=lambda: time.sleep(0.3))
threading.Thread(target=lambda: (time.sleep(0.1), os.kill(os.getpid(), signal.SIGINT))).start()
"""
LOST_IN_A_FORK_HOOK = (
    _DURING_A_FORK
    + """
try:
    with forkpool.signals_held():
        pid = os.fork()
        if pid == 0:
            os._exit(0)
    os.waitpid(pid, 0)
    time.sleep(0.5)
    print("lost")
except KeyboardInterrupt:
    print("caught")
"""
)
# The same Ctrl-C as the fork of fork_child ends: it reaches the caller, and the child
# (which would sleep for a minute) is gone by then.
INTERRUPTED_FORK_CHILD = (
    _DURING_A_FORK
    + """
forked = []
real_fork = os.fork
os.fork = lambda: forked.append(real_fork()) or forked[-1]
try:
    forkpool.fork_child(lambda: time.sleep(60))
    print("lost")
except KeyboardInterrupt:
    try:
        os.kill(forked[0], 0)
        print("child left")
    except ProcessLookupError:
        print("caught, no child")
"""
)


@pytest.mark.skipif(not forkpool.FORK_AVAILABLE, reason="needs a fork start")
@pytest.mark.parametrize(
    ("script", "expected"),
    [(LOST_IN_A_FORK_HOOK, "caught"), (INTERRUPTED_FORK_CHILD, "caught, no child")],
    ids=["signals_held", "fork_child"],
)
def test_a_ctrl_c_delivered_during_a_fork_reaches_the_code_after_it(script, expected):
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=60
    )
    assert done.stdout.strip() == expected, done.stderr
    assert "Exception ignored" not in done.stderr


def test_signals_held_puts_the_handlers_back():
    import signal

    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    with forkpool.signals_held():
        pass
    assert {s: signal.getsignal(s) for s in before} == before


# CPython notes a KeyboardInterrupt that leaves exec'd source as unhandled even when it
# is caught, and `python -m` then ends by killing itself with SIGINT. The CLI clears the
# note on its way out; the note itself is only visible through ctypes, on CPython 3.11.
HANDLED_IN_EXEC = """
import ctypes, sys
try:
    note = ctypes.c_int.in_dll(ctypes.pythonapi, "_Py_UnhandledKeyboardInterrupt")
except ValueError:
    print("no note"); sys.exit(0)
from rotorstab.errors import forget_handled_interrupt
try:
    exec("raise KeyboardInterrupt")
except KeyboardInterrupt:
    pass
before = note.value
forget_handled_interrupt()
print("note", before, note.value)
"""


def test_clearing_the_note_of_a_ctrl_c_handled_inside_exec():
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(HANDLED_IN_EXEC)],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    out = done.stdout.strip().splitlines()[-1]
    if out == "no note":
        pytest.skip("this Python keeps no such note where ctypes can see it")
    assert out == "note 1 0", done.stdout


@pytest.mark.parametrize("argv", [["--version"], ["sweep", "no-such-case.yaml"], ["bogus"]])
def test_every_way_out_of_the_cli_clears_it(monkeypatch, argv):
    from rotorstab.cli import edge

    calls = []
    # main() lives in rotorstab.cli.edge and looks the name up there.
    monkeypatch.setattr(edge, "forget_handled_interrupt", lambda: calls.append(1))
    with pytest.raises(SystemExit):
        edge.main(argv)
    assert calls == [1]


# A Ctrl-C while the command still imports (here: typer's import raises it).
INTERRUPTED_IMPORT = """
import sys

class Interrupting:
    def find_spec(self, name, path=None, target=None):
        if name == "typer":
            raise KeyboardInterrupt
        return None

sys.meta_path.insert(0, Interrupting())
from rotorstab.launch import main
main()
"""


def test_a_ctrl_c_while_the_command_imports_exits_130_with_one_line():
    done = subprocess.run(
        [sys.executable, "-c", INTERRUPTED_IMPORT], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 130, done.stderr
    assert done.stderr == "rotorstab: interrupted\n"


def _interrupt(path):
    raise KeyboardInterrupt


def _interrupt_making_a_class(path):
    try:
        raise KeyboardInterrupt
    except KeyboardInterrupt as interrupt:
        raise RuntimeError("Error calling __set_name__") from interrupt


@pytest.mark.parametrize("interrupted", [_interrupt, _interrupt_making_a_class])
def test_a_ctrl_c_while_the_case_is_read_exits_130_with_its_line(
    monkeypatch, capsys, tmp_path, interrupted
):
    # Outside a command's own handling (here while the case file is read), typer turns
    # a KeyboardInterrupt into exit status 130 without a word; and one raised while a
    # class is made arrives as a RuntimeError (below), which went out as a traceback.
    from rotorstab import cli
    from rotorstab.sweep import case as case_module

    monkeypatch.setattr(case_module, "load_case", interrupted)
    with pytest.raises(SystemExit) as exit:
        cli.main(["sweep", str(tmp_path / "case.yaml"), "-q"])
    assert exit.value.code == 130
    assert capsys.readouterr().err == "rotorstab: interrupted\n"


def test_a_ctrl_c_that_python_turns_into_a_runtime_error_is_an_interruption():
    # A KeyboardInterrupt while a dataclass is made (its fields' __set_name__, as the
    # sweep's modules import) reaches the caller as RuntimeError("Error calling
    # __set_name__ ..."), which went out as a traceback and exit 1.
    from rotorstab.errors import from_ctrl_c

    class Field:
        def __set_name__(self, owner, name):
            raise KeyboardInterrupt

    with pytest.raises(RuntimeError) as caught:
        type("Made", (), {"field": Field()})
    assert from_ctrl_c(caught.value)
    assert not from_ctrl_c(RuntimeError("a real error"))


def test_a_sigterm_while_the_command_imports_takes_the_same_path():
    code = INTERRUPTED_IMPORT.replace(
        "raise KeyboardInterrupt", "import os, signal, time; os.kill(os.getpid(), signal.SIGTERM)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 130, done.stderr
    assert done.stderr == "rotorstab: interrupted\n"
