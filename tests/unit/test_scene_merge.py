"""apply_scene as a three-way merge: the file as loaded, the file as saved, the running game.

What the save changed is applied; what it left alone stays whatever the game made of it.
"""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

from engine.components import Camera, Light, Material, Mesh, Name, Prefab, Transform
from engine.scene import Scene, apply_scene, loads_scene
from engine.scene.live import merge3
from engine.world import World
from tests.conftest import ASSETS, SHADERS

LEVEL = """
[prefabs.crate]
mesh = { kind = "cube" }
material = { program = "lit", colour = [0.8, 0.8, 0.8, 1.0] }

[[entities]]
name = "camera"
camera = { position = [0.0, 100.0, 500.0], fov = 45.0 }

[[entities]]
name = "player"
transform = { position = [10.0, 0.0, 3553.0] }
mesh = { kind = "sphere" }
material = { program = "lit", uniforms = { u_shine = 2.0 } }
light = { radius = 50.0 }

[[entities]]
name = "crate-a"
prefab = "crate"
transform = { position = [1.0, 0.0, 0.0] }

[[entities]]
name = "crate-b"
prefab = "crate"
transform = { position = [2.0, 0.0, 0.0] }

[[entities]]
name = "crate-red"
prefab = "crate"
transform = { position = [3.0, 0.0, 0.0] }
material = { colour = [1.0, 0.0, 0.0, 1.0] }
"""


def load(text: str) -> Scene:
    return loads_scene(textwrap.dedent(text), asset_roots=[ASSETS], shader_roots=[SHADERS])


def ids(world: World) -> dict[str, int]:
    return {name.value: entity for entity, name in world.query_component(Name)}


@pytest.fixture
def game(world: World) -> tuple[World, Scene]:
    loaded = load(LEVEL)
    loaded.instantiate(world)
    return world, loaded


def position(world: World, name: str) -> list[float]:
    return [float(v) for v in world.component(ids(world)[name], Transform).position]


def test_a_system_moved_entity_stays_when_something_else_changes(game):
    world, loaded = game
    world.component(ids(world)["player"], Transform).position[2] = 3420.0  # the game moved it
    edited = LEVEL.replace("radius = 50.0", "radius = 80.0")  # its own, unrelated field
    edited = edited.replace("[1.0, 0.0, 0.0]", "[1.5, 0.0, 0.0]")  # and another entity
    changes = apply_scene(world, load(edited), previous=loaded)
    assert position(world, "player") == [10.0, 0.0, 3420.0]
    assert world.component(ids(world)["player"], Light).radius == 80.0
    assert position(world, "crate-a") == [1.5, 0.0, 0.0]
    assert sorted(changes.updated) == ["crate-a", "player"]
    assert changes.summary().startswith("0 added, 0 removed, 2 updated (")
    assert "player.light.radius" in changes.summary()
    assert "player.transform" not in changes.summary()


def test_a_transform_changed_in_the_file_is_applied(game):
    world, loaded = game
    player = world.component(ids(world)["player"], Transform)
    player.position[2] = 3420.0
    player.scale[:] = 2.0  # the game also grew it: the save does not touch scale
    edited = LEVEL.replace("[10.0, 0.0, 3553.0]", "[10.0, 0.0, 3600.0]")
    edited = edited.replace("[2.0, 0.0, 0.0]", "[2.0, 5.0, 0.0]")
    changes = apply_scene(world, load(edited), previous=loaded)
    assert world.component(ids(world)["player"], Transform) is player  # same live object
    assert position(world, "player") == [10.0, 0.0, 3600.0]  # the file changed it: the file wins
    assert [float(v) for v in player.scale] == [2.0, 2.0, 2.0]
    assert position(world, "crate-b") == [2.0, 5.0, 0.0]
    assert changes.fields == ["player.transform.position", "crate-b.transform.position"]


def test_a_prefab_change_reaches_its_entities_unless_they_override_it(game):
    world, loaded = game
    crate_b = world.component(ids(world)["crate-b"], Material)
    crate_b.colour = (0.0, 0.0, 1.0, 1.0)  # the game painted crate-b blue
    crate_b.uniforms = {"u_glow": 1.0}  # and gave it a uniform of its own
    edited = LEVEL.replace("colour = [0.8, 0.8, 0.8, 1.0]", "colour = [0.2, 0.9, 0.2, 1.0]")
    edited = edited.replace('mesh = { kind = "cube" }', 'mesh = { kind = "sphere" }')
    changes = apply_scene(world, load(edited), previous=loaded)
    green = (pytest.approx(0.2), pytest.approx(0.9), pytest.approx(0.2), 1.0)
    assert world.component(ids(world)["crate-a"], Material).colour == green
    # The save changed crate-b's colour too (through its prefab): the file wins there, and
    # the uniform the game gave it stays.
    assert crate_b.colour == green and crate_b.uniforms == {"u_glow": 1.0}
    # crate-red overrides the colour: the prefab's change is no change for it.
    assert world.component(ids(world)["crate-red"], Material).colour == (1.0, 0.0, 0.0, 1.0)
    for name in ("crate-a", "crate-b", "crate-red"):
        assert world.component(ids(world)[name], Mesh).kind == "sphere"
    assert sorted(changes.updated) == ["crate-a", "crate-b", "crate-red"]


def test_a_prefab_change_leaves_a_game_changed_field_the_file_did_not_change(game):
    world, loaded = game
    world.component(ids(world)["crate-a"], Material).double_sided = False  # the game's
    edited = LEVEL.replace('mesh = { kind = "cube" }', 'mesh = { kind = "sphere" }')
    apply_scene(world, load(edited), previous=loaded)
    crate = ids(world)["crate-a"]
    assert world.component(crate, Mesh).kind == "sphere"
    assert world.component(crate, Material).double_sided is False


def test_entities_the_game_made_survive_a_reload(game):
    world, loaded = game
    spawned = world.create_entity(Name("bullet-1"), Transform(position=(0.0, 1.0, 2.0)))
    helper = world.create_entity(Light(radius=1.0))
    edited = LEVEL.replace('name = "crate-b"', 'name = "crate-blue"')  # a rename
    changes = apply_scene(world, load(edited), previous=loaded)
    assert changes.removed == ["crate-b"] and changes.added == ["crate-blue"]
    assert ids(world)["bullet-1"] == spawned
    assert world.component(spawned, Transform).position[2] == 2.0
    assert world.component(helper, Light).radius == 1.0
    assert world.component(ids(world)["crate-blue"], Prefab).name == "crate"


def test_nested_tables_merge_key_by_key(game):
    world, loaded = game
    material = world.component(ids(world)["player"], Material)
    material.uniforms = {"u_shine": 2.0, "u_time": 7.5}  # a system's uniform
    edited = LEVEL.replace(
        "uniforms = { u_shine = 2.0 }", "uniforms = { u_shine = 4.0, u_tint = 1.0 }"
    )
    apply_scene(world, load(edited), previous=loaded)
    assert material.uniforms == {"u_shine": 4.0, "u_tint": 1.0, "u_time": 7.5}
    removed = edited.replace(
        "uniforms = { u_shine = 4.0, u_tint = 1.0 }", "uniforms = { u_tint = 1.0 }"
    )
    apply_scene(world, load(removed), previous=load(edited))
    assert material.uniforms == {"u_tint": 1.0, "u_time": 7.5}


def test_components_added_and_removed_in_the_file_and_by_the_game(game):
    world, loaded = game
    player = ids(world)["player"]
    crate = ids(world)["crate-a"]
    world.remove_component(crate, Mesh)  # the game took the crate's mesh away
    world.add_component(player, Camera(active=False))  # and gave the player a camera
    edited = LEVEL.replace("light = { radius = 50.0 }\n", "")
    edited = edited.replace('name = "camera"\n', 'name = "camera"\nlight = { radius = 9.0 }\n')
    changes = apply_scene(world, load(edited), previous=loaded)
    assert world.try_component(player, Light) is None
    assert world.component(ids(world)["camera"], Light).radius == 9.0
    assert world.try_component(crate, Mesh) is None  # the save did not change it
    assert world.try_component(player, Camera) is not None
    assert sorted(changes.updated) == ["camera", "player"]


def test_an_entity_the_game_deleted_comes_back_only_if_the_save_changed_it(game):
    world, loaded = game
    world.delete_entity(ids(world)["crate-a"])
    world.delete_entity(ids(world)["crate-b"])
    edited = LEVEL.replace("[2.0, 0.0, 0.0]", "[2.0, 0.0, 9.0]")
    changes = apply_scene(world, load(edited), previous=loaded)
    assert changes.added == ["crate-b"] and "crate-a" not in ids(world)
    assert position(world, "crate-b") == [2.0, 0.0, 9.0]


def test_an_unchanged_save_keeps_every_game_value(game):
    world, loaded = game
    camera = world.component(ids(world)["camera"], Camera)
    camera.position = (1.0, 2.0, 3.0)
    camera.fov = 80.0
    world.component(ids(world)["player"], Transform).rotation[1] = 45.0
    changes = apply_scene(world, load(LEVEL), previous=loaded)
    assert not changes and camera.fov == 80.0 and list(camera.position) == [1.0, 2.0, 3.0]
    assert world.component(ids(world)["player"], Transform).rotation[1] == 45.0


def test_the_active_camera_keeps_its_pose_and_follows_the_lens(game):
    world, loaded = game
    camera = world.component(ids(world)["camera"], Camera)
    camera.position = (1.0, 2.0, 3.0)
    edited = LEVEL.replace("[0.0, 100.0, 500.0], fov = 45.0", "[0.0, 0.0, 0.0], fov = 60.0")
    changes = apply_scene(world, load(edited), previous=loaded)
    assert list(camera.position) == [1.0, 2.0, 3.0] and camera.fov == 60.0
    assert changes.fields == ["camera.camera.fov"]


def test_merge3_compares_by_value():
    matrix = np.identity(4, dtype=np.float32)
    assert merge3([1.0, 2.0], [1.0, 2.0], "running") == "running"
    assert merge3([1.0, 2.0], [1.0, 3.0], "running") == [1.0, 3.0]
    assert merge3(matrix, matrix.copy(), "running") == "running"
    base = {"u_a": {"x": 1}, "u_b": 2}
    assert merge3(base, {"u_a": {"x": 1}, "u_b": 3}, {"u_a": {"x": 5}, "u_b": 2, "u_c": 0}) == {
        "u_a": {"x": 5},
        "u_b": 3,
        "u_c": 0,
    }


def test_a_saved_file_through_the_reloader_keeps_the_moved_player(tmp_path, world: World):
    """The reported case: the game moved the player to z 3420; saving the file for another
    entity's sake must not put it back at the file's 3553."""
    from engine.scene import SceneLoader
    from engine.scene.reload import SceneReloader

    path = tmp_path / "level.toml"
    path.write_text(textwrap.dedent(LEVEL))
    loader = SceneLoader([ASSETS], [SHADERS])
    first = loader.load(path)
    first.instantiate(world)
    reloader = SceneReloader(first, loader, world, debounce=0.0)
    world.component(ids(world)["player"], Transform).position[2] = 3420.0
    path.write_text(textwrap.dedent(LEVEL.replace("[3.0, 0.0, 0.0]", "[3.0, 1.0, 0.0]")))
    result = reloader.reload()  # what the watcher calls once the save settles
    assert result.ok and result.changes.updated == ["crate-red"]
    assert position(world, "player") == [10.0, 0.0, 3420.0]
    assert position(world, "crate-red") == [3.0, 1.0, 0.0]
    assert reloader.scene.entity("crate-red").components["transform"]["position"][1] == 1.0
