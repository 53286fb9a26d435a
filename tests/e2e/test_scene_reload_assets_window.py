"""Saving a scene that names an asset which exists but does not load, while ``play --scene``
runs in the real window: the game keeps drawing the running scene, one log line and the
red banner name the file and the problem, and a fixed save brings the new scene in.

The bad files are the headless test's (``tests/gl/test_scene_reload_assets.py``): a PNG
over the decode budget, a truncated PNG, a sky folder whose faces do not match, a
heightmap of 1000 bytes, a model whose image does not decode.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from tests.gl.test_scene_reload_assets import CASES, LEVEL, WHERE


def red_banner(pixels: np.ndarray) -> float:
    bottom = pixels[-pixels.shape[0] // 5 :].astype(int)
    return float(((bottom[..., 0] > 140) & (bottom[..., 1] < 60) & (bottom[..., 2] < 60)).mean())


def test_saves_naming_assets_that_do_not_load_keep_the_game_running(launch, tmp_path: Path):
    level = tmp_path / "level.toml"
    level.write_text(LEVEL)
    for make, *_ in CASES.values():
        make(tmp_path)
    game = launch("play", "--size", "320x180", "--no-vsync", "--scene", str(level))
    game.wait_for(r"^tarn: scene hot reload on")
    game.camera()  # the first key puts the help away
    for case, (_, bad, _, words) in CASES.items():
        mark = len(game.lines)
        level.write_text(bad)
        index, _ = game.wait_for(rf"^ERROR {re.escape(str(level))}", after=mark)
        line = game.lines[index]
        assert f"{WHERE[case]}: " in line and words in line, line
        assert line.endswith("(kept the running scene)"), game.output()
        game.camera()  # frames go on
        assert game.process.poll() is None, game.output()
        assert red_banner(game.grab()) > 0.05, f"no red error banner for {case}"
        errors = [n for n in game.lines[mark:] if n.startswith("ERROR")]
        assert errors == [line], game.output()  # one line for the save

    _, _, good, _ = CASES["texture-truncated"]
    mark = len(game.lines)
    level.write_text(good)
    fixed = r"^INFO reloaded scene level\.toml: 1 added, .*\(the error is fixed\)"
    game.wait_for(fixed, after=mark)
    game.camera()
    assert red_banner(game.grab()) < 0.01, "the banner stays after the fix"
    assert not [line for line in game.lines if "Traceback" in line], game.output()
    game.key("q")
    assert game.wait_exit() == 0, game.output()
