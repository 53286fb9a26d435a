"""The example game (examples/tarn-collector), played headless from input scripts, as a
game's own CI would: the score, the win screen, the same frames twice, and the demo
level untouched by the game's systems though its package is installed."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from tests.support.plugin_site import install_example

REPO = Path(__file__).resolve().parents[2]
EXAMPLE = REPO / "examples" / "tarn-collector"
SCENE = EXAMPLE / "scene.toml"
DRIVE = """
fps = 30
[[events]]
at = 0.0
key = "w"
"""


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("site")
    install_example(EXAMPLE, folder)
    return folder


def play(site: Path, tmp: Path, scene: Path, frames: int, *extra: str) -> str:
    script = tmp / "drive.toml"
    script.write_text(DRIVE, encoding="utf-8")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(site), str(REPO)]))
    env.pop("DISPLAY", None)  # headless, as CI
    done = subprocess.run(
        [sys.executable, "-m", "game", "play", "--size", "320x180", "--scene", str(scene),
         "--input-script", str(script), "--frames", str(frames), *extra],
        cwd=REPO, capture_output=True, text=True, timeout=300, env=env,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    assert "Traceback" not in done.stderr
    return done.stdout


def test_driving_ahead_collects_the_three_crates_in_line_and_the_hud_counts_them(
    site: Path, tmp_path: Path
):
    shots = [tmp_path / "a.png", tmp_path / "b.png"]
    outputs = [play(site, tmp_path, SCENE, 120, "--screenshot-at", f"120:{shot}") for shot in shots]
    scores = re.findall(r"tarn-collector: score (\d+), (\d+) left", outputs[0])
    assert scores == [("1", "11"), ("2", "10"), ("3", "9")]
    assert outputs[0].count("tarn-collector") == outputs[1].count("tarn-collector")
    first, second = (np.asarray(Image.open(s).convert("RGB")).astype(int) for s in shots)
    assert np.array_equal(first, second)  # the same script gives the same frame
    hud = first[12:50, 10:150]
    assert (hud.min(axis=2) > 245).sum() > 150  # white HUD text top left ("Crates 3")


def test_collecting_every_crate_shows_the_win_banner(site: Path, tmp_path: Path):
    text = SCENE.read_text(encoding="utf-8")
    head = text[: text.index('[[entities]]\nname = "crate-1"')]
    crates = "".join(
        f'[[entities]]\nname = "crate-{i}"\nprefab = "crate"\n'
        f"transform = {{ position = [2056.0, 200.0, {2880.0 - 12.0 * i}] }}\n\n"
        for i in range(1, 13)
    )
    scene = tmp_path / "line.toml"
    scene.write_text(head + crates, encoding="utf-8")
    shot = tmp_path / "won.png"
    out = play(site, tmp_path, scene, 90, "--screenshot-at", f"90:{shot}")
    assert "tarn-collector: score 12, 0 left" in out
    assert re.search(r"tarn-collector: won in \d+\.\d s", out)
    picture = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    middle = picture[70:110, 60:260]
    yellow = (middle[..., 0] > 200) & (middle[..., 1] > 180) & (middle[..., 2] < 120)
    assert yellow.sum() > 50  # the banner's yellow letters


def test_the_demo_level_runs_none_of_the_games_systems(site: Path, tmp_path: Path):
    demo = REPO / "game" / "levels" / "demo.toml"
    out = play(site, tmp_path, demo, 3)
    assert "tarn-collector" not in out and "drew 3 frames" in out
