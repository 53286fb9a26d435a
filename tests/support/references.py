"""Reference stills: what each is rendered from (scene, camera, time, passes, overlays), and
how a new render compares with it.

There is a still for every built-in pass, the gallery and each overlay (the HUD too).
The demo's cases (``skybox``, ``terrain``, ``water``, ``full``) are rendered with every
feature of issue 12 off (no planar reflection, Fresnel, soft shores or anti-aliasing), as
the tutorial draws them; ``full_features`` shows the demo as it plays, its lakes
mirroring the hills.

Tolerance: llvmpipe renders the same image every time; other drivers differ in filtering
and rounding, so a still matches when

- the mean absolute difference is at most ``MEAN_TOLERANCE`` levels (of 255) per channel,
- at most ``OUTLIER_FRACTION`` of the pixels differ by more than ``OUTLIER_LEVEL``, and
- its fine detail is the reference's, tile by tile: the luminance minus its 5 x 5 mean
  (what bump maps, textures and edges put in a picture) is compared in tiles of
  ``TILE`` x ``TILE`` pixels, and in every tile with detail of its own (its detail's
  spread at least ``DETAIL_FLOOR`` of the picture's) it correlates with the reference's
  by at least ``MIN_TILE_CORRELATION`` and carries its energy (spread) within
  ``TILE_ENERGY``.

The tiles are what see lighting detail go: a flat normal map on the terrain moves the
mean by about 1.4 levels (inside any tolerance a second driver needs), and the whole
picture's detail still correlates at 0.96, but the terrain's tiles drop to below 0.2;
the demo's small lakes with a flat normal map drop to 0.5 and gain half again the energy.
Rendering the same view with 4x MSAA, a larger change at every edge than another
driver's rounding, keeps every tile above 0.74 (tests/gl/test_references.py proves both).
Regenerate with ``python tools/update_references.py`` and look at every image it writes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from engine.components import Sun, Water
from engine.world import World
from game import paths
from game.demo import CameraStart
from game.still import StillOptions
from tests.support import overlay_worlds

REFERENCE_DIR = Path(__file__).resolve().parent.parent / "fixtures" / "reference"
SIZE = (320, 180)
OVERLAY_SIZE = (480, 270)  # the smallest window the overlays' text is laid out for
TIME = 30.0
CAMERA = CameraStart((2056.0, 420.0, 3900.0), yaw=10.0, pitch=-14.0, fov=45.0)
GALLERY = paths.ROOT / "game" / "levels" / "gallery.toml"
SPHERES = paths.ROOT / "game" / "levels" / "spheres.toml"  # the pbr pass's level

MEAN_TOLERANCE = 2.0
OUTLIER_LEVEL = 48
OUTLIER_FRACTION = 0.005
DETAIL_RADIUS = 2  # the detail is the luminance minus its (2r+1) x (2r+1) mean
TILE = 20  # pixels a side
DETAIL_FLOOR = 0.25  # tiles with less of the picture's detail spread are not compared
MIN_TILE_CORRELATION = 0.65
TILE_ENERGY = (0.6, 1.3)  # a tile's detail spread over the reference tile's


def features_off(world: World) -> None:
    """Every water back to the tutorial's: its cube map, mixed by u_reflectivity, hard edged."""
    for _, water in world.query_component(Water):
        water.planar_reflection = False
        water.fresnel = False
        water.shore_depth = 0.0


@dataclass(frozen=True)
class Case:
    """One reference still. ``scene`` None is the demo level; ``camera`` None keeps the
    scene's own; ``passes`` None draws all of the scene's passes."""

    passes: tuple[str, ...] | None = None
    scene: Path | None = None
    camera: CameraStart | None = field(default_factory=lambda: CAMERA)
    time: float = TIME
    features: bool = False  # the demo's water with issue 12's features, as it plays
    overlays: Callable[[World], None] | None = None  # what the overlays show
    debug_view: str = "lit"
    size: tuple[int, int] = SIZE
    no_sun: bool = False  # the scene's sun taken out: the picture from before there was one


COLLIDERS = Path(__file__).resolve().parents[1] / "fixtures" / "scenes" / "colliders.toml"

CASES: dict[str, Case] = {
    # the demo, pass by pass and whole
    "skybox": Case(("skybox",)),
    "terrain": Case(("terrain",)),
    "water": Case(("water",)),
    "full": Case(),
    # planar_reflection and scene_depth: the lakes mirror the hills, shores fade in
    "full_features": Case(features=True),
    # the gallery as it plays: lit stone, props and models, mirrors, the probed sphere
    "gallery": Case(scene=GALLERY, camera=None, time=3.0, features=True),
    "gallery_lit": Case(("lit",), scene=GALLERY, camera=None, time=3.0, features=True),
    "gallery_reflective": Case(
        ("reflection_probes", "skybox", "reflective"),
        scene=GALLERY,
        camera=None,
        time=3.0,
        features=True,
    ),
    "light_radii": Case(
        scene=GALLERY, camera=None, time=3.0, features=True, debug_view="light_radii"
    ),
    # the sun's cascades (F4), and the demo and gallery without their sun: these two
    # references are the stills from before the sun existed, unchanged
    "shadow_cascades": Case(
        scene=GALLERY, camera=None, time=3.0, features=True, debug_view="shadow_cascades"
    ),
    "full_no_sun": Case(no_sun=True),
    # every collider's outline (F4), over a small scene of each shape
    "collider_wireframes": Case(scene=COLLIDERS, camera=None, debug_view="colliders"),
    "pbr": Case(scene=SPHERES, camera=None, time=0.0),
    "gallery_no_sun": Case(scene=GALLERY, camera=None, time=3.0, features=True, no_sun=True),
    # the overlays, over the demo
    "help_overlay": Case(overlays=overlay_worlds.help_overlay, size=OVERLAY_SIZE),
    "stats_overlay": Case(overlays=overlay_worlds.stats_overlay, size=OVERLAY_SIZE),
    "error_banner": Case(overlays=overlay_worlds.error_banner, size=OVERLAY_SIZE),
    "hud": Case(overlays=overlay_worlds.hud, size=OVERLAY_SIZE),
}


def options(case: str | Case) -> StillOptions:
    """The still ``case`` is rendered from (anti-aliasing off, as on llvmpipe)."""
    spec = CASES[case] if isinstance(case, str) else case
    overlays = spec.overlays

    def edit(world: World) -> None:
        if not spec.features:
            features_off(world)
        if spec.no_sun:
            for entity in [e for e, _ in world.query_component(Sun)]:
                world.delete_entity(entity)
        if overlays is not None:
            overlays(world)

    return StillOptions(
        size=spec.size,
        camera=spec.camera,
        time=spec.time,
        passes=spec.passes,
        scene=spec.scene,
        msaa=1,
        edit=edit,
        debug_view=spec.debug_view,
        overlays=overlays is not None,
    )


def all_cases() -> list[str]:
    return list(CASES)


def detail(image: np.ndarray, radius: int = DETAIL_RADIUS) -> np.ndarray:
    """The picture's fine detail: its luminance minus the mean around each pixel."""
    luminance = image[..., :3].astype(np.float64) @ np.array([0.299, 0.587, 0.114])
    side = 2 * radius + 1
    padded = np.pad(luminance, radius, mode="edge")
    return luminance - sliding_window_view(padded, (side, side)).mean(axis=(-1, -2))


@dataclass(frozen=True)
class Comparison:
    """How far a render is from its reference, by each of the module's measures."""

    mean: float
    outliers: float
    tile_correlation: float  # the lowest of the detailed tiles'
    tile_energy: tuple[float, float]  # the lowest and highest of the detailed tiles'

    @property
    def matches(self) -> bool:
        low, high = TILE_ENERGY
        return (
            self.mean <= MEAN_TOLERANCE
            and self.outliers <= OUTLIER_FRACTION
            and self.tile_correlation >= MIN_TILE_CORRELATION
            and low <= self.tile_energy[0]
            and self.tile_energy[1] <= high
        )

    def describe(self) -> str:
        low, high = TILE_ENERGY
        return (
            f"mean diff {self.mean:.2f} (max {MEAN_TOLERANCE}), outliers {self.outliers:.4f} "
            f"(max {OUTLIER_FRACTION}), tile detail correlation {self.tile_correlation:.3f} "
            f"(min {MIN_TILE_CORRELATION}), tile detail energy {self.tile_energy[0]:.3f}.."
            f"{self.tile_energy[1]:.3f} (allowed {low}..{high})"
        )


def tile_details(ours: np.ndarray, theirs: np.ndarray) -> tuple[float, float, float]:
    """The lowest correlation and the energy range over the tiles the reference's detail
    fills; a picture with no detailed tile compares as flat against flat."""
    floor = DETAIL_FLOOR * float(theirs.std())
    correlations, energies = [1.0], []
    height, width = theirs.shape
    for top in range(0, height - TILE + 1, TILE):
        for left in range(0, width - TILE + 1, TILE):
            a = ours[top : top + TILE, left : left + TILE]
            b = theirs[top : top + TILE, left : left + TILE]
            spread = float(b.std())
            if spread <= 0 or spread < floor:
                continue
            norm = float(np.sqrt((a * a).sum() * (b * b).sum()))
            correlations.append(float((a * b).sum()) / norm if norm > 0 else 0.0)
            energies.append(float(a.std()) / spread)
    if not energies:  # no detail to compare: the picture's must be as flat
        energy = 1.0 if float(ours.std()) <= max(floor, 1e-9) else float("inf")
        return 1.0, energy, energy
    return min(correlations), min(energies), max(energies)


def compare(got: np.ndarray, expected: np.ndarray) -> Comparison:
    """Every measure of ``got`` against ``expected`` (same shape, RGB or RGBA uint8)."""
    if got.shape != expected.shape:
        raise ValueError(f"a {got.shape} render against a {expected.shape} reference")
    diff = np.abs(got[..., :3].astype(np.int16) - expected[..., :3].astype(np.int16))
    correlation, low, high = tile_details(detail(got), detail(expected))
    return Comparison(
        mean=float(diff.mean()),
        outliers=float((diff.max(axis=-1) > OUTLIER_LEVEL).mean()),
        tile_correlation=correlation,
        tile_energy=(low, high),
    )
