"""Automatic instancing and culling: the same picture as one draw per entity, every change
seen the next frame, no visible instance ever culled, nothing leaked (headless GL)."""

from __future__ import annotations

from collections.abc import Iterator

import esper
import moderngl
import numpy as np
import pytest

from engine.components import Camera, Light, Material, Mesh, Reflective, Skybox, Transform
from engine.render.culling import frustum_planes
from engine.render.instancing import InstancedMeshPass
from engine.render.pipeline import Pipeline
from engine.render.target import OffscreenTarget
from engine.renderer import Renderer
from engine.resources.finder import AssetFinder
from engine.resources.manager import ResourceManager
from engine.world import World
from tests.conftest import ASSETS, SHADERS

SIZE = (160, 90)


class Scene:
    """A world, a renderer drawing the lit and reflective passes into our own target."""

    def __init__(self, ctx: moderngl.Context, world: World, passes=("lit", "reflective")):
        self.ctx = ctx
        self.world = world
        self.resources = ResourceManager(ctx, AssetFinder([ASSETS]), [SHADERS])
        self.renderer = Renderer(ctx, self.resources, Pipeline.build(list(passes)))
        self.target = OffscreenTarget(ctx, SIZE)

    def draw(self) -> np.ndarray:
        self.renderer.draw(self.world, self.target.framebuffer, SIZE, 0.0)
        return self.target.read_pixels().astype(int)

    @property
    def counters(self):
        return self.renderer.pipeline.counters

    def mesh_pass(self, name: str = "lit") -> InstancedMeshPass:
        found = self.renderer.pipeline.get(name)
        assert isinstance(found, InstancedMeshPass)
        return found

    def close(self) -> None:
        self.target.release()
        self.renderer.release()
        self.resources.close()


@pytest.fixture
def scene(ctx: moderngl.Context, world: World) -> Iterator[Scene]:
    world.create_entity(Camera(position=(0.0, 4.0, 16.0), pitch=-12.0))
    world.create_entity(Light(position=(6.0, 10.0, 8.0), radius=60.0))
    made = Scene(ctx, world)
    yield made
    made.close()


def grid(world: World, material: Material, count: int = 12, unique: bool = False) -> list[int]:
    """A block of cubes of many colours; with ``unique`` each gets a material of its own
    that no other shares (a uniform no shader reads), so each is a batch of one."""
    entities = []
    for i in range(count):
        x, y = (i % 4) * 3.0 - 4.5, (i // 4) * 3.0
        own = Material(
            material.program,
            dict(material.textures),
            uniforms={**material.uniforms, **({"u_unused": float(i)} if unique else {})},
            colour=(0.3 + 0.05 * i, 0.9 - 0.05 * i, 0.5, 1.0),
        )
        transform = Transform((x, y, 0.0), (10.0 * i, 20.0, 0.0), (1.0, 1.0 + 0.1 * i, 1.0))
        entities.append(world.create_entity(transform, Mesh("cube"), own))
    return entities


def test_one_instanced_draw_gives_the_picture_of_one_draw_per_entity(ctx, scene) -> None:
    grid(scene.world, Material("lit", {"u_diffuse": "textures/rock.png"}), unique=False)
    instanced = scene.draw()
    assert scene.counters.draw_calls == 1 and scene.counters.instances_drawn == 12
    second = Scene(ctx, World())
    try:
        second.world.create_entity(Camera(position=(0.0, 4.0, 16.0), pitch=-12.0))
        second.world.create_entity(Light(position=(6.0, 10.0, 8.0), radius=60.0))
        grid(second.world, Material("lit", {"u_diffuse": "textures/rock.png"}), unique=True)
        one_by_one = second.draw()
        assert second.counters.draw_calls == 12
    finally:
        second.close()
        second.world.delete()
    assert (instanced != 0).any(axis=2).mean() > 0.1, "the cubes cover the frame"
    assert np.abs(instanced - one_by_one).max() <= 1


def test_mixed_meshes_and_materials_form_separate_batches(scene) -> None:
    world = scene.world
    for i in range(6):
        world.create_entity(Transform((i * 2.0 - 5.0, 0.0, 0.0)), Mesh("cube"), Material("lit"))
    for i in range(4):
        red = Material("lit", colour=(1, 0, 0, 1))
        world.create_entity(Transform((i * 2.0 - 3.0, 3.0, 0.0)), Mesh("sphere"), red)
    textured = Material("lit", {"u_diffuse": "textures/rock.png"})
    world.create_entity(Transform((0.0, 6.0, 0.0)), Mesh("cube"), textured)
    world.create_entity(
        Transform((3.0, 6.0, 0.0)),
        Mesh("cube"),
        Material("reflective", cubemaps={"u_cube": "cubemaps/sky"}),
        Reflective(tint=(1.0, 0.5, 0.5)),
    )
    scene.draw()
    # Cubes (colours differ but batch), spheres, the textured cube, the mirror cube.
    assert scene.counters.batches == 4 and scene.counters.draw_calls == 4
    assert scene.mesh_pass().stats() == {"instances": 11, "batches": 3}
    assert scene.mesh_pass("reflective").stats() == {"instances": 1, "batches": 1}


def test_moved_retinted_added_and_deleted_entities_show_the_next_frame(scene) -> None:
    world = scene.world
    entities = grid(world, Material("lit"), count=4)
    transforms = [world.component(e, Transform) for e in entities]
    first = scene.draw()

    transforms[0].position = (-4.5, 6.0, 0.0)  # assignment
    moved = scene.draw()
    assert np.abs(moved - first).sum() > 0
    transforms[1].position[1] += 6.0  # an in-place edit
    moved_again = scene.draw()
    assert np.abs(moved_again - moved).sum() > 0

    world.component(entities[2], Material).colour = (0.0, 0.0, 1.0, 1.0)
    tinted = scene.draw()
    changed = np.abs(tinted - moved_again).sum(axis=2) > 0
    assert changed.any() and (tinted[changed][:, 2] >= moved_again[changed][:, 2]).all()

    added = world.create_entity(Transform((5.0, 5.0, 0.0)), Mesh("sphere"), Material("lit"))
    scene.draw()
    assert scene.counters.instances_drawn == 5
    world.delete_entity(added)
    assert np.array_equal(scene.draw(), tinted)
    assert scene.counters.instances_drawn == 4


def test_entities_made_through_esper_directly_are_drawn_too(scene) -> None:
    scene.world.activate()
    esper.create_entity(Transform((0.0, 2.0, 0.0), scale=(3.0, 3.0, 3.0)), Mesh("cube"),
                        Material("lit"))  # fmt: skip
    pixels = scene.draw()
    assert scene.counters.instances_drawn == 1 and (pixels != 0).any()


def test_a_reflective_tint_change_is_seen(scene) -> None:
    mirror = Reflective(tint=(1.0, 1.0, 1.0))
    scene.world.create_entity(Skybox("cubemaps/sky"))
    scene.world.create_entity(
        Transform((0.0, 2.0, 0.0), scale=(4.0, 4.0, 4.0)),
        Mesh("sphere"),
        Material("reflective", cubemaps={"u_cube": "cubemaps/sky"}),
        mirror,
    )
    white = scene.draw()
    mirror.tint = (1.0, 0.0, 0.0)
    red = scene.draw()
    covered = white.sum(axis=2) > 0
    assert covered.mean() > 0.1
    assert (red[covered][:, 1] <= 1).all(), "green gone: the tint multiplies the reflection"


def _straddling(planes: np.ndarray, plane: int, depth: float, along: float) -> np.ndarray:
    """A point ``depth`` in front of the camera, shifted ``along`` units along the plane
    (so cubes do not hide each other), then 0.6 units outside it: a cube there pokes
    about 0.4 to 1 unit into the frustum (its half-extent is 1 to 1.7 along any normal)."""
    normal, offset = planes[plane, :3], planes[plane, 3]
    tangent = np.cross(normal, (0.0, 0.0, 1.0))
    tangent /= np.linalg.norm(tangent)
    point = np.array([0.0, 0.0, -depth]) + along * tangent
    point = point - (normal @ point + offset) * normal  # onto the plane
    return point - 0.6 * normal


@pytest.mark.parametrize("plane", [0, 1, 2, 3], ids=["left", "right", "bottom", "top"])
def test_culling_never_drops_an_instance_that_shows(ctx, world, plane) -> None:
    camera = Camera(position=(0.0, 0.0, 0.0), fov=50.0)
    world.create_entity(camera)
    world.create_entity(Light(position=(0.0, 0.0, 5.0), radius=500.0))
    aspect = SIZE[0] / SIZE[1]
    planes = frustum_planes(camera.projection(aspect) @ camera.view())
    for depth, along in ((8.0, -1.5), (12.0, 1.5), (20.0, -4.0), (30.0, 5.0)):
        position = _straddling(planes, plane, depth, along)
        world.create_entity(Transform(position), Mesh("cube"), Material("lit"))
    # And some far outside, which must be culled.
    for x in (-400.0, 400.0):
        world.create_entity(Transform((x, 0.0, 10.0)), Mesh("cube"), Material("lit"))
    scene = Scene(ctx, world, passes=("lit",))
    try:
        culled = scene.draw()
        assert scene.counters.instances_culled == 2  # only the two far outside
        lit = scene.mesh_pass()
        lit.culling = False
        everything = scene.draw()
        assert scene.counters.instances_culled == 0
        # Every straddling cube shows: four separate slivers along the frame's edge.
        edge = {0: everything[:, :3], 1: everything[:, -3:], 2: everything[-3:], 3: everything[:3]}
        assert (edge[plane] != 0).any(axis=2).sum() >= 8
        np.testing.assert_array_equal(culled, everything)
    finally:
        scene.close()


@pytest.mark.parametrize("same_batch", [True, False])
def test_translucent_instances_blend_back_to_front(ctx, world, same_batch) -> None:
    """Far red, middle blue, near red. Colours alone differing, the three are one batch
    whose instances are sorted in one draw; with blue in a batch of its own, red's batch
    is cut into two runs around it: three draws, still blended far to near."""
    world.create_entity(Camera(position=(0.0, 0.0, 10.0)))
    world.create_entity(Light(position=(0.0, 0.0, 10.0), radius=1e4))
    square = Mesh("quad")
    for z, colour in ((-4.0, (1.0, 0.0, 0.0)), (0.0, (1.0, 0.0, 0.0)), (-2.0, (0.0, 0.0, 1.0))):
        uniforms = {"u_ambient": (1.0, 1.0, 1.0), "u_specular": 0.0}
        if colour[2] and not same_batch:
            uniforms["u_shininess"] = 8.0
        material = Material(
            "lit", colour=(*colour, 0.5), blend=True, depth_write=False, uniforms=uniforms
        )
        world.create_entity(Transform((0.0, 0.0, z), scale=(3.0, 3.0, 1.0)), square, material)
    scene = Scene(ctx, world, passes=("lit",))
    try:
        pixels = scene.draw()
        assert scene.counters.draw_calls == (1 if same_batch else 3)
        centre = pixels[SIZE[1] // 2, SIZE[0] // 2]
        expected = np.zeros(3)
        for colour in ((1, 0, 0), (0, 0, 1), (1, 0, 0)):  # far to near
            expected = 0.5 * np.array(colour) * 255 + 0.5 * expected
        np.testing.assert_allclose(centre, expected, atol=8)
    finally:
        scene.close()


def test_a_shader_reload_keeps_the_batches_drawing(scene) -> None:
    grid(scene.world, Material("lit"))
    before = scene.draw()
    resources = scene.resources
    program, files = resources.compile_program("lit")
    resources.replace_program("lit", program, files)
    assert np.array_equal(scene.draw(), before)
    assert scene.counters.draw_calls == 1


def test_gpu_memory_stays_flat_while_entities_come_and_go(scene) -> None:
    world = scene.world
    rng = np.random.default_rng(5)
    live: list[int] = []
    samples = []
    for frame in range(1000):
        for _ in range(int(rng.integers(0, 6))):
            position = rng.uniform(-6.0, 6.0, 3)
            kind = "cube" if rng.random() < 0.7 else "sphere"
            live.append(world.create_entity(Transform(position), Mesh(kind), Material("lit")))
        while len(live) > 40:
            world.delete_entity(live.pop(int(rng.integers(0, len(live)))))
        scene.renderer.draw(world, scene.target.framebuffer, SIZE, 0.0)
        if frame in (200, 999):
            lit = scene.mesh_pass()
            samples.append(
                (
                    scene.resources.gpu_bytes(),
                    scene.resources.stats()["vertex_arrays"]["count"],
                    lit.instance_bytes(),
                    world.transforms.capacity,
                )
            )
    assert samples[0] == samples[1]


def test_a_scene_reload_updates_batched_entities_in_place(ctx, world) -> None:
    """Editing the scene file re-colours and re-shapes instanced entities, same ids."""
    from engine.scene import apply_scene, loads_scene

    text = """
[scene]
name = "crates"
passes = ["lit"]

[prefabs.crate]
mesh = { kind = "cube" }
material = { program = "lit", colour = [0.8, 0.8, 0.8, 1.0] }

[[entities]]
name = "camera"
camera = { position = [0.0, 2.0, 14.0] }

[[entities]]
name = "sun"
light = { position = [0.0, 8.0, 10.0], radius = 100.0 }
"""
    for i in range(5):
        text += f"""
[[entities]]
name = "crate-{i}"
prefab = "crate"
transform = {{ position = [{i * 3.0 - 6.0}, 0.0, 0.0] }}
"""

    def load(source: str):
        return loads_scene(source, asset_roots=[ASSETS], shader_roots=[SHADERS])

    scene = load(text)
    scene.instantiate(world)
    drawn = Scene(ctx, world, passes=("lit",))
    try:
        grey = drawn.draw()
        assert drawn.counters.draw_calls == 1 and drawn.counters.instances_drawn == 5
        edited = text.replace("colour = [0.8, 0.8, 0.8, 1.0]", "colour = [0.9, 0.1, 0.1, 1.0]")
        edited = edited.replace('name = "crate-4"\nprefab = "crate"\n', 'name = "crate-4"\n'
                                'prefab = "crate"\nmesh = { kind = "sphere" }\n')  # fmt: skip
        changes = apply_scene(world, load(edited), previous=scene)
        assert sorted(changes.updated) == [f"crate-{i}" for i in range(5)]
        red = drawn.draw()
        covered = grey.sum(axis=2) > 0
        assert (red[covered][:, 1] < grey[covered][:, 1]).mean() > 0.9, "green fell"
        assert drawn.counters.draw_calls == 2  # the cubes, and the sphere apart
        assert drawn.mesh_pass().stats() == {"instances": 5, "batches": 2}
    finally:
        drawn.close()


def test_opaque_instances_draw_nearest_first_with_the_same_picture(ctx, world) -> None:
    """Front to back: a fragment behind one already drawn fails the depth test unshaded.

    The order is checked on the instance records the pass uploads (the rows it draws), in
    a random field; the batch starting nearest comes first; the picture is the one drawn
    in batch order.
    """
    rng = np.random.default_rng()
    world.create_entity(Camera(position=(0.0, 2.0, 12.0)))
    world.create_entity(Light(position=(0.0, 10.0, 10.0), radius=80.0))
    for index in range(120):
        x, y, z = rng.uniform(-6.0, 6.0), rng.uniform(-2.0, 4.0), rng.uniform(-30.0, 4.0)
        kind = "cube" if index % 2 else "sphere"
        world.create_entity(Transform(position=(x, y, z)), Mesh(kind), Material("lit"))
    scene = Scene(ctx, world, passes=("lit",))
    try:
        sorted_picture = scene.draw()
        lit = scene.mesh_pass()
        view = next(iter(lit._views.values()))
        store = world.transforms
        eye = np.array([0.0, 2.0, 12.0])
        starts = [base for _batch, base, _count, _depth in view.plan]
        rows = view.buffer._rows
        distance = np.linalg.norm(store.instance_data[rows, :3, 3] - eye, axis=1)
        for _batch, base, count, _depth in view.plan:
            assert np.all(np.diff(distance[base : base + count]) >= -1.0)  # radius slack
        assert distance[starts[0]] <= distance[starts[1]] + 1.0
        lit.front_to_back = False
        unsorted_picture = scene.draw()
        assert np.abs(sorted_picture - unsorted_picture).mean() < 0.01
    finally:
        scene.close()


def test_still_members_merge_into_static_groups_and_a_mover_leaves_its_group(ctx, world):
    """Static batching counted, not timed: once settled, a still scene uploads no
    instance record and draws one call per group; a mover rebuilds its group alone and is
    drawn instanced; the picture is the instanced one; nothing is left on release."""
    rng = np.random.default_rng()
    world.create_entity(Camera(position=(0.0, 3.0, 14.0)))
    world.create_entity(Light(position=(0.0, 10.0, 10.0), radius=80.0))
    made = []
    for index in range(60):
        x, y, z = rng.uniform(-8.0, 8.0), rng.uniform(-2.0, 4.0), rng.uniform(-20.0, 2.0)
        turn = tuple(rng.uniform(0.0, 360.0, 3))
        colour = (*rng.uniform(0.2, 1.0, 3), 1.0)
        near = index < 30  # 50-unit cells: x < 0 and x >= 0 are never in one
        x = -abs(x) - 0.5 if near else abs(x) + 0.5
        transform = Transform(position=(x, y, z), rotation=turn)
        made.append(world.create_entity(transform, Mesh("cube"), Material("lit", colour=colour)))
    scene = Scene(ctx, world, passes=("lit",))
    try:
        instanced_picture = scene.draw()
        lit = scene.mesh_pass()
        lit.static_cell, lit.settle_frames = 50.0, 3
        for _ in range(4):
            scene.draw()
        assert lit.static_groups() >= 2
        builds = lit.group_builds
        view = lit._views["main"]
        uploads = view.buffer.uploads
        grouped = scene.draw()
        assert scene.counters.draw_calls == len(view.groups) and not view.plan
        assert view.buffer.uploads == uploads and lit.group_builds == builds
        assert np.abs(grouped - instanced_picture).mean() < 0.05
        world.component(made[0], Transform).position = (-3.0, 0.0, 0.0)
        scene.draw()
        assert lit.group_builds == builds + 1  # its group only
        assert sum(count for _b, _base, count, _d in view.plan) == 1  # it, instanced
        world.delete_entity(made[-1])
        scene.draw()
        assert lit.group_builds == builds + 2
        assert lit.instance_bytes() > 0
    finally:
        scene.close()


def test_closed_meshes_seen_from_outside_cull_back_faces_and_from_inside_do_not(ctx, world):
    """A double-sided cube the eye is outside of draws with back faces culled (half the
    triangles: counted on the draw's render state), the same picture; a room made of a
    cube, the eye inside, still shows its walls."""
    world.create_entity(Camera(position=(0.0, 0.0, 0.0)))
    world.create_entity(Light(position=(0.0, 3.0, 0.0), radius=80.0))
    room = world.create_entity(
        Transform(scale=(6.0, 4.0, 6.0)), Mesh("cube"), Material("lit", colour=(0.8, 0.8, 0.8, 1))
    )
    for index in range(8):
        position = (index * 0.9 - 3.2, -1.0, -4.0)
        world.create_entity(Transform(position=position, scale=(0.3,) * 3), Mesh("sphere"),
                            Material("lit"))  # fmt: skip
    scene = Scene(ctx, world, passes=("lit",))
    try:
        culled = scene.draw()
        lit = scene.mesh_pass()
        view = lit._views["main"]
        states = {batch.mesh.kind: batch.state.cull for batch, *_ in view.plan}
        assert states == {"cube": None, "sphere": "back"}  # inside the room: both sides
        assert (culled.sum(axis=2) > 30).mean() > 0.9  # the walls fill the frame
        lit.cull_closed = False
        assert np.array_equal(scene.draw(), culled)
        world.delete_entity(room)
        lit.cull_closed = True
        outside = scene.draw()
        assert {batch.state.cull for batch, *_ in view.plan} == {"back"}
        lit.cull_closed = False
        assert np.array_equal(scene.draw(), outside)
    finally:
        scene.close()
