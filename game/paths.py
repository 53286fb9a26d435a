"""Where the demo's assets and shaders live: the repository (or install) root."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ASSETS = ROOT / "assets"
SHADERS = ROOT / "shaders"
