"""Drive ``python -m game play`` in a real window: our own Xvfb, xdotool, screen grabs.

Each test starts the game as a subprocess on the session's X server and talks to it the
way a player does (xdotool keys and mouse motion). The game says what it did on stdout
(``tarn: ...`` lines); F10 makes it print the camera, which doubles as a frame barrier:
the line for a second F10 comes from a later frame than the first, so by then the frame
that handled the first one is on the screen.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.e2e.driver import Game
from tools.xvfb import start_xvfb, stop_xvfb


def _missing(tool: str, package: str) -> None:
    message = f"{tool} is not installed (Debian: apt-get install -y {package})"
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(message)  # CI installs it: its absence is a broken CI, not a skip
    pytest.skip(message)


@pytest.fixture(scope="session")
def xdisplay() -> Iterator[str]:
    """Our own Xvfb on a free display when Xvfb exists; else the session's ``DISPLAY``.

    A private server means no window manager moves or decorates the window, and no other
    window covers the part of the screen a test grabs.
    """
    if shutil.which("xdotool") is None:
        _missing("xdotool", "xdotool")
    if shutil.which("Xvfb") is None:
        if os.environ.get("DISPLAY"):
            yield os.environ["DISPLAY"]
            return
        _missing("Xvfb", "xvfb")
    server = start_xvfb((1280, 800))
    try:
        yield server.display
    finally:
        stop_xvfb(server)


@pytest.fixture
def launch(xdisplay: str, tmp_path: Path):
    """``launch(*args)`` starts the game in ``tmp_path`` (its screenshots land there)."""
    games: list[Game] = []

    def start(*args: str, wait: bool = True) -> Game:
        game = Game(xdisplay, tmp_path, list(args))
        games.append(game)
        return game.start() if wait else game

    yield start
    for game in games:
        game.stop()
