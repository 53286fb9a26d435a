"""Generate Tarn's demo assets: heightmap, rock and water textures, sky cube map.

The classic "Cube Mapping" tutorial shipped hand-made bitmaps; we cannot redistribute
those, so this script recreates equivalents procedurally. Everything is derived from one
``numpy.random.default_rng(seed)`` per asset, so the committed files in ``assets/`` are
reproducible (the .raw byte for byte, the PNGs pixel for pixel whatever the zlib build)
and the unit tests regenerate them and compare.

The sounds (``assets/sounds/``) are synthesised too: a pick-up blip (WAV, byte for byte
reproducible) and a short music loop (OGG Vorbis through ``soundfile``; a lossy encoder,
so the tests compare what it decodes to, not its bytes).

Run ``python tools/make_assets.py [--out DIR] [--seed N]``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import wave
from collections.abc import Callable
from pathlib import Path

import numpy as np
from PIL import Image

REPO_ROOT = Path(__file__).resolve().parent.parent
if str(REPO_ROOT) not in sys.path:  # allow running as a plain script from anywhere
    sys.path.insert(0, str(REPO_ROOT))

from engine.math3d import CUBE_FACE_NAMES, cube_face_directions  # noqa: E402

DEFAULT_SEED = 1313
DEFAULT_OUT = REPO_ROOT / "assets"

HEIGHTMAP_SIZE = 257  # the tutorial's MAP_SIZE + 1 samples per side
WATER_LEVEL = 256.0 / 3.0  # byte value of the water plane (tutorial: MAP_SIZE * height / 3)
WATER_COVERAGE = 0.32  # fraction of the map below the water level we aim for
TEXTURE_SIZE = 512
CUBE_SIZE = 512

# Sun of the sky box: about 27 degrees up, towards -Z and a little -X.
SUN_DIRECTION = np.array([-0.35, 0.45, -0.8]) / np.linalg.norm([-0.35, 0.45, -0.8])

Progress = Callable[[str], None]


# --------------------------------------------------------------------------------------
# Noise
# --------------------------------------------------------------------------------------


def smoothstep(edge0: float, edge1: float, x: np.ndarray) -> np.ndarray:
    """Hermite step, as in GLSL; works for edge0 > edge1 too (a falling step)."""
    t = np.clip((x - edge0) / (edge1 - edge0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _fade(t: np.ndarray) -> np.ndarray:
    """Perlin's quintic fade: C2-continuous so normals derived from noise are smooth."""
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)


def gradient_lattice(rng: np.random.Generator, period: int) -> tuple[np.ndarray, np.ndarray]:
    """Random unit gradients on a period x period lattice (the noise wraps at ``period``)."""
    angle = rng.uniform(0.0, 2.0 * math.pi, size=(period, period))
    return np.cos(angle), np.sin(angle)


def gradient_noise(
    lattice: tuple[np.ndarray, np.ndarray], x: np.ndarray, y: np.ndarray
) -> np.ndarray:
    """Periodic 2-D gradient (Perlin) noise in about [-1, 1] at lattice coordinates (x, y).

    Indices wrap modulo the lattice size, so an image spanning a whole number of periods
    tiles seamlessly.
    """
    gx, gy = lattice
    period = gx.shape[0]
    x0 = np.floor(x)
    y0 = np.floor(y)
    fx = x - x0
    fy = y - y0
    ix0 = x0.astype(np.int64) % period
    iy0 = y0.astype(np.int64) % period
    ix1 = (ix0 + 1) % period
    iy1 = (iy0 + 1) % period

    def corner(iy: np.ndarray, ix: np.ndarray, dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
        return gx[iy, ix] * dx + gy[iy, ix] * dy

    n00 = corner(iy0, ix0, fx, fy)
    n10 = corner(iy0, ix1, fx - 1.0, fy)
    n01 = corner(iy1, ix0, fx, fy - 1.0)
    n11 = corner(iy1, ix1, fx - 1.0, fy - 1.0)
    u = _fade(fx)
    v = _fade(fy)
    top = n00 + (n10 - n00) * u
    bottom = n01 + (n11 - n01) * u
    return (top + (bottom - top) * v) * math.sqrt(2.0)


def fbm(
    rng: np.random.Generator,
    x: np.ndarray,
    y: np.ndarray,
    period: int,
    octaves: int,
    gain: float = 0.5,
    lacunarity: int = 2,
) -> np.ndarray:
    """Fractal sum of periodic gradient noise, normalised to roughly [-1, 1].

    Octave k uses a lattice of ``period * lacunarity**k`` so every octave wraps at the
    same place as the first: the sum tiles exactly like a single octave.
    """
    total = np.zeros(np.broadcast(x, y).shape)
    amplitude = 1.0
    norm = 0.0
    for k in range(octaves):
        scale = lacunarity**k
        lattice = gradient_lattice(rng, period * scale)
        total += amplitude * gradient_noise(lattice, x * scale, y * scale)
        norm += amplitude
        amplitude *= gain
    return total / norm


def tile_coords(size: int, period: int) -> tuple[np.ndarray, np.ndarray]:
    """Lattice coordinates (x along columns, y along rows) covering ``period`` cells."""
    c = np.arange(size, dtype=np.float64) * (period / size)
    x, y = np.meshgrid(c, c)
    return x, y


def gaussian_blur(image: np.ndarray, sigma: float, wrap: bool) -> np.ndarray:
    """Separable Gaussian blur; ``wrap`` keeps tileable images tileable, else edges clamp."""
    radius = max(1, int(math.ceil(3.0 * sigma)))
    taps = np.arange(-radius, radius + 1)
    kernel = np.exp(-0.5 * (taps / sigma) ** 2)
    kernel /= kernel.sum()
    out = image.astype(np.float64)
    for axis in (0, 1):
        if wrap:
            padded = out
        else:
            pad = [(0, 0), (0, 0)]
            pad[axis] = (radius, radius)
            padded = np.pad(out, pad, mode="edge")
        acc = np.zeros_like(padded)
        for offset, weight in zip(taps, kernel, strict=True):
            acc += weight * np.roll(padded, -offset, axis=axis)
        if wrap:
            out = acc
        else:
            index = [slice(None), slice(None)]
            index[axis] = slice(radius, radius + out.shape[axis])
            out = acc[tuple(index)]
    return out


def normal_map(height: np.ndarray, strength: float) -> np.ndarray:
    """Tangent-space DOT3 normal map (uint8 RGB) of a periodic height field.

    +X (red) points along increasing column (u), +Y (green) along increasing v, which
    runs up the image towards row 0 (OpenGL convention), +Z (blue) out of the surface.
    ``height`` is in texels of the same unit as the sample spacing times ``strength``.
    """
    dh_dcol = (np.roll(height, -1, axis=1) - np.roll(height, 1, axis=1)) * 0.5
    dh_drow = (np.roll(height, -1, axis=0) - np.roll(height, 1, axis=0)) * 0.5
    dh_dv = -dh_drow  # v increases towards row 0
    n = np.stack([-strength * dh_dcol, -strength * dh_dv, np.ones_like(height)], axis=-1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return to_bytes(n * 0.5 + 0.5)


def to_bytes(values: np.ndarray) -> np.ndarray:
    """Map [0, 1] floats to uint8 with rounding (not truncation, which darkens)."""
    return np.clip(np.rint(values * 255.0), 0, 255).astype(np.uint8)


def lerp_colour(
    a: tuple[float, float, float], b: tuple[float, float, float], t: np.ndarray
) -> np.ndarray:
    """Blend two RGB colours by t (any shape); returns shape t.shape + (3,)."""
    a_arr = np.asarray(a, dtype=np.float64)
    b_arr = np.asarray(b, dtype=np.float64)
    return a_arr + (b_arr - a_arr) * t[..., None]


def colour_ramp(stops: list[tuple[float, tuple[float, float, float]]], t: np.ndarray) -> np.ndarray:
    """Piecewise-linear colour ramp through (position, rgb) stops, vectorised per channel."""
    positions = np.array([p for p, _ in stops])
    colours = np.array([c for _, c in stops])
    return np.stack([np.interp(t, positions, colours[:, ch]) for ch in range(3)], axis=-1)


# --------------------------------------------------------------------------------------
# Heightmap
# --------------------------------------------------------------------------------------


def _bump(
    rows: np.ndarray, cols: np.ndarray, centre: tuple[float, float], sigma: float
) -> np.ndarray:
    """Unit Gaussian bump: broad hills and basins the fractal noise alone rarely makes."""
    d2 = (rows - centre[0]) ** 2 + (cols - centre[1]) ** 2
    return np.exp(-0.5 * d2 / (sigma * sigma))


def _polar(centre: float, distance: float, angle: float) -> tuple[float, float]:
    """(row, col) at ``distance`` samples from the map centre in direction ``angle``."""
    return centre + distance * math.sin(angle), centre + distance * math.cos(angle)


def terrain_field(rng: np.random.Generator, size: int = HEIGHTMAP_SIZE) -> np.ndarray:
    """Unscaled terrain: fractal noise plus placed hills and basins.

    A hill is placed 30-42 samples from the centre (the point light hangs above the
    centre, so the lighting test has a slope facing it and one facing away) and a lake
    basin on the opposite side, so the centre view shows both land and water.
    """
    idx = np.arange(size, dtype=np.float64)
    cols, rows = np.meshgrid(idx, idx)
    c = (size - 1) / 2.0
    base = fbm(rng, cols / size * 3.0, rows / size * 3.0, period=64, octaves=6, gain=0.5)
    warp = fbm(rng, cols / size * 2.0, rows / size * 2.0, period=64, octaves=3)
    ridges = 1.0 - np.abs(fbm(rng, cols / size * 2.5 + warp, rows / size * 2.5, 64, 5))
    field = 0.55 * base + 0.35 * (ridges**2 - 0.5)
    # placed features are drawn on warped coordinates so they are not perfect circles
    wr = rows + 9.0 * fbm(rng, cols / size * 4.0, rows / size * 4.0, period=64, octaves=3)
    wc = cols + 9.0 * fbm(rng, cols / size * 4.0, rows / size * 4.0, period=64, octaves=3)
    rows, cols = wr, wc

    hill_angle = rng.uniform(0.0, 2.0 * math.pi)
    hill_at = _polar(c, rng.uniform(30.0, 42.0), hill_angle)
    field += 1.05 * _bump(rows, cols, hill_at, rng.uniform(13.0, 16.0))
    lake_angle = hill_angle + math.pi + rng.uniform(-0.5, 0.5)
    lake_at = _polar(c, rng.uniform(36.0, 46.0), lake_angle)
    field -= 0.55 * _bump(rows, cols, lake_at, rng.uniform(16.0, 20.0))

    for _ in range(4):  # broad valleys away from the centre: lakes and river basins
        at = _polar(c, rng.uniform(70.0, 115.0), rng.uniform(0.0, 2.0 * math.pi))
        field -= rng.uniform(0.35, 0.55) * _bump(rows, cols, at, rng.uniform(18.0, 30.0))
    for _ in range(4):  # lower hills elsewhere, kept below the central one
        at = _polar(c, rng.uniform(75.0, 120.0), rng.uniform(0.0, 2.0 * math.pi))
        field += rng.uniform(0.3, 0.55) * _bump(rows, cols, at, rng.uniform(16.0, 26.0))
    return gaussian_blur(field, sigma=1.5, wrap=False)


def quantise_terrain(field: np.ndarray, coverage: float = WATER_COVERAGE) -> np.ndarray:
    """Scale the field to bytes so ``coverage`` of it lies below the water level.

    Above water the scale is linear up to 250; below water it is compressed if needed so
    lake beds stay above 6 instead of clipping flat.
    """
    level = float(np.quantile(field, coverage))
    top = float(field.max())
    bottom = float(field.min())
    above = (250.0 - WATER_LEVEL) / (top - level)
    below = min(above, (WATER_LEVEL - 6.0) / (level - bottom))
    scaled = np.where(
        field >= level, WATER_LEVEL + (field - level) * above, WATER_LEVEL + (field - level) * below
    )
    return np.clip(np.rint(scaled), 0, 255).astype(np.uint8)


def make_heightmap(seed: int) -> np.ndarray:
    """The 257x257 byte heightmap, [row = z, column = x]."""
    rng = np.random.default_rng([seed, 1])
    return quantise_terrain(terrain_field(rng))


# --------------------------------------------------------------------------------------
# Rock and water textures
# --------------------------------------------------------------------------------------


def rock_height(seed: int, size: int = TEXTURE_SIZE) -> np.ndarray:
    """Periodic rock surface height in [0, 1]: lumps, cracks and faint strata.

    Shared by the diffuse map and the normal map so their details line up.
    """
    rng = np.random.default_rng([seed, 2])
    x, y = tile_coords(size, 4)
    lumps = fbm(rng, x, y, period=4, octaves=7, gain=0.55)
    wx = fbm(rng, x, y, period=4, octaves=3)
    wy = fbm(rng, x, y, period=4, octaves=3)
    x2, y2 = tile_coords(size, 6)
    crack_noise = fbm(rng, x2 + 0.8 * wx, y2 + 0.8 * wy, period=6, octaves=4, gain=0.45)
    cracks = np.exp(-((crack_noise / 0.035) ** 2))
    pits = fbm(rng, *tile_coords(size, 16), period=16, octaves=3, gain=0.5)
    grit = fbm(rng, *tile_coords(size, 64), period=64, octaves=2)
    strata = np.sin(2.0 * math.pi * (3.0 * y / 4.0 + 0.6 * wx))  # 3 bands per tile: periodic
    h = (
        0.5
        + 0.42 * lumps
        + 0.04 * strata
        + 0.10 * np.abs(pits)
        + 0.06 * grit
        - 0.20 * cracks * (0.6 + 0.4 * np.abs(wy) * 2.0)
    )
    return np.clip(h, 0.0, 1.0)


def make_rock(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Reddish-brown barren rock ("Barren Reds") diffuse and its normal map, both tileable."""
    h = rock_height(seed)
    rng = np.random.default_rng([seed, 3])
    tint = fbm(rng, *tile_coords(TEXTURE_SIZE, 3), period=3, octaves=4)
    speck = fbm(rng, *tile_coords(TEXTURE_SIZE, 128), period=128, octaves=1)
    ramp = [
        (0.00, (0.16, 0.06, 0.04)),
        (0.30, (0.38, 0.16, 0.09)),
        (0.50, (0.55, 0.26, 0.15)),
        (0.70, (0.68, 0.38, 0.24)),
        (1.00, (0.82, 0.56, 0.40)),
    ]
    # boost local relief so the detail survives mipmapping and reads as rough stone
    relief = h - gaussian_blur(h, sigma=6.0, wrap=True)
    rgb = colour_ramp(ramp, h + 1.6 * relief + 0.06 * speck)
    rgb *= 1.0 + 0.12 * np.stack([tint, 0.6 * tint, 0.2 * tint], axis=-1)
    normals = normal_map(h * 32.0, strength=1.0)
    return to_bytes(rgb), normals


def make_water(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Translucent blue-green water (RGBA, alpha 0.55-0.75) with caustics, plus ripples."""
    rng = np.random.default_rng([seed, 4])
    x, y = tile_coords(TEXTURE_SIZE, 5)
    wx = fbm(rng, x, y, period=5, octaves=2)
    wy = fbm(rng, x, y, period=5, octaves=2)
    caustic_a = fbm(rng, x + 0.6 * wx, y + 0.6 * wy, period=5, octaves=2, gain=0.4)
    x8, y8 = tile_coords(TEXTURE_SIZE, 8)
    caustic_b = fbm(rng, x8 - 0.5 * wy, y8 + 0.5 * wx, period=8, octaves=2, gain=0.4)
    web = np.exp(-((caustic_a / 0.09) ** 2)) + 0.6 * np.exp(-((caustic_b / 0.07) ** 2))
    depth = fbm(rng, *tile_coords(TEXTURE_SIZE, 2), period=2, octaves=3)
    rgb = lerp_colour((0.05, 0.22, 0.30), (0.10, 0.40, 0.42), 0.5 + 0.5 * depth)
    rgb += np.clip(web, 0.0, 1.2)[..., None] * np.array([0.10, 0.18, 0.16])
    alpha = np.clip(0.65 + 0.05 * depth + 0.06 * np.clip(web, 0.0, 1.0) - 0.03, 0.55, 0.75)
    rgba = np.concatenate([to_bytes(rgb), to_bytes(alpha)[..., None]], axis=-1)

    ripples = fbm(rng, *tile_coords(TEXTURE_SIZE, 6), period=6, octaves=3, gain=0.45)
    u = np.arange(TEXTURE_SIZE) / TEXTURE_SIZE
    uu, vv = np.meshgrid(u, u)
    for kx, ky in ((3, 1), (-2, 4), (5, -3)):  # integer wave numbers keep the waves periodic
        ripples += 0.25 * np.sin(2.0 * math.pi * (kx * uu + ky * vv) + rng.uniform(0, 6.3))
    normals = normal_map(ripples * 6.0, strength=1.0)
    return rgba, normals


# --------------------------------------------------------------------------------------
# Sky cube map
# --------------------------------------------------------------------------------------


def skyline_table(
    rng: np.random.Generator,
    period: int,
    octaves: int,
    ridged: bool,
    low_deg: float,
    high_deg: float,
    samples: int = 8192,
) -> tuple[np.ndarray, np.ndarray]:
    """A mountain skyline: ridge elevation (radians) tabulated over azimuth [-pi, pi).

    1-D fractal gradient noise that wraps once around the horizon, so the ridge is a
    smooth periodic function of azimuth with no seam at +-pi and a distinct profile in
    every direction. A broad envelope (a few massifs and gaps around the circle) scales
    the detail; ``ridged`` folds the detail octaves (1 - |n|) into sharp crests. Returns
    (azimuths, elevations); look it up with :func:`skyline_at`.
    """
    azimuths = np.linspace(-math.pi, math.pi, samples, endpoint=False)
    x = (azimuths / (2.0 * math.pi) % 1.0) * period
    y = np.full_like(x, 0.37)  # any fixed row of the 2-D lattice is a 1-D noise

    def normalised(v: np.ndarray) -> np.ndarray:
        return (v - v.min()) / (v.max() - v.min())

    envelope = normalised(gradient_noise(gradient_lattice(rng, 5), x * 5.0 / period, y))
    detail = np.zeros_like(x)
    amplitude = 1.0
    for k in range(octaves):
        n = gradient_noise(gradient_lattice(rng, period * 2**k), x * 2**k, y)
        detail += amplitude * ((1.0 - np.abs(n)) ** 2 if ridged else n)
        amplitude *= 0.5
    t = normalised(envelope**0.7 * (0.4 + 0.6 * normalised(detail)))
    return azimuths, np.radians(low_deg + (high_deg - low_deg) * t)


def skyline_at(
    table: tuple[np.ndarray, np.ndarray], azimuth: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Ridge elevation and slope d(elevation)/d(azimuth) at the given azimuths.

    Both come from the periodic table, so they depend on the direction alone (never on
    the face or texel) and the cube faces stay seamless.
    """
    azimuths, ridge = table
    step = azimuths[1] - azimuths[0]
    # shade by the slope of a slightly smoothed crest, or the finest octaves make streaks
    smooth = gaussian_blur(ridge[None, :], sigma=24.0, wrap=True)[0]
    slope = (np.roll(smooth, -1) - np.roll(smooth, 1)) / (2.0 * step)
    period = 2.0 * math.pi
    return (
        np.interp(azimuth, azimuths, ridge, period=period),
        np.interp(azimuth, azimuths, slope, period=period),
    )


def _blend(base: np.ndarray, over: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """``over`` composited on ``base`` with per-texel coverage ``alpha``."""
    a = alpha[..., None]
    return base * (1.0 - a) + over * a


def _sky_gradient(elevation: np.ndarray, toward_sun: np.ndarray) -> np.ndarray:
    """Deep blue at the zenith, pale at the horizon, a little warmer on the sun's side."""
    t = np.clip(elevation / (0.5 * math.pi), 0.0, 1.0) ** 0.45
    rgb = lerp_colour((0.78, 0.85, 0.92), (0.12, 0.30, 0.66), t)
    return rgb + (0.10 * toward_sun**3 * (1.0 - t))[..., None] * np.array([1.0, 0.6, 0.25])


def _clouds(
    rng: np.random.Generator, d: np.ndarray, sun_angle: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Cloud colour and coverage: noise on a plane overhead, at (dx/dy, dz/dy)."""
    dy = d[:, 1]
    px = d[:, 0] / dy * 1.3 + 7.0
    pz = d[:, 2] / dy * 1.3 + 3.0
    cloud = fbm(rng, px, pz, period=32, octaves=6, gain=0.5)
    detail = fbm(rng, px * 0.5, pz * 0.5, period=16, octaves=2)
    cover = smoothstep(-0.02, 0.30, cloud + 0.25 * detail)
    fade = smoothstep(0.03, 0.35, dy)  # far-away clouds thin out into the haze
    shade = 0.74 + 0.2 * smoothstep(-0.1, 0.5, cloud)
    rgb = shade[..., None] * np.array([0.96, 0.96, 1.0])
    rgb += (0.25 * np.exp(-sun_angle / 0.35))[..., None] * np.array([1.0, 0.8, 0.5])
    return rgb, 0.92 * cover * fade


def _far_range(
    rng: np.random.Generator, azimuth: np.ndarray, elevation: np.ndarray, sun_side: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Distant snowy ridged mountains, 3-12 degrees high, shaded by the sun's side."""
    ridge, slope = skyline_at(skyline_table(rng, 16, 6, True, 2.5, 12.0), azimuth)
    gullies = fbm(
        rng, azimuth / (2.0 * math.pi) * 160.0, np.degrees(elevation) * 0.9, period=160, octaves=3
    )
    # a crest rising with azimuth faces the lower azimuths: lit when the sun is there
    lit = 0.5 + 0.5 * np.tanh(2.5 * slope * sun_side + 0.3 * gullies)
    below = np.degrees(ridge - elevation)  # degrees under the crest
    rock = lerp_colour((0.17, 0.19, 0.27), (0.46, 0.44, 0.46), lit)
    rock *= (1.0 - 0.15 * smoothstep(0.0, 6.0, below))[..., None]
    snow_depth = 1.5 + 2.5 * smoothstep(6.0, 11.0, np.degrees(ridge)) + 1.5 * gullies
    snow = smoothstep(0.3, -0.3, below - snow_depth) * smoothstep(5.5, 8.0, np.degrees(ridge))
    snow_rgb = lerp_colour((0.66, 0.72, 0.84), (0.98, 0.98, 0.99), lit)
    rgb = _blend(rock, snow_rgb, snow)
    haze = smoothstep(5.0, -0.5, np.degrees(elevation)) * 0.45 + 0.08
    rgb = _blend(rgb, np.array([0.72, 0.78, 0.86]), haze)
    return rgb, smoothstep(0.12, -0.12, -below)


def _near_range(
    rng: np.random.Generator, azimuth: np.ndarray, elevation: np.ndarray, sun_side: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Closer, lower, darker wooded hills in front of the far range."""
    ridge, slope = skyline_at(skyline_table(rng, 9, 6, False, 0.8, 4.5), azimuth)
    texture = fbm(
        rng, azimuth / (2.0 * math.pi) * 384.0, np.degrees(elevation) * 1.5, period=384, octaves=3
    )
    lit = 0.5 + 0.5 * np.tanh(3.0 * slope * sun_side)
    rgb = lerp_colour((0.13, 0.18, 0.17), (0.30, 0.35, 0.28), 0.35 * lit + 0.25 + 0.3 * texture)
    haze = smoothstep(2.0, -0.5, np.degrees(elevation)) * 0.35 + 0.1
    rgb = _blend(rgb, np.array([0.66, 0.72, 0.78]), haze)
    return rgb, smoothstep(0.12, -0.12, np.degrees(elevation - ridge))


def _ground(rng: np.random.Generator, d: np.ndarray) -> np.ndarray:
    """Dark olive-brown land below the horizon, hazy where it is far away."""
    down = -d[:, 1]
    gx = d[:, 0] / down * 2.0 + 5.0
    gz = d[:, 2] / down * 2.0 + 1.0
    fields = fbm(rng, gx, gz, period=32, octaves=5)
    # finer patches only where the ground is close, as far ones would alias into speckle
    patches = fbm(rng, gx * 4.0, gz * 4.0, period=128, octaves=3) * smoothstep(0.15, 0.5, down)
    rgb = lerp_colour((0.15, 0.19, 0.11), (0.33, 0.29, 0.18), 0.5 + 0.6 * fields + 0.4 * patches)
    near_t = smoothstep(0.0, 0.12, down)
    return _blend(np.array([0.46, 0.51, 0.50]), rgb, 0.35 + 0.65 * near_t)


def sky_colour(d: np.ndarray, seed: int) -> np.ndarray:
    """RGB in [0, 1] for unit world directions d (..., 3); a pure function of direction.

    Because nothing depends on the face or texel, the six faces meet without seams. The
    layers are painted back to front: sky, clouds, sun, far range, near range, ground;
    each is evaluated only on the directions where it can show, to keep this fast.
    """
    shape = d.shape[:-1]
    d = d.reshape(-1, 3)
    dy = d[:, 1]
    elevation = np.arcsin(np.clip(dy, -1.0, 1.0))
    azimuth = np.arctan2(d[:, 0], d[:, 2])
    sun_angle = np.arccos(np.clip(d @ SUN_DIRECTION, -1.0, 1.0))
    sun_azimuth = math.atan2(SUN_DIRECTION[0], SUN_DIRECTION[2])
    toward_sun = 0.5 + 0.5 * np.cos(azimuth - sun_azimuth)
    sun_side = np.sin(azimuth - sun_azimuth)

    rgb = _sky_gradient(elevation, toward_sun)
    up = dy > 0.03
    cloud_rgb, cloud_alpha = _clouds(np.random.default_rng([seed, 5]), d[up], sun_angle[up])
    rgb[up] = _blend(rgb[up], cloud_rgb, cloud_alpha)

    glow = 0.45 * np.exp(-sun_angle / 0.06) + 0.20 * np.exp(-sun_angle / 0.35)
    rgb += glow[..., None] * np.array([1.0, 0.85, 0.6])
    disc = smoothstep(math.radians(1.6), math.radians(1.3), sun_angle)
    rgb = _blend(rgb, np.array([1.0, 0.97, 0.88]), disc)

    mountain_rng = np.random.default_rng([seed, 6])
    band = (elevation < math.radians(12.5)) & (dy > -0.05)
    for layer in (_far_range, _near_range):
        layer_rgb, cover = layer(mountain_rng, azimuth[band], elevation[band], sun_side[band])
        rgb[band] = _blend(rgb[band], layer_rgb, cover)

    below = elevation < math.radians(0.5)
    ground = _ground(np.random.default_rng([seed, 7]), d[below] - [0.0, 0.01, 0.0])
    cover = smoothstep(math.radians(0.2), math.radians(-1.2), elevation[below])
    rgb[below] = _blend(rgb[below], ground, cover)
    return np.clip(rgb, 0.0, 1.0).reshape(*shape, 3)


def make_sky_face(face: int, seed: int, size: int = CUBE_SIZE) -> np.ndarray:
    """One cube face (uint8 RGB, row 0 = top) from the engine's own face-direction table."""
    return to_bytes(sky_colour(cube_face_directions(face, size), seed))


# --------------------------------------------------------------------------------------
# Output
# --------------------------------------------------------------------------------------


def save_png(path: Path, pixels: np.ndarray) -> None:
    """Write a PNG with Pillow's default (deterministic) settings.

    The mode follows from the uint8 array's shape: (h, w) is L, (h, w, 3) RGB, (h, w, 4) RGBA.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.ascontiguousarray(pixels, dtype=np.uint8)).save(path, optimize=False)


def save_raw(path: Path, pixels: np.ndarray) -> None:
    """Write the heightmap as the tutorial's headerless row-major bytes."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(np.ascontiguousarray(pixels, dtype=np.uint8).tobytes())


AssetGroup = tuple[tuple[str, ...], Callable[[], tuple[np.ndarray, ...]]]


def asset_groups(seed: int) -> list[AssetGroup]:
    """(relative paths, producer) pairs: files made from one computation share a producer."""

    def heightmap() -> tuple[np.ndarray, ...]:
        h = make_heightmap(seed)
        return h, h  # the .raw and the .png hold the same bytes

    groups: list[AssetGroup] = [
        (("heightmaps/terrain.raw", "heightmaps/terrain.png"), heightmap),
        (("textures/rock.png", "textures/rock_normal.png"), lambda: make_rock(seed)),
        (("textures/water.png", "textures/water_normal.png"), lambda: make_water(seed)),
    ]
    for face, name in enumerate(CUBE_FACE_NAMES):
        groups.append(
            ((f"cubemaps/sky/{name}.png",), lambda face=face: (make_sky_face(face, seed),))
        )
    return groups


def generate_all(
    out_dir: Path, seed: int = DEFAULT_SEED, progress: Progress | None = print
) -> list[Path]:
    """Generate every asset under ``out_dir``; returns the written paths in order.

    ``progress`` gets one line per file; a group's compute time is reported on its first file.
    """
    out_dir = Path(out_dir)
    groups = asset_groups(seed)
    total = sum(len(paths) for paths, _ in groups)
    written: list[Path] = []
    for relatives, produce in groups:
        start = time.perf_counter()
        for relative, pixels in zip(relatives, produce(), strict=True):
            path = out_dir / relative
            (save_raw if path.suffix == ".raw" else save_png)(path, pixels)
            written.append(path)
            if progress is not None:
                rows, cols = pixels.shape[:2]
                elapsed = time.perf_counter() - start
                progress(f"[{len(written)}/{total}] {relative}  {cols}x{rows}  {elapsed:.1f} s")
            start = time.perf_counter()
    return written


# --------------------------------------------------------------------------------------
# Sounds
# --------------------------------------------------------------------------------------

SOUND_RATE = 22050  # samples a second: plenty for a blip and a chiptune, and small files
MUSIC_BPM = 120.0
MUSIC_BEATS = 8  # two bars of 4/4: a 4 s loop
# The loop's notes, (beat, semitones above A3, beats held): an arpeggio over A minor, F,
# C and G, with a bass note each bar.
MUSIC_NOTES: tuple[tuple[float, int, float], ...] = (
    *((i * 0.5, (0, 3, 7, 12, 7, 3, 0, 3)[i], 0.5) for i in range(8)),
    *((4 + i * 0.5, (-4, 0, 3, 8, 3, 0, -2, 2)[i], 0.5) for i in range(8)),
    (0.0, -12, 4.0),
    (4.0, -16, 2.0),
    (6.0, -14, 2.0),
)


def make_pickup_blip(rate: int = SOUND_RATE) -> np.ndarray:
    """A short rising two-tone chirp (0.15 s), as float samples in -1..1.

    The pitch glides up an octave and jumps a fifth halfway: the classic "got it" cue.
    """
    n = int(0.15 * rate)
    t = np.arange(n) / rate
    half = t >= 0.06
    frequency = np.where(half, 1320.0, 880.0 * 2.0 ** (t / 0.06 * 0.5))
    phase = 2.0 * np.pi * np.cumsum(frequency) / rate  # continuous through the glide
    tone = np.sign(np.sin(phase)) * 0.35 + np.sin(phase) * 0.4  # a little square: chiptune
    envelope = np.minimum(1.0, t / 0.003) * np.exp(-t / 0.05)
    envelope *= np.clip((0.15 - t) / 0.01, 0.0, 1.0)  # ends at exactly zero: no click
    return tone * envelope * 0.8


def make_music_loop(rate: int = SOUND_RATE) -> np.ndarray:
    """A seamless 4 s loop of plucked notes, as float samples in -1..1.

    Each note rings past its slot; what rings past the loop's end is added to its start,
    so playing the loop again and again is one unbroken piece.
    """
    beat = 60.0 / MUSIC_BPM
    length = int(round(MUSIC_BEATS * beat * rate))
    out = np.zeros(length)
    for start_beat, semitones, held in MUSIC_NOTES:
        frequency = 220.0 * 2.0 ** (semitones / 12.0)
        n = int(held * beat * rate * 1.5)  # rings on a little after the next note starts
        t = np.arange(n) / rate
        decay = 0.25 if semitones >= -3 else 0.9
        note = np.sin(2 * np.pi * frequency * t) + 0.3 * np.sin(4 * np.pi * frequency * t)
        note *= np.minimum(1.0, t / 0.005) * np.exp(-t / decay)
        note *= 0.22 if semitones >= -3 else 0.3
        at = (int(round(start_beat * beat * rate)) + np.arange(n)) % length
        np.add.at(out, at, note)
    return np.clip(out, -1.0, 1.0)


def save_wav(path: Path, samples: np.ndarray, rate: int = SOUND_RATE) -> None:
    """Write 16-bit mono PCM with the standard library: the same bytes on every machine."""
    path.parent.mkdir(parents=True, exist_ok=True)
    pcm = np.round(np.clip(samples, -1.0, 1.0) * 32767.0).astype("<i2")
    with wave.open(str(path), "wb") as out:
        out.setnchannels(1)
        out.setsampwidth(2)
        out.setframerate(rate)
        out.writeframes(pcm.tobytes())


def save_ogg(path: Path, samples: np.ndarray, rate: int = SOUND_RATE) -> None:
    """Write OGG Vorbis at a low quality setting: music for a demo, a few KB a second."""
    import soundfile  # only the sound assets need it

    path.parent.mkdir(parents=True, exist_ok=True)
    soundfile.write(str(path), samples, rate, format="OGG", subtype="VORBIS", compression_level=0.9)


SOUND_FILES: tuple[tuple[str, Callable[[], np.ndarray]], ...] = (
    ("sounds/pickup.wav", make_pickup_blip),
    ("sounds/music.ogg", make_music_loop),
)


def generate_sounds(out_dir: Path, progress: Progress | None = print) -> list[Path]:
    """Write the sounds under ``out_dir``; returns their paths in order."""
    written: list[Path] = []
    for relative, produce in SOUND_FILES:
        path = Path(out_dir) / relative
        samples = produce()
        (save_wav if path.suffix == ".wav" else save_ogg)(path, samples)
        written.append(path)
        if progress is not None:
            seconds = len(samples) / SOUND_RATE
            progress(f"{relative}  {seconds:.2f} s  {path.stat().st_size} bytes")
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output directory")
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED, help="random seed")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    paths = generate_all(args.out, args.seed) + generate_sounds(args.out)
    print(f"wrote {len(paths)} files to {args.out} in {time.perf_counter() - start:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
