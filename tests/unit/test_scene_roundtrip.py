"""Saving: load -> save -> load gives the same world; code-made entities save too."""

from __future__ import annotations

import logging
import tomllib
from pathlib import Path

import numpy as np
import pytest

from engine.components import (
    Camera,
    FlyCamera,
    Light,
    Material,
    Mesh,
    Name,
    PassSettings,
    Prefab,
    Reflective,
    Transform,
)
from engine.errors import SceneError
from engine.scene import (
    Scene,
    dumps_scene,
    load_scene,
    loads_scene,
    save_scene,
    scene_from_world,
    world_snapshot,
)
from engine.world import World
from tests.conftest import ASSETS, REPO, SHADERS

LEVELS = REPO / "game" / "levels"
PASSES = [
    "sun_shadows",
    "skybox",
    "terrain",
    "lit",
    "water",
    "reflective",
    "vignette",
    "planar_reflection",
    "reflection_probes",
    "scene_depth",
]


def reload(text: str, path: Path | None = None) -> Scene:
    return loads_scene(text, path=path, asset_roots=[ASSETS], shader_roots=[SHADERS], passes=PASSES)


def fresh_world_from(scene: Scene) -> World:
    world = World()
    scene.instantiate(world)
    return world


@pytest.mark.parametrize("name", ["demo.toml", "gallery.toml"])
def test_load_save_load_gives_the_same_world(name: str, tmp_path: Path):
    scene = load_scene(LEVELS / name, asset_roots=[ASSETS], shader_roots=[SHADERS])
    first = fresh_world_from(scene)
    try:
        saved = save_scene(scene_from_world(first, like=scene), tmp_path / name)
        again = load_scene(saved, asset_roots=[ASSETS], shader_roots=[SHADERS])
        second = fresh_world_from(again)
        try:
            assert world_snapshot(second) == world_snapshot(first)
            assert again.passes == scene.passes and again.prefabs == scene.prefabs
            assert again.resources == scene.resources and again.name == scene.name
        finally:
            second.delete()
    finally:
        first.delete()


def test_saved_prefab_instances_keep_the_prefab_and_write_only_overrides(world: World):
    scene = load_scene(LEVELS / "gallery.toml", asset_roots=[ASSETS], shader_roots=[SHADERS])
    scene.instantiate(world)
    document = tomllib.loads(dumps_scene(scene_from_world(world, like=scene)))
    entities = {e["name"]: e for e in document["entities"]}
    assert entities["column-2"] == {
        "name": "column-2",
        "prefab": "column",
        "transform": {"position": [1800.0, 208.0, 3520.0]},
    }
    assert set(entities["column-6"]["transform"]) == {"position", "scale"}
    assert entities["lamp-red"]["light"] == {
        "position": [1700.0, 230.0, 3560.0],
        "colour": [1.0, 0.25, 0.2, 1.0],
    }
    assert "column" in document["prefabs"] and "lamp" in document["prefabs"]


def test_entities_made_and_changed_in_code_save_and_load_back(world: World, tmp_path: Path):
    scene = load_scene(LEVELS / "demo.toml", asset_roots=[ASSETS], shader_roots=[SHADERS])
    ids = scene.instantiate(world)
    world.component(ids["sun-lamp"], Light).radius = 3000.0
    world.component(ids["camera"], Camera).position[:] = (10.0, 20.0, 30.0)
    world.create_entity(
        Name("ball"),
        Transform(position=(2000.0, 300.0, 3000.0), scale=(50.0, 50.0, 50.0)),
        Mesh("sphere", params={"segments": 32, "rings": 16}),
        Material(program="reflective", cubemaps={"u_cube": "cubemaps/sunset"}),
        Reflective(tint=(0.9, 0.8, 0.7)),
    )
    world.create_entity(Name("fog"), PassSettings("vignette", {"strength": 0.5}))
    world.delete_entity(ids["water"])
    saved = save_scene(scene_from_world(world, like=scene), tmp_path / "edited.toml")
    again = fresh_world_from(reload(saved.read_text(), saved))
    try:
        assert world_snapshot(again) == world_snapshot(world)
        snapshot = world_snapshot(again)
        assert "water" not in snapshot
        assert snapshot["sun-lamp"]["light"]["radius"] == 3000.0
        assert snapshot["camera"]["camera"]["position"] == [10.0, 20.0, 30.0]
        assert snapshot["ball"]["reflective"]["tint"] == [0.9, 0.8, 0.7]
        assert snapshot["fog"]["pass_settings"] == {"pass": "vignette", "values": {"strength": 0.5}}
    finally:
        again.delete()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp file left


def test_a_prefab_component_removed_in_code_saves_as_false(world: World):
    scene = load_scene(LEVELS / "gallery.toml", asset_roots=[ASSETS], shader_roots=[SHADERS])
    ids = scene.instantiate(world)
    world.remove_component(ids["column-3"], Material)
    text = dumps_scene(scene_from_world(world, like=scene))
    column = next(e for e in tomllib.loads(text)["entities"] if e["name"] == "column-3")
    assert column["material"] is False
    again = fresh_world_from(reload(text))
    try:
        assert world_snapshot(again)["column-3"] == world_snapshot(world)["column-3"]
    finally:
        again.delete()


def test_a_world_built_from_nothing_saves_with_its_resources(world: World):
    world.create_entity(Name("eye"), Camera(position=(1.0, 2.0, 3.0), fov=60.0))
    world.create_entity(
        Name("ground"),
        Transform(),
        Mesh("heightmap", "heightmaps/terrain.raw"),
        Material(program="terrain", textures={"u_diffuse": "textures/rock.png"}),
    )
    scene = scene_from_world(world, name="tiny")
    assert scene.resources.textures == ["textures/rock.png"]
    assert scene.resources.heightmaps == ["heightmaps/terrain.raw"]
    assert scene.resources.shaders == ["terrain"]
    text = dumps_scene(scene)
    assert 'name = "tiny"' in text
    assert "position = [1.0, 2.0, 3.0]" in text  # short arrays fold onto one line
    again = fresh_world_from(reload(text))
    try:
        assert world_snapshot(again) == world_snapshot(world)
    finally:
        again.delete()


def test_float32_values_save_as_the_short_decimal(world: World):
    world.create_entity(Name("t"), Transform(position=(0.1, 106.66666666666667, 1e-3)))
    text = dumps_scene(scene_from_world(world))
    assert "position = [0.1, 106.666664, 0.001]" in text


def test_saving_needs_a_unique_name_for_every_entity(world: World):
    world.create_entity(Name("a"), Camera())
    nameless = world.create_entity(Light())
    with pytest.raises(SceneError, match=f"entity {nameless} has no Name"):
        scene_from_world(world)
    world.delete_entity(nameless)
    world.create_entity(Name("a"), Light())
    with pytest.raises(SceneError, match="two entities are named 'a'"):
        scene_from_world(world)


def test_runtime_components_are_left_out_with_a_warning(
    world: World, caplog: pytest.LogCaptureFixture
):
    world.create_entity(Name("eye"), Camera(), FlyCamera())
    with caplog.at_level(logging.WARNING, logger="engine.scene.saver"):
        scene = scene_from_world(world)
    assert "FlyCamera" in caplog.text
    assert set(scene.entity("eye").components) == {"camera"}


def test_an_unknown_prefab_cannot_be_saved(world: World):
    world.create_entity(Name("x"), Prefab("ghost"), Light())
    with pytest.raises(SceneError, match="prefab 'ghost', which the scene does not define"):
        dumps_scene(scene_from_world(world))


def test_uniform_kinds_survive_a_round_trip(world: World):
    world.create_entity(
        Name("m"),
        Material(
            program="terrain",
            uniforms={
                "u_count": 3,
                "u_flag": True,
                "u_scale": 0.5,
                "u_rgb": (0.1, 0.2, 0.3),
                "u_matrix": np.identity(4, dtype=np.float32),
            },
            texture_matrix=np.diag([2.0, 2.0, 1.0, 1.0]).astype(np.float32),
        ),
    )
    text = dumps_scene(scene_from_world(world))
    again = fresh_world_from(reload(text))
    try:
        assert world_snapshot(again) == world_snapshot(world)
        material = next(m for _, m in again.query_component(Material))
        assert material.uniforms["u_count"] == 3 and material.uniforms["u_flag"] is True
        assert material.texture_matrix[0, 0] == 2.0
    finally:
        again.delete()


def test_saving_keeps_a_shareable_file_mode(tmp_path: Path):
    scene = load_scene(LEVELS / "demo.toml", asset_roots=[ASSETS], shader_roots=[SHADERS])
    target = tmp_path / "mine.toml"
    target.write_text("")
    target.chmod(0o644)
    save_scene(scene, target)
    assert target.stat().st_mode & 0o777 == 0o644
    fresh = save_scene(scene, tmp_path / "new.toml")
    assert fresh.stat().st_mode & 0o044, "a new scene file is readable by others (umask)"


def test_run_time_entities_are_not_saved(tmp_path: Path):
    from engine.components import FrameStats, OverlayState

    scene = load_scene(LEVELS / "demo.toml", asset_roots=[ASSETS], shader_roots=[SHADERS])
    world = fresh_world_from(scene)
    try:
        world.create_entity(Name("app-overlay"), OverlayState(), FrameStats())
        saved = save_scene(scene_from_world(world, like=scene), tmp_path / "out.toml")
        assert "app-overlay" not in saved.read_text()
        again = fresh_world_from(load_scene(saved, asset_roots=[ASSETS], shader_roots=[SHADERS]))
        try:
            assert len(again.entities()) == len(world.entities()) - 1
        finally:
            again.delete()
    finally:
        world.delete()
