"""The sunset cube map the gallery's mirror shows: reproducible, small, and seamless."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from engine.math3d import CUBE_FACE_NAMES
from tests.conftest import ASSETS
from tests.support.cube_reference import cube_lookup
from tools import make_sunset

SUNSET = ASSETS / "cubemaps" / "sunset"


def faces(folder: Path) -> list[np.ndarray]:
    return [np.asarray(Image.open(folder / f"{n}.png").convert("RGB")) for n in CUBE_FACE_NAMES]


def test_regenerating_reproduces_the_committed_faces(tmp_path: Path):
    make_sunset.generate(tmp_path)
    for name, made, committed in zip(CUBE_FACE_NAMES, faces(tmp_path), faces(SUNSET), strict=True):
        assert made.shape == committed.shape == (256, 256, 3), name
        assert np.array_equal(made, committed), f"face {name} differs from the committed one"


def test_the_cube_map_is_small():
    total = sum((SUNSET / f"{n}.png").stat().st_size for n in CUBE_FACE_NAMES)
    assert total < 400_000


def test_faces_agree_with_the_direction_function_under_the_gl_lookup():
    """Sample the faces as GL does (spec table, independent of the engine) in random
    directions: each face must hold the colour of the direction it is looked up in, so
    no face is flipped or swapped and the edges meet."""
    rng = np.random.default_rng(7)
    directions = rng.normal(size=(40_000, 3))
    directions /= np.linalg.norm(directions, axis=-1, keepdims=True)
    face, s, t = cube_lookup(directions)
    stack = np.stack(faces(SUNSET)).astype(np.float64)
    size = stack.shape[1]
    col = np.clip((s * size).astype(int), 0, size - 1)
    row = np.clip((t * size).astype(int), 0, size - 1)  # row 0 is uploaded first: t = 0
    sampled = stack[face, row, col]
    expected = make_sunset.sunset_colour(directions, make_sunset.DEFAULT_SEED) * 255.0
    error = np.abs(sampled - expected).max(axis=-1)
    # Nearest-texel sampling is off by up to half a texel; only sharp features (stars,
    # the sun's rim, the skyline) differ much.
    assert np.median(error) < 2.0
    assert np.percentile(error, 99) < 40.0
    near_edges = (np.minimum(s, 1 - s) < 1.5 / size) | (np.minimum(t, 1 - t) < 1.5 / size)
    assert near_edges.sum() > 500 and np.median(error[near_edges]) < 2.0


def test_the_sunset_is_warm_and_unlike_the_day_sky():
    sunset = np.stack(faces(SUNSET)).astype(np.float64)
    sky = np.stack(faces(ASSETS / "cubemaps" / "sky")).astype(np.float64)
    sides, horizon = [0, 1, 4, 5], slice(96, 128)  # rows just above the horizon
    warm = sunset[sides, horizon].mean(axis=(0, 1, 2))
    day = sky[sides, horizon].mean(axis=(0, 1, 2))
    assert warm[0] > warm[2] + 30 and day[2] > day[0]
