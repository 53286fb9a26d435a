"""The committed assets are exactly what tools/make_assets.py makes, and fit the scene.

Regenerating takes a few seconds, so it is done once per module. PNGs are compared as
decoded pixels, so a different zlib build (different compressed bytes) does not matter.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from engine.math3d import CUBE_FACE_NAMES, cube_face_directions
from tools.make_assets import (
    DEFAULT_SEED,
    SUN_DIRECTION,
    WATER_LEVEL,
    generate_all,
    make_heightmap,
    rock_height,
)

REPO = Path(__file__).resolve().parents[2]
ASSETS = REPO / "assets"
SIZE = 257
FACE = 512

EXPECTED = [
    "heightmaps/terrain.raw",
    "heightmaps/terrain.png",
    "textures/rock.png",
    "textures/rock_normal.png",
    "textures/water.png",
    "textures/water_normal.png",
    *(f"cubemaps/sky/{name}.png" for name in CUBE_FACE_NAMES),
]


@pytest.fixture(scope="module")
def generated(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[Path], list[str]]:
    out = tmp_path_factory.mktemp("assets")
    lines: list[str] = []
    paths = generate_all(out, DEFAULT_SEED, progress=lines.append)
    return out, paths, lines


def pixels(path: Path) -> np.ndarray:
    with Image.open(path) as image:
        return np.asarray(image).copy()


def committed_heights() -> np.ndarray:
    raw = (ASSETS / "heightmaps/terrain.raw").read_bytes()
    return np.frombuffer(raw, dtype=np.uint8).reshape(SIZE, SIZE)


def faces() -> list[np.ndarray]:
    return [pixels(ASSETS / f"cubemaps/sky/{n}.png").astype(np.float64) for n in CUBE_FACE_NAMES]


def distance_from_centre() -> np.ndarray:
    rows, cols = np.mgrid[0:SIZE, 0:SIZE]
    return np.hypot(rows - 128.0, cols - 128.0)


# ---- reproducibility ---------------------------------------------------------------


def test_generates_every_file_with_progress(generated: tuple[Path, list[Path], list[str]]) -> None:
    out, paths, lines = generated
    assert [p.relative_to(out).as_posix() for p in paths] == EXPECTED
    assert len(lines) == len(EXPECTED)
    assert lines[2].startswith("[3/12] textures/rock.png  512x512  ")
    assert lines[2].endswith(" s")


@pytest.mark.parametrize("relative", EXPECTED)
def test_committed_file_matches_regenerated(
    generated: tuple[Path, list[Path], list[str]], relative: str
) -> None:
    out, _, _ = generated
    fresh, committed = out / relative, ASSETS / relative
    assert committed.is_file(), f"{relative} is not committed; run tools/make_assets.py"
    if relative.endswith(".raw"):
        assert fresh.read_bytes() == committed.read_bytes()
        return
    with Image.open(fresh) as a, Image.open(committed) as b:
        assert a.mode == b.mode and a.size == b.size
        assert np.array_equal(np.asarray(a), np.asarray(b)), f"{relative} differs"


def test_different_seed_gives_different_terrain() -> None:
    assert not np.array_equal(make_heightmap(DEFAULT_SEED + 1), committed_heights())


# ---- formats -----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("relative", "mode"),
    [
        ("heightmaps/terrain.png", "L"),
        ("textures/rock.png", "RGB"),
        ("textures/rock_normal.png", "RGB"),
        ("textures/water.png", "RGBA"),
        ("textures/water_normal.png", "RGB"),
        *((f"cubemaps/sky/{n}.png", "RGB") for n in CUBE_FACE_NAMES),
    ],
)
def test_image_modes_and_sizes(relative: str, mode: str) -> None:
    with Image.open(ASSETS / relative) as image:
        assert image.mode == mode
        expected = (SIZE, SIZE) if relative.startswith("heightmaps") else (512, 512)
        assert image.size == expected


def test_raw_and_png_heightmaps_hold_the_same_data() -> None:
    assert (ASSETS / "heightmaps/terrain.raw").stat().st_size == SIZE * SIZE
    assert np.array_equal(pixels(ASSETS / "heightmaps/terrain.png"), committed_heights())


def test_assets_stay_small() -> None:
    total = sum(p.stat().st_size for p in ASSETS.rglob("*") if p.is_file())
    assert total < 5_000_000


# ---- terrain -------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [DEFAULT_SEED, 7, 2024])
def test_terrain_range_and_water_coverage(seed: int) -> None:
    h = committed_heights() if seed == DEFAULT_SEED else make_heightmap(seed)
    assert h.max() >= 230
    assert h.min() <= 40
    water = h < WATER_LEVEL
    assert 0.25 <= water.mean() <= 0.40
    # lakes in the valleys, not just a moat round the edge
    assert water[48:209, 48:209].mean() >= 0.15
    near = distance_from_centre() <= 60
    assert 0.1 <= water[near].mean() <= 0.9, "the centre should show both land and water"


@pytest.mark.parametrize("seed", [DEFAULT_SEED, 7, 2024])
def test_clear_hill_near_the_centre(seed: int) -> None:
    h = (committed_heights() if seed == DEFAULT_SEED else make_heightmap(seed)).astype(float)
    dist = distance_from_centre()
    peak = np.unravel_index(np.argmax(np.where(dist <= 50, h, -1)), h.shape)
    assert h[peak] >= 170
    # both the side facing the centre and the far side fall well away from the peak
    away = np.array(peak, dtype=float) - 128.0
    away /= np.linalg.norm(away)
    for sign in (-1.0, 1.0):
        r, c = np.rint(np.array(peak) + sign * 20.0 * away).astype(int)
        assert h[r, c] <= h[peak] - 30


def test_terrain_is_smooth() -> None:
    h = committed_heights().astype(float)
    laplacian = 4 * h[1:-1, 1:-1] - h[:-2, 1:-1] - h[2:, 1:-1] - h[1:-1, :-2] - h[1:-1, 2:]
    assert np.abs(laplacian).max() <= 24
    assert np.percentile(np.abs(laplacian), 99) <= 6


# ---- textures ------------------------------------------------------------------------


@pytest.mark.parametrize(
    "relative",
    [
        "textures/rock.png",
        "textures/rock_normal.png",
        "textures/water.png",
        "textures/water_normal.png",
    ],
)
def test_textures_tile_seamlessly(relative: str) -> None:
    img = pixels(ASSETS / relative).astype(float)
    for axis in (0, 1):
        inside = np.abs(np.diff(img, axis=axis)).mean()
        wrap = np.abs(np.take(img, 0, axis=axis) - np.take(img, -1, axis=axis)).mean()
        assert wrap <= 1.5 * inside + 0.5, f"{relative} has a seam across axis {axis}"


def test_water_is_translucent_blue_green() -> None:
    rgba = pixels(ASSETS / "textures/water.png").astype(float) / 255.0
    alpha = rgba[..., 3]
    assert 0.55 - 1e-3 <= alpha.min() and alpha.max() <= 0.75 + 1e-3
    r, g, b = (rgba[..., i].mean() for i in range(3))
    assert g > r and b > r


def test_rock_is_reddish_brown() -> None:
    rgb = pixels(ASSETS / "textures/rock.png").astype(float)
    r, g, b = (rgb[..., i].mean() for i in range(3))
    assert r > g > b


@pytest.mark.parametrize("relative", ["textures/rock_normal.png", "textures/water_normal.png"])
def test_normal_maps_are_unit_and_point_out(relative: str) -> None:
    n = pixels(ASSETS / relative).astype(float) / 255.0 * 2.0 - 1.0
    length = np.linalg.norm(n, axis=-1)
    assert np.all(np.abs(length - 1.0) < 0.02)
    assert n[..., 2].min() > 0.15
    assert n[..., 2].mean() > 0.85


def test_rock_normal_follows_the_rock_height_in_gl_convention() -> None:
    """Red leans away from rising columns; green leans towards rising rows (v goes up)."""
    h = rock_height(DEFAULT_SEED)
    dh_dcol = np.roll(h, -1, axis=1) - np.roll(h, 1, axis=1)
    dh_drow = np.roll(h, -1, axis=0) - np.roll(h, 1, axis=0)
    n = pixels(ASSETS / "textures/rock_normal.png").astype(float) - 127.5
    assert np.corrcoef(n[..., 0].ravel(), -dh_dcol.ravel())[0, 1] > 0.9
    assert np.corrcoef(n[..., 1].ravel(), dh_drow.ravel())[0, 1] > 0.9


# ---- sky cube map --------------------------------------------------------------------


def test_faces_differ_pairwise_and_from_their_mirrors() -> None:
    imgs = faces()
    for i in range(6):
        for j in range(i + 1, 6):
            diff = np.abs(imgs[i] - imgs[j]).mean()
            assert diff > 4.0, f"{CUBE_FACE_NAMES[i]} and {CUBE_FACE_NAMES[j]} look alike"
    for i in (0, 1, 4, 5):  # side faces: a mirrored face would show
        assert np.abs(imgs[i] - imgs[i][:, ::-1]).mean() > 3.0


def test_sky_above_ground_below() -> None:
    imgs = faces()
    py, ny = imgs[2], imgs[3]
    assert py[..., 2].mean() > py[..., 0].mean() + 40  # blue sky with clouds
    assert ny.mean() < 0.6 * py.mean()  # darker ground


def test_sun_is_where_the_scene_puts_it() -> None:
    """The sun texel is white and all glare lies around it: no face swapped or flipped."""
    imgs = faces()
    dirs = [cube_face_directions(f, FACE) for f in range(6)]
    nearest = [np.argmax(d @ SUN_DIRECTION) for d in dirs]
    best = max(range(6), key=lambda f: float(dirs[f].reshape(-1, 3)[nearest[f]] @ SUN_DIRECTION))
    assert CUBE_FACE_NAMES[best] == "nz"
    assert imgs[best].reshape(-1, 3)[nearest[best]].min() >= 215  # warm white disc
    for f in range(6):
        glare = imgs[f].sum(axis=-1) >= 740
        angles = np.degrees(np.arccos(np.clip(dirs[f][glare] @ SUN_DIRECTION, -1.0, 1.0)))
        assert angles.size == 0 or angles.max() < 25.0, CUBE_FACE_NAMES[f]


BORDERS = {  # (border index, the index one texel inwards) per edge of a face
    "top": ((0, slice(None)), (1, slice(None))),
    "bottom": ((-1, slice(None)), (-2, slice(None))),
    "left": ((slice(None), 0), (slice(None), 1)),
    "right": ((slice(None), -1), (slice(None), -2)),
}


def test_cube_map_is_seamless_at_every_edge() -> None:
    """Each border texel's colour matches the nearest texel across the edge.

    The texel across the edge is found from the engine's face-direction table alone: it
    is the border texel of another face whose direction is closest, so this checks the
    faces against the convention the renderer samples with, not a hand-made edge list.
    """
    imgs = faces()
    dirs = [cube_face_directions(f, FACE) for f in range(6)]
    pool_dirs, pool_rgb, pool_face = [], [], []
    for f in range(6):
        for border, _ in BORDERS.values():
            pool_dirs.append(dirs[f][border])
            pool_rgb.append(imgs[f][border])
            pool_face.append(np.full(FACE, f))
    cand_dirs = np.concatenate(pool_dirs)
    cand_rgb = np.concatenate(pool_rgb)
    cand_face = np.concatenate(pool_face)
    texel = math.radians(90.0 / FACE)
    for f in range(6):
        for name, (border, inner) in BORDERS.items():
            cosines = dirs[f][border] @ cand_dirs.T
            cosines[:, cand_face == f] = -2.0
            nearest = np.argmax(cosines, axis=1)
            angle = np.arccos(np.clip(cosines[np.arange(FACE), nearest], -1.0, 1.0))
            assert angle.max() < 1.5 * texel  # the edge really is shared
            seam = np.abs(imgs[f][border] - cand_rgb[nearest])
            step = np.abs(imgs[f][border] - imgs[f][inner])  # an ordinary texel step
            label = f"{CUBE_FACE_NAMES[f]} {name}"
            assert seam.mean() <= 2.0 * step.mean() + 1.0, label
            assert np.percentile(seam, 99) <= 24, label


def test_known_edge_px_left_meets_pz_right() -> None:
    imgs = faces()
    px, pz = imgs[0], imgs[4]
    assert np.abs(px[:, 0] - pz[:, -1]).mean() < 2.0
    assert np.abs(px[:, 0] - pz[:, 0]).mean() > np.abs(px[:, 0] - pz[:, -1]).mean() + 2.0
