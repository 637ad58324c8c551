"""Stop signals taken between spins, never as an exception raised in the middle of a callback; and a node
process that goes with the launcher that started it.

Python runs a signal's handler in the main thread between two bytecodes, so the
default SIGINT handler raises KeyboardInterrupt wherever that thread is: inside a
recorder's callback half way through adding a record to an MCAP chunk, the file
that its `finish()` then closes can hold a chunk no reader decodes (the likely
cause of one such file in a score of interrupted runs). Inside `deferred()`, the
stop signals (SIGINT, SIGTERM and SIGHUP: Ctrl-C, what `timeout`, systemd, a CI
cancel or `docker stop` send, and a closed terminal) are only noted;
`acls_graph.node.runtime.spin_until` returns once one is, and the block raises
`Stopped` (a KeyboardInterrupt carrying the signal) as it ends, where the
caller's clean-up can run on consistent state. The handlers are installed
explicitly, so a process that inherited SIGINT ignored (a shell's background
job) is still stopped by it. Outside a spin, `install()` makes the same signals
raise `Stopped` at once (the launcher's start-up and report).

A node process the launcher started (LAUNCHER_PID in its environment) asks the
kernel for a signal when its parent dies (`die_with_launcher`: Linux's
PR_SET_PDEATHSIG; SIGKILL, or SIGTERM for the recorder, which finishes its file
first), so that a launcher killed outright (SIGKILL, the OOM killer) leaves no
node behind; `orphaned()` tells such a node, between spins, that its launcher
is gone (also where the parent-death signal is not available).
"""
from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import math
import os
import signal
import threading

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
LAUNCHER_PID = "ACLS_LAUNCHER_PID"     # environment variable: the pid of the launcher that started this node
_PR_SET_PDEATHSIG = 1                  # linux/prctl.h

_noted: list[int] = []      # signals noted inside deferred(), process-wide as signal dispositions are


class Stopped(KeyboardInterrupt):
    """A stop signal came; `signum` is its number, `exit_code` the shell's convention for it (128 + signum)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)

    @property
    def name(self) -> str:
        return signal.Signals(self.signum).name

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


def noted() -> bool:
    """A stop signal came inside the current deferred() block."""
    return bool(_noted)


def _raise_stopped(signum, frame) -> None:
    raise Stopped(signum)


def install(*signums: int) -> None:
    """Make `signums` (default the stop signals) raise Stopped where the main thread is: for phases outside a
    spin, which a signal may cut anywhere (nothing is being written there)."""
    for signum in signums or STOP_SIGNALS:
        signal.signal(signum, _raise_stopped)


@contextlib.contextmanager
def deferred(*signums: int):
    """Note `signums` (default the stop signals) while the block runs; at its end restore the previous handlers
    and raise Stopped for the first that came."""
    if threading.current_thread() is not threading.main_thread():
        yield           # signals reach the main thread only (a landing flown in a Dask worker's thread)
        return
    signums = signums or STOP_SIGNALS
    previous = {signum: signal.signal(signum, lambda number, frame: _noted.append(number)) for signum in signums}
    try:
        yield
    finally:
        for signum, handler in previous.items():
            # an inherited SIG_IGN for SIGINT is not given back: a second Ctrl-C cuts the clean-up short
            ignored_sigint = signum == signal.SIGINT and handler in (signal.SIG_IGN, None)
            signal.signal(signum, signal.default_int_handler if ignored_sigint else
                          signal.SIG_DFL if handler is None else handler)
        came, _noted[:] = list(_noted), []
    if came:
        raise Stopped(came[0])


def die_with_launcher(finish_first: bool = False) -> None:
    """In a node process started by the launcher: a signal when the launcher dies (Linux; elsewhere `orphaned()`
    is checked between spins), and exit at once if it already has. SIGKILL for a node with nothing to keep (its
    graph is going): gone at once whatever it is doing, on any load; SIGTERM for one that must `finish_first`
    (the recorder its file)."""
    signum = signal.SIGTERM if finish_first else signal.SIGKILL
    if os.environ.get(LAUNCHER_PID) is None:
        return
    libc_name = ctypes.util.find_library("c")
    if libc_name is not None:
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(libc_name, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signum), 0, 0, 0)
    if orphaned():      # gone before the request was made: no signal will come
        raise SystemExit(f"the launcher (pid {os.environ[LAUNCHER_PID]}) is gone")


def exit_if_orphaned() -> None:
    """In a node whose launcher is gone, once its own clean-up is done (the recorder's file finished): exit at
    once, skipping the context's shutdown and the interpreter's teardown (seconds on a loaded machine), so that
    no node outlives its launcher by more than a second or two. Exit code 143, as for the SIGTERM it got."""
    if orphaned():
        import sys

        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        os._exit(128 + int(signal.SIGTERM))


def end_within(seconds: float) -> None:
    """From now on this process ends within `seconds` (rounded up) whatever it is doing: the kernel's SIGALRM,
    whose default action ends the process. For the last stretch of a node's life, once what matters is done or
    bounded (a node's flush, the recorder's file): the middleware's teardown and the interpreter's can hang or
    crawl after a peer was killed or on a loaded machine, and a signal delivered by the kernel needs neither the
    GIL nor a Python thread to end it. Exit status -14 (SIGALRM) tells such an end in the launcher's view."""
    signal.signal(signal.SIGALRM, signal.SIG_DFL)
    signal.alarm(max(1, math.ceil(seconds)))


def orphaned() -> bool:
    """This node was started by a launcher that is gone (its parent is no longer that pid)."""
    pid = os.environ.get(LAUNCHER_PID)
    return pid is not None and pid.isdigit() and os.getppid() != int(pid)
