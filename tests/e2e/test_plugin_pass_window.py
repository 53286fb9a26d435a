"""A plugin's pass that raises in a real window: switched off, named on the banner, and
the game plays on (it used to end play before the first frame with
``error: unexpected RuntimeError: pass exploded``, naming neither pass nor plugin)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tests.support.plugin_site import exploding_pass_plugin


def red_share(pixels: np.ndarray) -> float:
    bottom = pixels[-pixels.shape[0] // 3 :].astype(int)
    return float(((bottom[..., 0] > 140) & (bottom[..., 1] < 60) & (bottom[..., 2] < 60)).mean())


def test_a_plugin_pass_that_raises_is_switched_off_and_play_goes_on(launch, tmp_path: Path):
    # ``python -m game`` puts its current folder first on the path: the plugin is there
    plugin, name, scene = exploding_pass_plugin(tmp_path)
    game = launch("play", "--size", "320x180", "--no-vsync", "--scene", str(scene))
    index, _ = game.wait_for(rf"render pass '{name}' \(plugin {plugin}\) failed and is switched")
    assert game.lines[index].endswith(": RuntimeError: pass exploded"), game.lines[index]
    game.camera()  # frames go on
    assert game.process.poll() is None
    assert red_share(game.grab()) > 0.01, "the banner names the pass"
    assert len([line for line in game.lines if name in line]) == 1, game.output()
    assert not [line for line in game.lines if "Traceback" in line], game.output()
    game.key("q")
    assert game.wait_exit() == 0, game.output()
