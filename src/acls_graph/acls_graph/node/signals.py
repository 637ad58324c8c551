"""Stop signals taken between spins, never as an exception raised in the middle of a callback.

Python runs a signal's handler in the main thread between two bytecodes, so the
default SIGINT handler raises KeyboardInterrupt wherever that thread is: inside a
recorder's callback half way through adding a record to an MCAP chunk, the file
that its `finish()` then closes can hold a chunk no reader decodes (the likely
cause of one such file in a score of interrupted runs). Inside `deferred()`, SIGINT and SIGTERM are only
noted; `acls_graph.node.runtime.spin_until` returns once one is, and the block
raises KeyboardInterrupt for a SIGINT as it ends, where the caller's clean-up can
run on consistent state. The handler is installed explicitly, so a process that
inherited SIGINT ignored (a shell's background job) is still stopped by it.
"""
from __future__ import annotations

import contextlib
import signal

_noted: list[int] = []      # signals noted inside deferred(), process-wide as signal dispositions are


def noted() -> bool:
    """A stop signal came inside the current deferred() block."""
    return bool(_noted)


@contextlib.contextmanager
def deferred(*signums: int):
    """Note `signums` (default SIGINT and SIGTERM) while the block runs; at its end restore the previous
    handlers and raise KeyboardInterrupt if a SIGINT came (a SIGTERM only ends the spin: the caller leaves)."""
    signums = signums or (signal.SIGINT, signal.SIGTERM)
    previous = {signum: signal.signal(signum, lambda number, frame: _noted.append(number)) for signum in signums}
    try:
        yield
    finally:
        for signum, handler in previous.items():
            # an inherited SIG_IGN for SIGINT is not given back: a second Ctrl-C cuts the clean-up short
            ignored_sigint = signum == signal.SIGINT and handler in (signal.SIG_IGN, None)
            signal.signal(signum, signal.default_int_handler if ignored_sigint else handler)
        came, _noted[:] = list(_noted), []
    if signal.SIGINT in came:
        raise KeyboardInterrupt
