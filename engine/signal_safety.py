"""Hold Ctrl-C and SIGTERM back while the GL driver builds things; deliver them after.

A signal that lands while Mesa creates a context or compiles shaders with a cold shader
cache can crash it (a segfault in 3 of 30 start-ups interrupted at random here, inside
moderngl's program creation). Inside :func:`signals_deferred` the signals are blocked:
one that arrives waits, and is delivered the moment the block ends, when Python's
handler runs at a safe point (KeyboardInterrupt after the GL call, not inside it).
Threads the driver starts meanwhile inherit the block and keep it, so later signals go
to the main thread, never into a driver thread.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager

DEFERRED = frozenset({signal.SIGINT, signal.SIGTERM})


@contextmanager
def signals_deferred() -> Iterator[None]:
    """Block SIGINT and SIGTERM in this thread for the block; pending ones fire after."""
    previous: set[int | signal.Signals] | None = None
    try:  # inside the try: a handler raising right after the block must still undo it
        previous = signal.pthread_sigmask(signal.SIG_BLOCK, DEFERRED)
        yield
    finally:
        if previous is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, previous)
