"""Writes through the command line that cannot happen: ``render --out`` past a file-size
limit, on a full disk, into a read-only folder, and ``play`` with no display writing
``tarn-demo.png`` into a read-only current folder. Each exits 1 with one line naming the
file and the reason, no traceback, and any old picture at that path is kept whole.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from tests.conftest import REPO
from tools.hostile_files import CannotArrange, full_disk, limit_file_size, read_only_folder

OLD = b"the picture from yesterday\n"
SIZE = "320x180"  # its PNG is tens of KiB: past the small limits below


def run_game(
    *args: str, cwd: Path = REPO, preexec: Callable[[], None] | None = None, display: bool = True
) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    if not display:
        env = {k: v for k, v in env.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    return subprocess.run(
        [sys.executable, "-m", "game", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        preexec_fn=preexec,
    )


def one_error(result: subprocess.CompletedProcess[str]) -> str:
    """The one line on stderr, once the run exited 1 without a traceback."""
    assert result.returncode == 1, result.stdout + result.stderr
    assert "Traceback" not in result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    return lines[0]


def test_render_past_a_file_size_limit_keeps_the_old_png(tmp_path: Path):
    out = tmp_path / "shot.png"
    out.write_bytes(OLD)
    result = run_game("render", "--out", str(out), "--size", SIZE, preexec=limit_file_size(4096))
    assert one_error(result) == f"error: --out {out}: cannot write the image (File too large)"
    assert out.read_bytes() == OLD
    assert sorted(p.name for p in tmp_path.iterdir()) == ["shot.png"]


def test_render_on_a_full_disk_keeps_the_old_png(tmp_path: Path):
    try:
        with full_disk(tmp_path / "disk", kib=16) as disk:
            out = disk / "shot.png"
            out.write_bytes(OLD)
            result = run_game("render", "--out", str(out), "--size", SIZE)
            line = one_error(result)
            assert line == f"error: --out {out}: cannot write the image (No space left on device)"
            assert out.read_bytes() == OLD
            assert [p.name for p in disk.iterdir()] == ["shot.png"]
    except CannotArrange as exc:
        pytest.skip(str(exc))


def test_render_into_a_read_only_folder_keeps_the_old_png(tmp_path: Path):
    out = tmp_path / "ro" / "shot.png"
    out.parent.mkdir()
    out.write_bytes(OLD)
    try:
        with read_only_folder(out.parent):
            line = one_error(run_game("render", "--out", str(out), "--size", SIZE))
    except CannotArrange as exc:
        pytest.skip(str(exc))
    assert line.startswith(f"error: --out {out}: cannot write the image (")
    assert line.endswith(("(Read-only file system)", "(Permission denied)")), line
    assert out.read_bytes() == OLD


def test_play_without_a_display_in_a_read_only_folder_is_one_clear_error(tmp_path: Path):
    try:
        with read_only_folder(tmp_path / "here") as here:
            result = run_game("play", "--size", SIZE, cwd=here, display=False)
    except CannotArrange as exc:
        pytest.skip(str(exc))
    assert "no display" in result.stdout
    line = one_error(result)
    written = here / "tarn-demo.png"
    assert line.startswith(f"error: {written}: cannot write: "), line
    assert line.endswith(("Read-only file system", "Permission denied")), line
    assert list(here.iterdir()) == []
