"""Ctrl-C and SIGTERM where nothing needs releasing: stop at once, in one line.

Light on purpose (the standard library only): ``python -m game`` installs these before
its first heavy import, and :func:`game.cli.main` again once a first signal is being
handled, so a second one stops at once instead of breaking the shutdown.
"""

from __future__ import annotations

import os
import signal
import sys
from collections.abc import Callable
from types import FrameType

SIGNALS = (signal.SIGINT, signal.SIGTERM)
WORDS: dict[int, str] = {signal.SIGINT: "interrupted", signal.SIGTERM: "terminated"}

Handler = Callable[[int, FrameType | None], None]


def stop_at_once(signum: int, frame: FrameType | None) -> None:
    """Say which signal stopped the game, then exit 128 + its number, now."""
    for stream in (sys.stdout, sys.stderr):  # what was said before stays said
        try:
            stream.flush()
        except (OSError, ValueError, RuntimeError):  # closed, or a write interrupted
            pass
    name = signal.Signals(signum).name
    os.write(2, f"{WORDS.get(signum, 'stopped')} ({name}): stopped at once\n".encode())
    os._exit(128 + signum)


def stop_at_once_on_signals() -> dict[int, object]:
    """Make SIGINT and SIGTERM stop at once (main thread only); returns the old handlers."""
    previous: dict[int, object] = {}
    for signum in SIGNALS:
        try:
            previous[signum] = signal.signal(signum, stop_at_once)
        except ValueError:  # not the main thread: leave signals alone
            pass
    return previous


def ignore_interrupts() -> None:
    """For the interpreter's own teardown: Python resets its handlers to the default
    there, and a late Ctrl-C would kill the exiting game with a signal. SIGTERM keeps
    the default: a supervisor's SIGTERM still ends a teardown that hangs."""
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:
        pass
