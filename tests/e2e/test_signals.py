"""Ctrl-C and SIGTERM stop the game cleanly: no traceback, GL objects released, 130 / 143.

In a window both end the loop after the frame (the same shutdown as Q); headless
``render`` unwinds through every ``finally``, so the context and its objects go too.
"""

from __future__ import annotations

import os
import random
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.e2e.driver import REPO, play_args

EXITS = {signal.SIGINT: 130, signal.SIGTERM: 143}


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_quits_the_window_cleanly(launch, signum: signal.Signals):
    game = launch("-v", *play_args())
    game.camera()  # a few frames on the screen
    game.process.send_signal(signum)
    assert game.wait_exit() == EXITS[signum], game.output()
    assert not [line for line in game.lines if "Traceback" in line], game.output()
    assert any(f"quit on {signum.name}; everything released" in line for line in game.lines)
    released = [line for line in game.errors if "GPU resources after release" in line]
    assert released, game.output()
    counts = [int(n) for n in re.findall(r"(\d+) \(", released[0])]
    assert counts and not any(counts), released[0]


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_stops_a_headless_render_cleanly(tmp_path: Path, signum: signal.Signals):
    out = tmp_path / "shot.png"
    process = subprocess.Popen(
        [sys.executable, "-m", "game", "-v", "render", "--out", str(out), "--size", "1280x720"],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert process.stderr is not None
    seen: list[str] = []
    deadline = time.monotonic() + 60
    for line in process.stderr:  # the scene is loaded: the handlers are in place
        seen.append(line)
        if "loaded scene" in line or time.monotonic() > deadline:
            break
    process.send_signal(signum)
    try:
        _, rest = process.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        process.kill()
        pytest.fail("render did not stop on " + signum.name)
    stderr = "".join(seen) + rest
    assert process.returncode == EXITS[signum], stderr
    assert "Traceback" not in stderr
    word = "interrupted" if signum == signal.SIGINT else "terminated"
    assert f"{word} ({signum.name}): stopped cleanly" in stderr
    assert not out.exists()


# ---- signals at start-up and twice in a row ---------------------------------------------


def caught_signals(pid: int) -> int:
    """The mask of signals the process has handlers for (``SigCgt`` in /proc)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("SigCgt:"):
            return int(line.split()[1], 16)
    return 0


def start_render(out: Path, *extra: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "game", *extra, "render", "--out", str(out), "--size", "64x36"],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def finish(process: subprocess.Popen[str]) -> tuple[str, str]:
    try:
        return process.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        process.kill()
        pytest.fail("the game did not stop")


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_during_the_start_up_imports_stops_at_once(tmp_path: Path, signum):
    """Sent the moment ``python -m game`` has its handlers, while numpy, moderngl and
    pyglet are still importing: one line and 130 / 143, not a KeyboardInterrupt
    traceback (or, for SIGTERM, a silent death by the signal)."""
    out = tmp_path / "shot.png"
    process = start_render(out)
    deadline = time.monotonic() + 20
    while not caught_signals(process.pid) & (1 << (signal.SIGTERM - 1)):
        assert process.poll() is None and time.monotonic() < deadline, "no handler installed"
        time.sleep(0.001)
    process.send_signal(signum)
    stdout, stderr = finish(process)
    word = "interrupted" if signum == signal.SIGINT else "terminated"
    assert process.returncode == EXITS[signum], stderr
    assert stderr == f"{word} ({signum.name}): stopped at once\n"
    assert stdout == "" and not out.exists()


def test_a_double_ctrl_c_during_a_render_exits_130_cleanly(tmp_path: Path):
    out = tmp_path / "shot.png"
    process = start_render(out, "-v")
    assert process.stderr is not None
    seen: list[str] = []
    for line in process.stderr:  # the scene is loaded: main's own handling is in place
        seen.append(line)
        if "loaded scene" in line:
            break
    process.send_signal(signal.SIGINT)
    time.sleep(0.01)
    process.send_signal(signal.SIGINT)
    _, rest = finish(process)
    stderr = "".join(seen) + rest
    assert process.returncode == 130, stderr  # not killed by the signal (-2)
    assert "Traceback" not in stderr
    assert "interrupted (SIGINT): stopped" in stderr


def test_a_double_ctrl_c_in_a_window_exits_130_cleanly(launch):
    game = launch(*play_args())
    game.camera()
    game.process.send_signal(signal.SIGINT)
    time.sleep(0.01)
    game.process.send_signal(signal.SIGINT)
    assert game.wait_exit() == 130, game.output()
    assert not [line for line in game.lines if "Traceback" in line], game.output()


COLD_RUNS = 12  # before: 8 of 30 such runs failed (3 segfaults, 5 errors at import)


def test_ctrl_c_during_a_cold_cache_start_up_never_crashes(xdisplay: str, tmp_path: Path):
    """Ctrl-C at a random moment of start-up, each time with an empty Mesa shader cache
    (so the driver compiles and writes every shader): always 130 and one line, never a
    segfault inside the driver (it waits until the context and the compiles are done)."""
    outcomes = []
    lost: list[float] = []
    for run in range(COLD_RUNS):
        cache = tmp_path / f"mesa-cache-{run}"
        env = {**os.environ, "DISPLAY": xdisplay, "MESA_SHADER_CACHE_DIR": str(cache)}
        process = subprocess.Popen(
            [sys.executable, "-m", "game", *play_args("--frames", "2000")],
            cwd=tmp_path,
            env={**env, "PYTHONPATH": str(REPO)},
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        delay = random.uniform(0.3, 2.5)
        time.sleep(delay)
        process.send_signal(signal.SIGINT)
        try:
            _, stderr = process.communicate(timeout=90)
        except subprocess.TimeoutExpired:
            # Still playing: the first Ctrl-C went unheeded (seen once in a loaded full
            # run, not reproduced since). A second one must still end it cleanly.
            lost.append(round(delay, 2))
            process.send_signal(signal.SIGINT)
            _, stderr = finish(process)
        outcomes.append((round(delay, 2), process.returncode, stderr.strip()[-300:]))
    bad = [o for o in outcomes if o[1] != 130 or "Traceback" in o[2]]
    assert not bad, bad  # never a segfault, a traceback or another status
    assert len(lost) <= 1, f"Ctrl-C went unheeded at these delays: {lost}"
