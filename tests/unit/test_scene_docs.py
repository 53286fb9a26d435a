"""docs/authoring.md stays true: its examples load, and it names every component field."""

from __future__ import annotations

import re
from pathlib import Path

from PIL import Image

from engine.resources.cube_faces import MANIFEST, faces_in_folder
from engine.scene import loads_scene
from engine.scene.schema import COMPONENT_SPECS
from tests.conftest import ASSETS, REPO, SHADERS

DOC = (REPO / "docs" / "authoring.md").read_text()
TOML = re.findall(r"```toml\n(.*?)```", DOC, re.S)
MANIFESTS = [b for b in TOML if b.startswith("# assets/cubemaps/")]  # cubemap.toml files
BLOCKS = [b for b in TOML if b not in MANIFESTS]  # scene files


def load(text: str, tmp_path: Path):
    path = tmp_path / "levels" / "pond.toml"
    path.parent.mkdir(exist_ok=True)
    return loads_scene(text, path=path, asset_roots=[ASSETS], shader_roots=[SHADERS])


def test_the_first_scene_loads_as_written(tmp_path: Path):
    scene = load(BLOCKS[0], tmp_path)
    assert scene.names() == ["camera", "sky", "sun", "ground"]
    assert scene.entity("camera").components["camera"]["fov"] == 45.0  # the default it cites


def test_the_added_entities_and_the_prefab_load_into_it(tmp_path: Path):
    first = BLOCKS[0].replace('"terrain", "water"]', '"terrain", "lit", "reflective", "water"]')
    scene = load("\n".join([first, *BLOCKS[1:5]]), tmp_path)
    assert {"crate", "high-pool", "mirror", "column-1", "column-6"} <= set(scene.names())
    assert scene.entity("column-1").components["transform"]["scale"] == [14.0, 70.0, 14.0]
    assert scene.entity("crate").components["material"]["double_sided"] is False


def test_the_reference_names_every_component_and_field():
    for spec in COMPONENT_SPECS:
        assert f"`{spec.key}`" in DOC, spec.key
        for field in spec.fields:
            assert f"`{field.key}`" in DOC, f"{spec.key}.{field.key}"


def test_the_cube_map_manifest_maps_the_tutorials_pack(tmp_path: Path):
    (manifest,) = MANIFESTS
    for word in ("west", "east", "up", "down", "south", "north"):
        Image.new("RGB", (4, 4)).save(tmp_path / f"rusted_{word}.jpg", format="JPEG")
    (tmp_path / MANIFEST).write_text(manifest)
    faces = faces_in_folder(tmp_path)
    assert [p.name for p in faces.paths][:2] == ["rusted_west.jpg", "rusted_east.jpg"]
    assert faces.turns == (0, 0, 1, 0, 0, 0)


def test_the_reflections_example_loads_with_every_feature_on(tmp_path: Path):
    (block,) = [b for b in BLOCKS if "planar_reflection = true" in b]
    scene = load(block.replace("[scene]", '[scene]\nname = "pond"\nversion = 1'), tmp_path)
    water = scene.entity("lake").components["water"]
    assert water["planar_reflection"] and water["fresnel"] and water["shore_depth"] == 20.0
    globe = scene.entity("globe").components
    assert globe["material"]["cubemaps"]["u_cube"] == "probe:globe"
    assert globe["reflection_probe"]["update"] == "once"
    assert scene.entity("render-settings").components["antialiasing"]["samples"] == 4
    assert scene.passes is not None and "reflection_probes" in scene.passes


def test_the_sound_example_loads_with_the_projects_sounds(tmp_path: Path):
    (block,) = [b for b in BLOCKS if "[entities.sound]" in b or "sound = {" in b]
    scene = load(block, tmp_path)
    music = scene.entity("music").components["sound"]
    assert music["stream"] and music["loop"] and music["volume"] == 0.5
    bell = scene.entity("buoy-bell").components["sound"]
    assert bell["positional"] and bell["min_distance"] == 15.0 and bell["autoplay"]


def test_the_hud_example_loads(tmp_path: Path):
    (block,) = [b for b in BLOCKS if 'name = "score"' in b]
    scene = load(block, tmp_path)
    assert scene.names() == ["score", "timer", "prompt", "crate-icon"]
    assert scene.entity("prompt").components["text"]["wrap"] == 240.0
    assert scene.entity("crate-icon").components["image"]["size"] == [32.0, 32.0]
