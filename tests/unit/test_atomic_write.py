"""Writes never destroy: a failed write keeps the old file whole and leaves nothing behind.

Through the one helper that screenshots, ``render --out``, the no-display still and scene
saves all write with, on real failures: a file-size limit (EFBIG), a full file system
(ENOSPC), a read-only folder, a file where the folder should be.
"""

from __future__ import annotations

import os
import resource
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import datetime
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from engine.atomic_write import save_image, write_atomically
from engine.errors import WriteError
from engine.screenshots import save_screenshot
from tools.hostile_files import CannotArrange, full_disk, read_only_folder

OLD = b"the old picture, whole\n"


def noise(size: int = 256) -> Image.Image:
    """A picture that does not compress: its PNG is about size * size * 3 bytes."""
    pixels = np.random.default_rng().integers(0, 256, (size, size, 3), dtype=np.uint8)
    return Image.fromarray(pixels)


@contextmanager
def file_size_limit(limit: int) -> Iterator[None]:
    """Files this process writes are capped at ``limit`` bytes (EFBIG past it)."""
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))


@contextmanager
def arranged(case):
    try:
        with case as folder:
            yield folder
    except CannotArrange as exc:
        pytest.skip(str(exc))


def leftovers(folder: Path, keep: set[str]) -> set[str]:
    return {p.name for p in folder.iterdir()} - keep


def test_a_new_file_gets_the_umask_mode_and_a_replaced_one_keeps_its_own(tmp_path: Path):
    fresh = save_image(noise(8), tmp_path / "new.png")
    umask = os.umask(0o022)
    os.umask(umask)
    assert fresh.stat().st_mode & 0o777 == 0o666 & ~umask
    old = tmp_path / "old.png"
    old.write_bytes(OLD)
    old.chmod(0o640)
    save_image(noise(8), old)
    assert old.stat().st_mode & 0o777 == 0o640
    assert Image.open(old).size == (8, 8)
    assert leftovers(tmp_path, {"new.png", "old.png"}) == set()


def test_past_a_file_size_limit_the_old_file_is_kept_whole(tmp_path: Path):
    target = tmp_path / "shot.png"
    target.write_bytes(OLD)
    with file_size_limit(64 * 1024), pytest.raises(WriteError) as caught:
        save_image(noise(), target)
    assert str(caught.value) == f"{target}: cannot write: File too large"
    assert target.read_bytes() == OLD
    assert leftovers(tmp_path, {"shot.png"}) == set()


def test_on_a_full_disk_the_old_file_is_kept_whole(tmp_path: Path):
    with arranged(full_disk(tmp_path / "disk", kib=64)) as disk:
        target = disk / "shot.png"
        target.write_bytes(OLD)
        with pytest.raises(WriteError) as caught:
            save_image(noise(), target)
        assert str(caught.value) == f"{target}: cannot write: No space left on device"
        assert target.read_bytes() == OLD
        assert leftovers(disk, {"shot.png"}) == set()


def test_in_a_read_only_folder_the_old_file_is_kept_whole(tmp_path: Path):
    folder = tmp_path / "ro"
    folder.mkdir()
    (folder / "shot.png").write_bytes(OLD)
    with arranged(read_only_folder(folder)):
        with pytest.raises(WriteError) as caught:
            save_image(noise(8), folder / "shot.png")
        assert str(caught.value).startswith(f"{folder / 'shot.png'}: cannot write: ")
        assert caught.value.reason in ("Read-only file system", "Permission denied")
    assert (folder / "shot.png").read_bytes() == OLD
    assert leftovers(folder, {"shot.png"}) == set()


def test_an_error_inside_the_write_removes_the_temporary_and_passes_through(tmp_path: Path):
    target = tmp_path / "out.bin"
    target.write_bytes(OLD)

    def broken(stream) -> None:
        stream.write(b"half")
        raise KeyError("an encoder's bug")

    with pytest.raises(KeyError):
        write_atomically(target, broken)
    assert target.read_bytes() == OLD
    assert leftovers(tmp_path, {"out.bin"}) == set()


def test_an_unknown_suffix_is_refused_before_anything_is_written(tmp_path: Path):
    with pytest.raises(WriteError, match=r"shot\.xyz: cannot write: unknown image format '\.xyz'"):
        save_image(noise(8), tmp_path / "shot.xyz")
    assert list(tmp_path.iterdir()) == []


def test_a_symbolic_link_is_followed_and_stays_a_link(tmp_path: Path):
    real = tmp_path / "real.png"
    real.write_bytes(OLD)
    link = tmp_path / "link.png"
    link.symlink_to(real)
    save_image(noise(8), link)
    assert link.is_symlink() and Image.open(real).size == (8, 8)


def test_a_screenshot_folder_that_is_a_file_is_named(tmp_path: Path):
    folder = tmp_path / "screenshots"
    folder.write_bytes(OLD)
    with pytest.raises(WriteError) as caught:
        save_screenshot(noise(8), folder, datetime(2026, 12, 20, 12, 0, 0))
    assert str(caught.value) == f"{folder}: cannot write: a file has that name, not a folder"
    assert folder.read_bytes() == OLD
