"""Font files for HUD text: the system's sans font (through fontconfig) or a game's own file.

Kept apart from the glyph atlas so the scene loader can check a ``text.font`` file
without importing anything that draws.
"""

from __future__ import annotations

import logging
import shutil
import subprocess
from pathlib import Path

from PIL import ImageFont

from engine.errors import ResourceError

log = logging.getLogger(__name__)

Font = ImageFont.FreeTypeFont | ImageFont.ImageFont
# Tried by name when fontconfig is missing or finds nothing; Pillow searches the system
# font folders for these.
SANS_FONTS = ("DejaVuSans.ttf", "LiberationSans-Regular.ttf", "Arial.ttf", "Helvetica.ttc")
FONT_SUFFIXES = (".ttf", ".otf", ".ttc")


def system_font_path() -> str | None:
    """The file fontconfig picks for ``sans-serif``, or the first of SANS_FONTS Pillow finds.

    Slow (a subprocess): callers look it up once and keep it.
    """
    fc_match = shutil.which("fc-match")
    if fc_match is not None:
        try:
            found = subprocess.run(
                [fc_match, "-f", "%{file}", "sans-serif"],
                capture_output=True,
                text=True,
                timeout=5,
                check=False,
            ).stdout.strip()
        except (OSError, subprocess.SubprocessError) as exc:
            log.debug("fc-match failed: %s", exc)
            found = ""
        if found and Path(found).is_file():
            return found
    for name in SANS_FONTS:
        try:
            return str(ImageFont.truetype(name, 12).path)
        except OSError:
            continue
    return None


def open_font(path: str | None, size_px: int) -> Font:
    """The font at ``path`` (None: Pillow's built-in) at ``size_px`` pixels a line.

    Raises ResourceError naming the file when it is not a font FreeType can read.
    """
    if path is None:
        return ImageFont.load_default(size_px)
    try:
        return ImageFont.truetype(path, size_px)
    except OSError as exc:
        raise ResourceError(f"{path}: not a font file FreeType can read ({exc})") from None


def font_problem(path: Path) -> str | None:
    """Why ``path`` cannot be used as a HUD font (for the scene loader), or None."""
    if path.suffix.lower() not in FONT_SUFFIXES:
        return f"{path} is not a .ttf, .otf or .ttc file"
    try:
        open_font(str(path), 12)
    except ResourceError as exc:
        return str(exc)
    return None
