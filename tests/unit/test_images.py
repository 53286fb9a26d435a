"""File loading: heightmaps (.raw, 8/16-bit PNG), textures and cube faces, and bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from engine.errors import ResourceError
from engine.resources import images
from engine.resources.finder import AssetFinder


def test_raw_heightmap_infers_its_size(tmp_path: Path):
    data = (np.arange(257 * 257) % 256).astype(np.uint8)
    path = tmp_path / "terrain.raw"
    path.write_bytes(data.tobytes())
    heights = images.load_heightmap(path)
    assert heights.shape == (257, 257)
    assert heights[1, 0] == data[257]  # rows are z, row-major like the tutorial's file


def test_raw_heightmap_of_wrong_size_names_the_file(tmp_path: Path):
    path = tmp_path / "bad.raw"
    path.write_bytes(b"\0" * 1000)
    with pytest.raises(ResourceError, match=r"bad\.raw.*N\*N.*1000"):
        images.load_heightmap(path)


def test_png_heightmaps_8_and_16_bit_agree(tmp_path: Path):
    values = np.linspace(0, 255, 33 * 33).reshape(33, 33).round().astype(np.uint8)
    Image.fromarray(values, "L").save(tmp_path / "h8.png")
    Image.fromarray(values.astype(np.uint16) * 257).save(tmp_path / "h16.png")
    h8 = images.load_heightmap(tmp_path / "h8.png")
    h16 = images.load_heightmap(tmp_path / "h16.png")
    assert h8.shape == h16.shape == (33, 33)
    assert np.allclose(h8, values) and np.allclose(h16, values, atol=1e-3)


def test_colour_png_is_not_a_heightmap(tmp_path: Path):
    Image.new("RGB", (8, 8)).save(tmp_path / "rgb.png")
    with pytest.raises(ResourceError, match=r"rgb\.png.*grayscale"):
        images.load_heightmap(tmp_path / "rgb.png")


@pytest.mark.parametrize("suffix", [".png", ".jpg", ".tga"])
def test_textures_load_in_every_tutorial_format(tmp_path: Path, suffix: str):
    pixels = np.zeros((16, 16, 3), np.uint8)
    pixels[:8] = (255, 0, 0)  # top half red: survives JPEG's blur
    path = tmp_path / f"t{suffix}"
    Image.fromarray(pixels).save(path)
    loaded = images.load_image(path)
    assert loaded.shape == (16, 16, 3)
    assert loaded[0, 0, 0] > 200 and loaded[-1, 0, 0] < 50  # top row first


def test_missing_texture_names_the_path(tmp_path: Path):
    finder = AssetFinder([tmp_path])
    with pytest.raises(ResourceError, match=r"textures/nope\.png.*not found.*searched"):
        finder.find("textures/nope.png")


def test_corrupt_texture_names_the_file(tmp_path: Path):
    path = tmp_path / "broken.png"
    path.write_bytes(b"\x89PNG not really")
    with pytest.raises(ResourceError, match=r"broken\.png.*not a readable image"):
        images.load_image(path)


def write_faces(folder: Path, sizes) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, size in zip(("px", "nx", "py", "ny", "pz", "nz"), sizes, strict=True):
        path = folder / f"{name}.png"
        Image.new("RGB", size, (10, 20, 30)).save(path)
        paths.append(path)
    return paths


def test_cube_faces_of_different_sizes_are_rejected(tmp_path: Path):
    paths = write_faces(tmp_path / "sky", [(8, 8)] * 4 + [(16, 16), (8, 8)])
    with pytest.raises(ResourceError, match=r"pz\.png.*16x16.*8x8"):
        images.load_cube_faces(paths)


def test_non_square_cube_face_is_rejected(tmp_path: Path):
    paths = write_faces(tmp_path / "sky", [(8, 8), (8, 4)] + [(8, 8)] * 4)
    with pytest.raises(ResourceError, match=r"nx\.png.*8x4.*square"):
        images.load_cube_faces(paths)


@pytest.mark.parametrize("bad", ["../outside.png", "/etc/passwd", "a/../../b.png", ""])
def test_finder_rejects_paths_outside_the_roots(tmp_path: Path, bad: str):
    with pytest.raises(ResourceError):
        AssetFinder([tmp_path]).find(bad)


def test_finder_mounts_a_folder_by_alias(tmp_path: Path):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "px.png").write_bytes(b"x")
    finder = AssetFinder([tmp_path / "empty"])
    finder.mount("sky", tmp_path / "mine")
    assert finder.find("sky:px.png") == (tmp_path / "mine" / "px.png").resolve()
    with pytest.raises(ResourceError):
        finder.find("sky:../x")
