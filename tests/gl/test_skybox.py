"""The sky pass against an independent numpy model of the GL cube-map lookup."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from game.demo import CameraStart
from game.still import StillOptions, render_still
from tests.support.cube_reference import cube_lookup, pixel_directions

FACE_SIZE = 64
FACE_CODE = [20, 60, 100, 140, 180, 220]  # blue channel tells the face apart


@pytest.fixture(scope="module")
def coded_sky(tmp_path_factory) -> Path:
    """Six different faces: red = 255 s, green = 255 t, blue = a code for the face."""
    folder = tmp_path_factory.mktemp("coded-sky")
    centres = (np.arange(FACE_SIZE) + 0.5) / FACE_SIZE
    s, t = np.meshgrid(centres, centres)  # row 0 of the image is t near 0
    for face, name in enumerate(("px", "nx", "py", "ny", "pz", "nz")):
        pixels = np.stack([s * 255, t * 255, np.full_like(s, FACE_CODE[face])], axis=-1)
        Image.fromarray(pixels.round().astype(np.uint8)).save(folder / f"{name}.png")
    return folder


ORIENTATIONS = [
    (0.0, 0.0, 45.0),
    (90.0, 0.0, 45.0),
    (180.0, 0.0, 45.0),
    (-90.0, 0.0, 45.0),
    (0.0, 90.0, 45.0),  # straight up
    (0.0, -90.0, 45.0),  # straight down
    (37.0, 25.0, 45.0),
    (200.0, -40.0, 70.0),
    (-135.0, 60.0, 100.0),
]


@pytest.mark.parametrize(("yaw", "pitch", "fov"), ORIENTATIONS)
def test_sky_matches_the_specification_lookup(coded_sky: Path, yaw, pitch, fov):
    width, height = 160, 96
    image = render_still(
        StillOptions(
            size=(width, height),
            camera=CameraStart((100.0, 200.0, 300.0), yaw, pitch, fov),
            passes=["skybox"],
            skybox_dir=coded_sky,
        )
    )
    got = np.asarray(image, dtype=np.float64)
    face, s, t = cube_lookup(pixel_directions(width, height, fov, yaw, pitch))
    # Away from face edges (where seamless filtering blends two faces) the sample is the
    # bilinear blend of texels whose values are linear in s and t: exactly 255 s, 255 t.
    margin = 1.5 / FACE_SIZE
    inside = (s > margin) & (s < 1 - margin) & (t > margin) & (t < 1 - margin)
    assert inside.mean() > 0.8
    expected_face = np.take(FACE_CODE, face)
    face_ok = np.abs(got[..., 2] - expected_face) <= 3
    coords_ok = (np.abs(got[..., 0] - 255 * s) <= 4) & (np.abs(got[..., 1] - 255 * t) <= 4)
    assert face_ok[inside].mean() > 0.995, "wrong cube face selected"
    assert coords_ok[inside].mean() > 0.99, "wrong coordinates within a face"


def test_sky_follows_field_of_view(coded_sky: Path):
    """A narrower fov magnifies: the same pixel sees a direction nearer the centre."""
    shots = [
        np.asarray(
            render_still(
                StillOptions(
                    size=(96, 96),
                    camera=CameraStart((0.0, 0.0, 0.0), 0.0, 0.0, fov),
                    passes=["skybox"],
                    skybox_dir=coded_sky,
                )
            ),
            dtype=np.float64,
        )
        for fov in (30.0, 80.0)
    ]
    # Looking down -Z: the nz face, whose s runs along -X. At the left edge, s is larger
    # with the wider fov (farther from the centre of the face).
    assert shots[0][48, 2, 0] < shots[1][48, 2, 0] - 20
