"""Regenerate every picture the README and the docs show, deterministically.

Stills are rendered headless (EGL, llvmpipe renders the same image every time) at fixed
cameras and times, through the engine's public API: the demo level, the gallery, the F3
stats overlay, the red error banner, the debug views, models and reflections; the
architecture diagram is drawn with Pillow. ``tests/gl/test_screenshots.py`` renders them
again and checks the committed files are current, within the reference tolerance.

    python tools/make_screenshots.py [--out docs/images] [--only NAME,...]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image, ImageDraw

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from engine.render.text import load_font  # noqa: E402
from game import paths  # noqa: E402
from game.demo import CameraStart  # noqa: E402
from game.still import StillOptions, render_still  # noqa: E402
from tests.support import overlay_worlds  # noqa: E402
from tools.example_site import child_env  # noqa: E402

OUT = paths.ROOT / "docs" / "images"
SIZE = (800, 450)
DEMO = paths.ROOT / "game" / "levels" / "demo.toml"
GALLERY = paths.ROOT / "game" / "levels" / "gallery.toml"
SPHERES = paths.ROOT / "game" / "levels" / "spheres.toml"
START = CameraStart()  # the tutorial's start: the far edge, looking across


def still(scene: Path, **options: Any) -> StillOptions:
    """A picture as the game plays it (its water features on; MSAA off, as on llvmpipe)."""
    defaults: dict[str, Any] = {"size": SIZE, "time": 12.0, "msaa": 1}
    return StillOptions(scene=scene, **{**defaults, **options})


def camera(position: str, yaw: float, pitch: float, fov: float = 45.0) -> dict[str, Any]:
    x, y, z = (float(v) for v in position.split(","))
    return {"camera_changes": {"position": (x, y, z), "yaw": yaw, "pitch": pitch, "fov": fov}}


def sun_shadows(on: bool) -> Any:
    """An edit: the scene's sun with soft shadows (as on a GPU), or with none."""

    def edit(world: Any) -> None:
        from engine.components import Sun

        for _, sun in world.query_component(Sun):
            sun.shadows = on
            sun.shadow_filter = "soft"

    return edit


CLOSE = camera("1985,185,3975", -22.0, -14.0, 55.0)  # the gallery's props, near
HILLS = camera("2056,420,3900", 10.0, -14.0)  # the demo's hills over the lakes

STILLS: dict[str, StillOptions] = {
    "demo": still(DEMO, camera=START),
    "gallery": still(GALLERY, time=3.0),
    "help_overlay": still(DEMO, camera=START, overlays=True, edit=overlay_worlds.help_overlay),
    "stats_overlay": still(DEMO, camera=START, overlays=True, edit=overlay_worlds.stats_overlay),
    "error_banner": still(DEMO, camera=START, overlays=True, edit=overlay_worlds.error_banner),
    "models": still(
        GALLERY, size=(960, 540), time=2.0, **camera("1985,185,3975", -22.0, -14.0, 55.0)
    ),
    "reflections_lake": still(DEMO, time=30.0, msaa=4, **camera("3600,140,2300", 60.0, -4.0)),
    "reflections_probe": still(GALLERY, time=2.0, msaa=4, **camera("1820,330,3700", 10.0, -8.0)),
    "pbr_spheres": still(SPHERES, size=(800, 400), time=0.0),  # metal and roughness, pbr
}
STILLS.update(
    {
        "shadows_gallery": still(GALLERY, time=3.0, edit=sun_shadows(True), **CLOSE),
        "shadows_gallery_off": still(GALLERY, time=3.0, edit=sun_shadows(False), **CLOSE),
        "shadows_hills": still(DEMO, time=30.0, edit=sun_shadows(True), **HILLS),
        "shadows_hills_off": still(DEMO, time=30.0, edit=sun_shadows(False), **HILLS),
    }
)
for view in ("wireframe", "normals", "depth", "uv", "light_radii", "shadow_cascades"):
    STILLS[f"debug_{view}"] = still(GALLERY, size=(400, 225), time=3.0, debug_view=view)


# ---- the architecture diagram ---------------------------------------------------------

BOXES = (
    ("scene file", ("TOML: entities,", "prefabs, resources,", "the pass order")),
    ("entities", ("components: CPU", "data and resource", "keys; transforms", "in one store")),
    ("systems", ("esper processors", "on scene time:", "camera, water,", "models, plugins'")),
    ("render passes", ("by phase: offscreen,", "opaque, sky,", "transparent, post,", "overlay")),
    ("GPU", ("the ResourceManager", "owns every GL", "object, by key")),
)
NOTES = (
    "Data flows one way: nothing downstream writes upstream.",
    "The loader checks a scene against the schema derived from the component dataclasses;",
    "passes read components and resources, never change an entity; systems never draw.",
)


def diagram(size: tuple[int, int] = (1120, 270)) -> Image.Image:
    """The one-way data flow as boxes and arrows (Pillow; the overlays' monospace font)."""
    width, _ = size
    image = Image.new("RGB", size, (250, 250, 247))
    draw = ImageDraw.Draw(image)
    title, body = load_font(19), load_font(13)
    gap = 34
    box_w = (width - 40 - gap * (len(BOXES) - 1)) // len(BOXES)
    top, box_h = 24, 150
    colours = ((214, 232, 250), (224, 240, 214), (250, 236, 206), (240, 222, 246), (230, 230, 230))
    for i, ((name, lines), fill) in enumerate(zip(BOXES, colours, strict=True)):
        left = 20 + i * (box_w + gap)
        draw.rounded_rectangle((left, top, left + box_w, top + box_h), 12, fill, (60, 60, 60), 2)
        draw.text((left + 12, top + 12), name, (20, 20, 20), font=title)
        for j, line in enumerate(lines):
            draw.text((left + 12, top + 52 + 20 * j), line, (40, 40, 40), font=body)
        if i:
            y = top + box_h // 2
            x0, x1 = left - gap + 4, left - 4
            draw.line((x0, y, x1, y), (60, 60, 60), 3)
            draw.polygon(((x1, y), (x1 - 10, y - 6), (x1 - 10, y + 6)), (60, 60, 60))
    for j, line in enumerate(NOTES):
        shade = (50, 50, 50) if j == 0 else (100, 100, 100)
        draw.text((20, top + box_h + 18 + 20 * j), line, shade, font=body)
    return image


def played(example: str, script: str, frames: int) -> Image.Image:
    """Frame ``frames`` of an example game played headless from an input script."""
    root = Path(__file__).resolve().parent.parent
    folder = root / "examples" / example
    with tempfile.TemporaryDirectory() as temp:
        shot, drive = Path(temp) / "shot.png", Path(temp) / "drive.toml"
        drive.write_text(script, encoding="utf-8")
        env = child_env(folder, Path(temp) / "site", root)
        env.pop("DISPLAY", None)
        subprocess.run(
            [sys.executable, "-m", "game", "play", "--size", "640x360", "--headless",
             "--no-hot-reload", "--scene", str(folder / "scene.toml"), "--input-script",
             str(drive), "--frames", str(frames), "--screenshot-at", f"{frames}:{shot}"],
            cwd=root, env=env, check=True, capture_output=True, timeout=300,
        )  # fmt: skip
        return Image.open(shot).convert("RGB")


# Games played for their pictures: (example folder, input script, frame).
GAMES = {"collector": ("tarn-collector", 'fps = 30\n[[events]]\nat = 0.0\nkey = "w"\n', 75)}


def produce(name: str) -> Image.Image:
    """The named picture, rendered (every GL object released), played or drawn."""
    if name == "architecture":
        return diagram()
    if name in GAMES:
        return played(*GAMES[name])
    return render_still(STILLS[name])


def names() -> list[str]:
    return ["architecture", *STILLS, *GAMES]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT)
    parser.add_argument("--only", default=None, help="comma-separated names (default: all)")
    args = parser.parse_args(argv)
    wanted = names() if args.only is None else args.only.split(",")
    args.out.mkdir(parents=True, exist_ok=True)
    for name in wanted:
        path = args.out / f"{name}.png"
        produce(name).save(path, optimize=True)
        print(f"wrote {path}")
    return 0


def pixels(image: Image.Image) -> np.ndarray:
    return np.asarray(image.convert("RGB"), dtype=np.uint8)


if __name__ == "__main__":
    raise SystemExit(main())
