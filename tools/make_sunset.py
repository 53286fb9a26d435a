"""Generate the ``sunset`` cube map: a second sky for mirrors and portals to show.

The gallery scene's mirror reflects a different cube map than the background (the
tutorial's Further Work 2); this makes one that looks nothing like the blue day sky: a low
sun, an orange horizon under a violet sky, lit cloud streaks, a few stars and dark hills.
Every texel's colour is a pure function of its direction, taken from
``engine.math3d.cube_face_directions``, so the faces meet without seams; all randomness
comes from one seeded generator, so the files are reproducible pixel for pixel.

Run ``python tools/make_sunset.py [--out DIR] [--size N] [--seed N]``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from PIL import Image

REPO_ROOT = Path(__file__).resolve().parent.parent
if str(REPO_ROOT) not in sys.path:  # allow running as a plain script from anywhere
    sys.path.insert(0, str(REPO_ROOT))

from engine.math3d import CUBE_FACE_NAMES, cube_face_directions  # noqa: E402

DEFAULT_SEED = 1717
DEFAULT_SIZE = 256
DEFAULT_OUT = REPO_ROOT / "assets" / "cubemaps" / "sunset"
SUN = np.array([0.80, 0.07, -0.60]) / np.linalg.norm([0.80, 0.07, -0.60])
LATTICE = 64  # periodic noise lattice: large enough that no repeat shows


def _fade(t: np.ndarray) -> np.ndarray:
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)


def value_noise(table: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Smooth 3-D value noise in [-1, 1] at points p (n, 3), from a periodic lattice."""
    base = np.floor(p)
    f = _fade(p - base)
    i = base.astype(np.int64) % LATTICE
    j = (i + 1) % LATTICE
    out = np.zeros(p.shape[0])
    for cx in (0, 1):
        ix = j[:, 0] if cx else i[:, 0]
        wx = f[:, 0] if cx else 1.0 - f[:, 0]
        for cy in (0, 1):
            iy = j[:, 1] if cy else i[:, 1]
            wy = f[:, 1] if cy else 1.0 - f[:, 1]
            for cz in (0, 1):
                iz = j[:, 2] if cz else i[:, 2]
                wz = f[:, 2] if cz else 1.0 - f[:, 2]
                out += table[ix, iy, iz] * wx * wy * wz
    return out


def fbm(table: np.ndarray, p: np.ndarray, octaves: int, gain: float = 0.5) -> np.ndarray:
    total = np.zeros(p.shape[0])
    amplitude, norm = 1.0, 0.0
    for k in range(octaves):
        # each octave shifted so the lattice points of one never line up with the next
        total += amplitude * value_noise(table, p * 2.0**k + 17.3 * k)
        norm += amplitude
        amplitude *= gain
    return total / norm


def smoothstep(edge0: float, edge1: float, x: np.ndarray) -> np.ndarray:
    t = np.clip((x - edge0) / (edge1 - edge0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def ramp(t: np.ndarray, stops: list[tuple[float, tuple[float, float, float]]]) -> np.ndarray:
    """Piecewise-linear colour ramp over t."""
    positions = [s for s, _ in stops]
    return np.stack([np.interp(t, positions, [c[k] for _, c in stops]) for k in range(3)], axis=-1)


def _tables(seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {
        name: rng.uniform(-1.0, 1.0, (LATTICE,) * 3)
        for name in ("clouds", "hills", "stars", "waves")
    }


def sky_colour(d: np.ndarray, tables: dict[str, np.ndarray]) -> np.ndarray:
    """The sky above the horizon (directions with y >= 0): gradient, sun, clouds, stars."""
    y = np.clip(d[:, 1], 0.0, 1.0)
    elevation = np.arcsin(y)
    to_sun = np.arccos(np.clip(d @ SUN, -1.0, 1.0))
    t = np.clip(elevation / (0.5 * np.pi), 0.0, 1.0) ** 0.55
    rgb = ramp(
        t,
        [
            (0.0, (1.00, 0.55, 0.22)),
            (0.12, (0.92, 0.38, 0.30)),
            (0.35, (0.52, 0.22, 0.42)),
            (0.70, (0.18, 0.10, 0.32)),
            (1.0, (0.05, 0.04, 0.16)),
        ],
    )
    glow = 0.55 * np.exp(-to_sun / 0.30) + 0.6 * np.exp(-to_sun / 0.06)
    rgb += glow[:, None] * np.array([1.0, 0.70, 0.30])

    # Streaky clouds on a plane overhead, stretched along one axis, lit from below by the sun.
    q = d / (y[:, None] + 0.12)
    streak = np.stack([q[:, 0] * 0.9, q[:, 2] * 3.2, np.zeros(q.shape[0])], axis=-1) + 5.0
    cover = smoothstep(0.05, 0.45, fbm(tables["clouds"], streak, 5))
    cover *= smoothstep(0.02, 0.12, y) * smoothstep(0.85, 0.45, y)
    warm = np.exp(-to_sun / 0.7)[:, None]
    cloud_rgb = (1.0 - warm) * np.array([0.30, 0.14, 0.30]) + warm * np.array([1.0, 0.52, 0.40])
    rgb = rgb * (1.0 - cover[:, None]) + cloud_rgb * cover[:, None]

    # A few stars where the sky is dark, faded where clouds are.
    high = y > 0.35
    spark = value_noise(tables["stars"], d[high] * 90.0 + 3.0)
    star = smoothstep(0.80, 0.95, spark) * smoothstep(0.35, 0.7, y[high]) * (1.0 - cover[high])
    rgb[high] += star[:, None] * np.array([0.9, 0.9, 1.0])

    disc = smoothstep(np.radians(2.6), np.radians(2.2), to_sun)
    return rgb * (1.0 - disc[:, None]) + disc[:, None] * np.array([1.0, 0.93, 0.70])


def sunset_colour(d: np.ndarray, seed: int) -> np.ndarray:
    """RGB in [0, 1] for unit directions d (n, 3): a pure function of the direction.

    Above the horizon the sky; below it a calm sea that mirrors the sky (its waves tilt
    the mirrored direction, so the sun's reflection breaks into a glittering path); dark
    headlands stand on the horizon in some directions.
    """
    tables = _tables(seed)
    y = d[:, 1]
    elevation = np.arcsin(np.clip(y, -1.0, 1.0))
    rgb = np.empty_like(d)
    up = y >= 0.0
    rgb[up] = sky_colour(d[up], tables)

    down = ~up
    depth = -y[down]
    # Waves on the sea plane: the nearer (steeper down), the larger they look.
    plane = d[down][:, [0, 2]] / (depth[:, None] + 0.02)
    wave_p = np.stack([plane[:, 0] * 6.0, plane[:, 1] * 6.0, np.full(plane.shape[0], 1.5)], -1)
    tilt = 0.035 * fbm(tables["waves"], wave_p, 3)
    mirrored = d[down] * np.array([1.0, -1.0, 1.0])
    mirrored[:, 1] = np.abs(mirrored[:, 1] + tilt)
    mirrored /= np.linalg.norm(mirrored, axis=-1, keepdims=True)
    fresnel = 0.2 + 0.7 * (1.0 - np.clip(depth, 0.0, 1.0)) ** 5
    rgb[down] = sky_colour(mirrored, tables) * fresnel[:, None] + np.array([0.02, 0.02, 0.05])

    # Headlands: a skyline height from the horizontal direction alone; below 0 is open sea.
    flat = d[:, [0, 2]] / np.maximum(np.linalg.norm(d[:, [0, 2]], axis=-1, keepdims=True), 1e-9)
    ridge_p = np.stack([flat[:, 0] * 4.0, flat[:, 1] * 4.0, np.full(d.shape[0], 2.5)], axis=-1)
    ridge = np.radians(-3.0 + 12.0 * (0.5 + 0.5 * fbm(tables["hills"], ridge_p + 9.0, 4)))
    land = smoothstep(0.002, -0.002, elevation - ridge) * smoothstep(-0.004, -0.001, elevation)
    to_sun = np.arccos(np.clip(d @ SUN, -1.0, 1.0))
    hill_rgb = np.array([0.09, 0.05, 0.09]) + (0.25 * np.exp(-to_sun / 0.25))[:, None] * np.array(
        [0.6, 0.25, 0.1]
    )
    return np.clip(rgb * (1.0 - land[:, None]) + hill_rgb * land[:, None], 0.0, 1.0)


def make_face(face: int, size: int = DEFAULT_SIZE, seed: int = DEFAULT_SEED) -> np.ndarray:
    """One face as uint8 RGB, row 0 at the top, in the engine's face-direction table."""
    directions = cube_face_directions(face, size).reshape(-1, 3)
    rgb = sunset_colour(directions, seed).reshape(size, size, 3)
    return np.round(rgb * 255.0).astype(np.uint8)


def generate(out: Path, size: int = DEFAULT_SIZE, seed: int = DEFAULT_SEED) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for index, name in enumerate(CUBE_FACE_NAMES):
        path = out / f"{name}.png"
        Image.fromarray(make_face(index, size, seed), "RGB").save(path, optimize=True)
        written.append(path)
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--size", type=int, default=DEFAULT_SIZE)
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED)
    args = parser.parse_args(argv)
    for path in generate(args.out, args.size, args.seed):
        print(f"wrote {path} ({path.stat().st_size // 1024} KB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
