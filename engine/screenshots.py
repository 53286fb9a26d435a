"""Where screenshots go: timestamped PNGs that never overwrite one another.

Each is written atomically (:mod:`engine.atomic_write`): a full disk or an unwritable
folder is a :class:`~engine.errors.WriteError` naming the file, and leaves no cut-off PNG.
"""

from __future__ import annotations

from datetime import datetime
from pathlib import Path

from PIL import Image

from engine.atomic_write import save_image
from engine.errors import WriteError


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
    """Write ``image`` as the next free name in ``folder``; raises WriteError naming it.

    The error names the absolute path: the player did not choose the folder, so a
    relative name would not say where to look.
    """
    folder = folder.absolute()
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise WriteError(folder, "a file has that name, not a folder") from None
    except OSError as exc:  # a read-only parent
        raise WriteError(folder, exc.strerror or str(exc)) from None
    path = screenshot_path(folder, when or datetime.now())
    return save_image(image, path)
