"""The rest of the controls in a real window: strafe, rise and sink, Shift, the wheel,
number keys, F1 and P. (W, the mouse, F3, F12, resize, Q and Esc: test_play.py.)"""

from __future__ import annotations

import time

import numpy as np

from engine import math3d
from tests.e2e.driver import Game, mean_abs_diff, play_args


def moved(game: Game, *keys: str, seconds: float = 0.7) -> np.ndarray:
    """Hold ``keys`` together for ``seconds``; return how far the camera went."""
    before = game.camera().position
    for key in keys:
        game.xdotool("keydown", key)
    try:
        time.sleep(seconds)
    finally:
        for key in reversed(keys):
            game.xdotool("keyup", key)
    return game.camera().position - before


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def test_strafe_rise_sink_shift_and_wheel(launch):
    game = launch(*play_args())
    game.click()
    game.pause()
    cam = game.camera()
    assert (cam.yaw, cam.pitch) == (0.0, 0.0)
    right = math3d.right_vector(cam.yaw)

    assert np.dot(unit(moved(game, "d")), right) > 0.999
    assert np.dot(unit(moved(game, "a")), right) < -0.999
    assert unit(moved(game, "space"))[1] > 0.999
    assert unit(moved(game, "c"))[1] < -0.999

    walk = np.linalg.norm(moved(game, "w", seconds=1.0))
    run = np.linalg.norm(moved(game, "shift", "w", seconds=1.0))
    assert run > 2.5 * walk, (walk, run)  # Shift is 4x; timing jitter costs a little

    for _ in range(3):  # three notches up: 1.25 ** 3 = 1.95 times the speed
        game.xdotool("click", "4")
    faster = np.linalg.norm(moved(game, "w", seconds=1.0))
    assert faster > 1.4 * walk, (walk, faster)


def test_number_keys_toggle_passes_and_f1_shows_help(launch):
    game = launch(*play_args())
    game.click()
    game.pause()
    game.camera()
    plain = game.grab()
    assert plain[:10].mean() > 60, "the sky fills the top of the default view"

    # Keys follow the drawing order: 1 the sun's shadow maps and 2 the lakes' mirrored
    # view (offscreen, drawn first), 3 the opaque terrain, 4 the sky behind it.
    mark = len(game.lines)
    game.key("4")
    game.wait_for(r"pass 4 skybox off", after=mark)
    game.camera()
    no_sky = game.grab()
    assert no_sky[:10].mean() < 5, "with the sky pass off the background is black"
    mark = len(game.lines)
    game.key("4")
    game.wait_for(r"pass 4 skybox on", after=mark)
    game.camera()
    np.testing.assert_array_equal(game.grab(), plain)

    game.key("F1")
    game.camera()
    helped = game.grab()
    changed = np.abs(helped.astype(int) - plain.astype(int)).sum(axis=2) > 0
    h, w = changed.shape
    assert changed[: h // 2, : w // 2].mean() > 0.3, "the help box at the top left"
    # (On a 480 x 270 window the box, one line a control, now reaches down to the bottom
    # and across to x = 430: the strip right of it stays the picture.)
    assert not changed[h - 10 :, w - w // 16 :].any(), "the rest stays the picture"


def test_p_pauses_and_resumes_the_water(launch):
    # Looking down onto the demo's widest lake (cell row 125, column 211).
    game = launch(*play_args("--camera-pos", "3376,500,2000", "--pitch", "-89"))
    game.click()
    game.pause()
    game.camera()
    first = game.grab()
    time.sleep(1.5)
    game.camera()
    np.testing.assert_array_equal(game.grab(), first)  # paused: the water stands still

    mark = len(game.lines)
    game.key("p")
    game.wait_for(r"time running", after=mark)
    time.sleep(2.5)
    game.camera()
    flowing = game.grab()
    assert mean_abs_diff(flowing, first) > 0.3, "the water moved"
