"""An input script through a real window under Xvfb: the same frames as with no window.

The window's own event loop runs (pyglet, the window's framebuffer, presenting, swaps);
the script's events reach the same controls a keyboard does, at the same fixed step.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
from PIL import Image

REPO = Path(__file__).resolve().parents[2]
SCRIPT = """
fps = 30
[[events]]
at = 0.0
key = "w"
[[events]]
at = 0.3
key = "a"
state = "tap"
"""


def play(display: str | None, tmp: Path, shot: Path) -> subprocess.CompletedProcess:
    script = tmp / "script.toml"
    script.write_text(SCRIPT, encoding="utf-8")
    env = dict(os.environ)
    env.pop("DISPLAY", None)
    if display is not None:
        env["DISPLAY"] = display
    return subprocess.run(
        [sys.executable, "-m", "game", "play", "--size", "256x144", "--no-hot-reload",
         "--input-script", str(script), "--frames", "20", "--screenshot-at", f"20:{shot}"],
        cwd=REPO, capture_output=True, text=True, timeout=180, env=env,
    )  # fmt: skip


def test_a_script_in_a_window_draws_what_it_draws_headless(xdisplay: str, tmp_path: Path):
    windowed, headless = tmp_path / "window.png", tmp_path / "headless.png"
    run = play(xdisplay, tmp_path, windowed)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "first frame 256x144" in run.stdout
    run = play(None, tmp_path, headless)
    assert run.returncode == 0, run.stdout + run.stderr
    a, b = (np.asarray(Image.open(p).convert("RGB")).astype(int) for p in (windowed, headless))
    assert a.shape == b.shape and np.abs(a - b).mean() < 0.5
