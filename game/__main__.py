"""``python -m game``: see :mod:`game.cli`.

Ctrl-C and SIGTERM are handled before anything heavy is imported: numpy, moderngl and
pyglet take a noticeable part of a second to import, and a Ctrl-C then printed a
``KeyboardInterrupt`` traceback (SIGTERM killed the game silently). Until
:func:`game.cli.main` runs, and again once it has returned, nothing needs releasing, so
either signal stops the game at once with one line and exit 130 or 143; while ``main``
runs, its own handling applies (a clean shutdown that releases every GL object).
"""

import atexit
import sys

from game.signals import ignore_interrupts, stop_at_once_on_signals

stop_at_once_on_signals()

from game.cli import main  # noqa: E402  (after the handlers, on purpose)

status = main()
stop_at_once_on_signals()  # exiting: a second signal has nothing left to wait for
atexit.register(ignore_interrupts)  # atexit runs before the interpreter resets handlers
sys.exit(status)
