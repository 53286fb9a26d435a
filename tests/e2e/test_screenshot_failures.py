"""F12 where the screenshot cannot be written: the game plays on.

The real game in a real window under Xvfb, F12 pressed through xdotool, with
``screenshots/`` a file, on a process file-size limit (EFBIG, what a full quota gives) and
read-only. Each failure is one log line and a red banner line naming the path and the
reason; the game keeps drawing, leaves no cut-off PNG, and the next F12 that can be
written is saved and takes the banner line away.
"""

from __future__ import annotations

import resource
from pathlib import Path

import numpy as np
import pytest

from tests.e2e.driver import Game, play_args
from tools.hostile_files import CannotArrange, read_only_folder


def red_share(pixels: np.ndarray) -> float:
    """How much of the bottom third is the error banner's red."""
    bottom = pixels[-pixels.shape[0] // 3 :].astype(int)
    return float(((bottom[..., 0] > 140) & (bottom[..., 1] < 60) & (bottom[..., 2] < 60)).mean())


def press_f12_and_fail(game: Game, path: Path, reason: str) -> None:
    """F12 fails with one line naming ``path`` and ``reason``; the game draws on, the
    banner showing it."""
    game.camera()
    plain = red_share(game.grab())
    mark = len(game.lines)
    game.key("F12")
    index, _ = game.wait_for(r"screenshot failed", after=mark)
    line = game.lines[index]
    assert f"{path}" in line and reason in line, line
    game.camera()  # later frames come: the game plays on
    assert game.process.poll() is None
    assert red_share(game.grab()) > plain + 0.01, "the banner shows the failure"
    assert not [line for line in game.lines if "Traceback" in line], game.output()
    failures = [line for line in game.lines[mark:] if "screenshot failed" in line]
    assert len(failures) == 1, failures


def press_f12_and_save(game: Game) -> Path:
    mark = len(game.lines)
    game.key("F12")
    _, found = game.wait_for(r"screenshot saved to (\S+)", after=mark)
    game.wait_for(r"screenshot works again", after=mark)
    return Path(found.group(1))


def quit_cleanly(game: Game) -> None:
    game.key("q")
    assert game.wait_exit() == 0, game.output()


def test_a_file_named_screenshots_is_a_banner_line(launch, tmp_path: Path):
    folder = tmp_path / "screenshots"
    folder.write_text("not a folder\n")
    game = launch(*play_args())
    game.pause()
    press_f12_and_fail(game, folder, "a file has that name, not a folder")
    folder.unlink()
    assert press_f12_and_save(game).parent == folder.resolve()
    quit_cleanly(game)


def test_a_screenshot_past_the_file_size_limit_leaves_no_cut_off_png(launch, tmp_path: Path):
    folder = tmp_path / "screenshots"
    game = launch(*play_args())
    game.pause()
    _, hard = resource.prlimit(game.process.pid, resource.RLIMIT_FSIZE)
    resource.prlimit(game.process.pid, resource.RLIMIT_FSIZE, (4096, hard))
    press_f12_and_fail(game, folder, "cannot write: File too large")
    assert list(folder.iterdir()) == [], "no partial file and no temporary left behind"
    resource.prlimit(game.process.pid, resource.RLIMIT_FSIZE, (hard, hard))
    saved = press_f12_and_save(game)
    assert [p.name for p in folder.iterdir()] == [saved.name]
    quit_cleanly(game)


def test_a_read_only_screenshots_folder_is_a_banner_line(launch, tmp_path: Path):
    folder = tmp_path / "screenshots"
    game = launch(*play_args())
    game.pause()
    try:
        with read_only_folder(folder):
            press_f12_and_fail(game, folder, "cannot write: ")
            assert list(folder.iterdir()) == []
    except CannotArrange as exc:
        game.stop()
        pytest.skip(str(exc))
    press_f12_and_save(game)
    quit_cleanly(game)
