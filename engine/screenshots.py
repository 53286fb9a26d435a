"""Where screenshots go: timestamped PNGs that never overwrite one another."""

from __future__ import annotations

from datetime import datetime
from pathlib import Path

from PIL import Image


def screenshot_path(folder: Path, when: datetime) -> Path:
    """``folder/tarn-YYYYmmdd-HHMMSS.png``, with ``-2``, ``-3``... if taken the same second."""
    stem = f"tarn-{when:%Y%m%d-%H%M%S}"
    path = folder / f"{stem}.png"
    number = 2
    while path.exists():
        path = folder / f"{stem}-{number}.png"
        number += 1
    return path


def save_screenshot(image: Image.Image, folder: Path, when: datetime | None = None) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = screenshot_path(folder, when or datetime.now())
    image.save(path)
    return path
