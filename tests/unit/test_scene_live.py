"""apply_scene: a running world follows an edited scene in place, by entity name."""

from __future__ import annotations

import textwrap

import numpy as np

from engine.components import Camera, FlyCamera, Light, Material, Name, Water
from engine.scene import Scene, apply_scene, loads_scene, world_snapshot
from engine.world import World
from tests.conftest import ASSETS, SHADERS

BASE = """
[prefabs.lamp]
light = { radius = 300.0 }

[[entities]]
name = "camera"
camera = { position = [0.0, 100.0, 500.0], yaw = 0.0, pitch = 0.0, fov = 45.0 }

[[entities]]
name = "lamp-a"
prefab = "lamp"
light = { position = [1.0, 2.0, 3.0] }

[[entities]]
name = "lamp-b"
prefab = "lamp"

[[entities]]
name = "pond"
transform = { position = [0.0, 10.0, 0.0], rotation = [90.0, 0.0, 0.0] }
mesh = { kind = "quad" }
water = {}

[entities.material]
program = "water"
cubemaps = { u_cube = "cubemaps/sky" }
blend = true
"""


def scene(text: str) -> Scene:
    return loads_scene(
        textwrap.dedent(text),
        asset_roots=[ASSETS],
        shader_roots=[SHADERS],
        passes=["skybox", "terrain", "water"],
    )


def ids(world: World) -> dict[str, int]:
    return {name.value: entity for entity, name in world.query_component(Name)}


def test_unchanged_scene_changes_nothing(world: World):
    scene(BASE).instantiate(world)
    before = ids(world)
    changes = apply_scene(world, scene(BASE))
    assert not changes and ids(world) == before


def test_entities_are_added_removed_and_updated_by_name(world: World):
    scene(BASE).instantiate(world)
    before = ids(world)
    lamp = world.component(before["lamp-a"], Light)
    edited = BASE.replace('name = "lamp-b"', 'name = "lamp-c"')
    edited = edited.replace("radius = 300.0", "radius = 450.0")
    changes = apply_scene(world, scene(edited))
    assert changes.added == ["lamp-c"] and changes.removed == ["lamp-b"]
    assert changes.updated == ["lamp-a"]
    after = ids(world)
    assert after["lamp-a"] == before["lamp-a"]  # same entity, same component object
    assert world.component(after["lamp-a"], Light) is lamp and lamp.radius == 450.0
    reference = fresh(edited)
    try:
        assert world_snapshot(world) == world_snapshot(reference)
    finally:
        reference.delete()


def fresh(text: str) -> World:
    world = World()
    scene(text).instantiate(world)
    return world


def test_the_active_camera_stays_where_the_player_moved_it(world: World):
    scene(BASE).instantiate(world)
    camera = world.component(ids(world)["camera"], Camera)
    camera.position[:] = (7.0, 8.0, 9.0)
    camera.yaw, camera.pitch = 33.0, -12.0
    edited = BASE.replace("fov = 45.0", "fov = 70.0")
    edited = edited.replace("[0.0, 100.0, 500.0]", "[1.0, 1.0, 1.0]")
    changes = apply_scene(world, scene(edited))
    assert changes.updated == ["camera"]
    assert world.component(ids(world)["camera"], Camera) is camera
    assert list(camera.position) == [7.0, 8.0, 9.0] and (camera.yaw, camera.pitch) == (33.0, -12.0)
    assert camera.fov == 70.0


def test_components_are_added_and_removed_and_runtime_ones_kept(world: World):
    scene(BASE).instantiate(world)
    pond = ids(world)["pond"]
    eye = ids(world)["camera"]
    world.add_component(eye, FlyCamera(speed=99.0))
    edited = BASE.replace("water = {}\n", "").replace(
        "camera = { position", "light = { radius = 5.0 }\ncamera = { position"
    )
    apply_scene(world, scene(edited))
    assert world.try_component(pond, Water) is None
    assert world.component(eye, Light).radius == 5.0
    assert world.component(eye, FlyCamera).speed == 99.0  # not the scene's to remove


def test_the_water_flow_keeps_its_texture_matrix(world: World):
    loaded = scene(BASE)
    loaded.instantiate(world)
    material = world.component(ids(world)["pond"], Material)
    material.texture_matrix = np.diag([3.0, 3.0, 3.0, 1.0]).astype(np.float32)
    # The flow system's matrix is a value the file did not change: it stays (a three-way
    # merge needs the file as it was loaded).
    changes = apply_scene(world, scene(BASE), previous=loaded)
    assert not changes and material.texture_matrix[0, 0] == 3.0


def test_unnamed_runtime_entities_are_left_alone(world: World):
    scene(BASE).instantiate(world)
    helper = world.create_entity(Light(radius=1.0))
    apply_scene(world, scene("[[entities]]\nname = 'only'\nlight = {}\n"))
    assert set(ids(world)) == {"only"}
    assert world.component(helper, Light).radius == 1.0
