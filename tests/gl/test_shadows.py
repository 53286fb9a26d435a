"""The sun's shadows fall where geometry says, with no acne, no gap and no wasted draws."""

from __future__ import annotations

import moderngl
import numpy as np
import pytest

from engine.components import Camera, Material, Mesh, Name, Sun, Transform
from engine.render.pipeline import Pipeline
from engine.render.target import OffscreenTarget
from engine.renderer import Renderer
from engine.resources.finder import AssetFinder
from engine.resources.manager import ResourceManager
from engine.world import World
from tests.conftest import ASSETS, SHADERS

SIZE = (240, 240)
HEIGHT = 30.0  # the camera looks straight down from here
FOV = 40.0
AMBIENT = {"u_ambient": (0.1, 0.1, 0.1), "u_specular": 0.0}


def sun_direction(elevation: float, azimuth: float) -> np.ndarray:
    e, a = np.radians(elevation), np.radians(azimuth)
    return np.array([-np.cos(e) * np.sin(a), -np.sin(e), -np.cos(e) * np.cos(a)])


def ground_and_box(
    world: World,
    direction: np.ndarray,
    box: bool = True,
    box_material: dict | None = None,
    ground_material: dict | None = None,
    shadows: bool = True,
    shadow_filter: str = "auto",
) -> None:
    """A grey plane at y = 0 seen from above, and a 2 x 2 x 2 box resting on it at the origin."""
    world.create_entity(
        Name("camera"),
        Camera(position=(0.0, HEIGHT, 0.0), pitch=-90.0, fov=FOV, near=1.0, far=200.0),
    )
    sun = Sun(direction=direction, shadows=shadows, cascades=2, shadow_distance=60.0)
    sun.shadow_filter = shadow_filter  # type: ignore[assignment]
    world.create_entity(Name("sun"), sun)
    world.create_entity(
        Name("ground"),
        Transform(rotation=(-90.0, 0.0, 0.0), scale=(60.0, 60.0, 1.0)),
        Mesh("quad"),
        Material("lit", colour=(0.7, 0.7, 0.7, 1.0), uniforms=AMBIENT, **(ground_material or {})),
    )
    if box:
        world.create_entity(
            Name("box"),
            Transform(position=(0.0, 1.0, 0.0)),
            Mesh("cube"),
            Material("lit", colour=(0.9, 0.2, 0.2, 1.0), uniforms=AMBIENT, **(box_material or {})),
        )


class Scene:
    """A renderer kept across frames, so caching can be seen."""

    def __init__(self, ctx, world: World, passes=("sun_shadows", "lit")) -> None:
        self.resources = ResourceManager(ctx, AssetFinder([ASSETS]), [SHADERS])
        self.renderer = Renderer(ctx, self.resources, Pipeline.build(list(passes)))
        self.target = OffscreenTarget(ctx, SIZE)
        self.world = world

    def draw(self) -> np.ndarray:
        self.renderer.draw(self.world, self.target.framebuffer, SIZE, 0.0)
        return np.asarray(self.target.read_image().convert("L"), dtype=np.float64)

    def release(self) -> None:
        self.target.release()
        self.renderer.release()
        self.resources.close()


def draw_once(ctx, world: World, passes=("sun_shadows", "lit")) -> np.ndarray:
    scene = Scene(ctx, world, passes)
    try:
        return scene.draw()
    finally:
        scene.release()


def ground_points() -> np.ndarray:
    """Where each pixel's ray meets the ground (y = 0), for the camera looking down."""
    half = np.tan(np.radians(FOV / 2.0))
    ys, xs = np.mgrid[0 : SIZE[1], 0 : SIZE[0]] + 0.5
    ndc_x = xs / SIZE[0] * 2.0 - 1.0
    ndc_y = 1.0 - ys / SIZE[1] * 2.0
    # pitch -90: screen right is +X, screen up is -Z
    return np.stack([ndc_x * half * HEIGHT, np.zeros_like(ndc_x), -ndc_y * half * HEIGHT], -1)


def ray_hits_box(origins: np.ndarray, toward: np.ndarray, low, high) -> np.ndarray:
    """Slab test: does the ray from each origin along ``toward`` pass through the box?"""
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (np.asarray(low) - origins) / toward
        t2 = (np.asarray(high) - origins) / toward
    near = np.nanmax(np.minimum(t1, t2), axis=-1)
    far = np.nanmin(np.maximum(t1, t2), axis=-1)
    return (far >= np.maximum(near, 0.0)) & (far > 0)


@pytest.mark.parametrize("shadow_filter", ["hard", "soft"])
@pytest.mark.parametrize("elevation,azimuth", [(50.0, 30.0), (35.0, 200.0)])
def test_a_box_casts_its_shadow_where_geometry_says(
    ctx, world: World, elevation, azimuth, shadow_filter
):
    direction = sun_direction(elevation, azimuth)
    ground_and_box(world, direction, shadow_filter=shadow_filter)
    picture = draw_once(ctx, world)
    points = ground_points()
    eye = np.array([0.0, HEIGHT, 0.0])
    seen_box = ray_hits_box(eye + 0 * points, points - eye, (-1.05,) * 3, (1.05, 2.05, 1.05))
    to_sun = -direction
    margin = 0.15  # the penumbra: a few texels either side of the edge
    low, high = np.array([-1.0, 0.0, -1.0]), np.array([1.0, 2.0, 1.0])
    shadowed = ray_hits_box(points, to_sun, low + margin, high - margin)
    lit = ~ray_hits_box(points, to_sun, low - margin, high + margin)
    shadowed &= ~seen_box
    lit &= ~seen_box
    assert shadowed.sum() > 300 and lit.sum() > 10000
    lit_level = np.median(picture[lit])
    dark = picture[shadowed] < 0.5 * lit_level
    bright = picture[lit] > 0.9 * lit_level
    assert dark.mean() >= 0.99, dark.mean()
    assert bright.mean() >= 0.99, bright.mean()


@pytest.mark.parametrize("shadow_filter", ["hard", "soft"])
@pytest.mark.parametrize("azimuth", [0.0, 37.0, 120.0])
def test_no_acne_on_flat_ground_with_the_sun_ten_degrees_up(ctx, azimuth, shadow_filter):
    pictures = []
    for shadows in (True, False):
        w = World()
        try:
            direction = sun_direction(10.0, azimuth)
            ground_and_box(w, direction, box=False, shadows=shadows, shadow_filter=shadow_filter)
            pictures.append(draw_once(ctx, w))
        finally:
            w.delete()
    with_shadows, without = pictures
    assert without.mean() > 20  # the sun lights the ground
    assert np.abs(with_shadows - without).max() <= 2.0
    assert with_shadows.std() <= without.std() + 0.5


@pytest.mark.parametrize("shadow_filter", ["hard", "soft"])
def test_no_gap_where_the_box_meets_the_ground(ctx, world: World, shadow_filter):
    direction = sun_direction(40.0, 0.0)  # travels toward -Z: the shadow lies toward -Z
    ground_and_box(world, direction, shadow_filter=shadow_filter)
    picture = draw_once(ctx, world)
    points = ground_points()
    eye = np.array([0.0, HEIGHT, 0.0])
    seen_box = ray_hits_box(eye + 0 * points, points - eye, (-1.0,) * 3, (1.0, 2.0, 1.0))
    # Ground just beyond the box's -Z face, within 0.15 units: in the shadow, no light gap.
    x, z = points[..., 0], points[..., 2]
    contact = (np.abs(x) < 0.8) & (z < -1.0) & (z > -1.15) & ~seen_box
    open_ground = (np.abs(x) > 6.0) & ~seen_box
    assert contact.sum() >= 4
    assert picture[contact].max() < 0.5 * np.median(picture[open_ground])


def test_cast_and_receive_flags(ctx):
    direction = sun_direction(50.0, 30.0)
    cases = {
        "both": ({}, {}),
        "box casts none": ({"cast_shadows": False}, {}),
        "ground receives none": ({}, {"receive_shadows": False}),
    }
    darkest = {}
    for name, (box, ground) in cases.items():
        w = World()
        try:
            ground_and_box(w, direction, box_material=box, ground_material=ground)
            picture = draw_once(ctx, w)
        finally:
            w.delete()
        points = ground_points()
        eye = np.array([0.0, HEIGHT, 0.0])
        beside = ~ray_hits_box(eye + 0 * points, points - eye, (-1.1,) * 3, (1.1, 2.1, 1.1))
        darkest[name] = np.percentile(picture[beside], 0.2)
    lit = np.percentile(picture[beside], 50)
    assert darkest["both"] < 0.5 * lit
    assert darkest["box casts none"] > 0.9 * lit
    assert darkest["ground receives none"] > 0.9 * lit


def test_a_still_scene_draws_no_shadow_map_and_a_moved_box_redraws_its_cascades(ctx, world):
    ground_and_box(world, sun_direction(50.0, 30.0))
    scene = Scene(ctx, world)
    try:
        first = scene.draw()
        for _ in range(2):
            scene.draw()
        shadows = scene.renderer.pipeline.get("sun_shadows")
        assert shadows.cascades_drawn == 0  # nothing moved: every map kept
        again = scene.draw()
        assert np.array_equal(first, again)
        box = world.entity_named("box")
        assert box is not None
        world.component(box, Transform).position = (3.0, 1.0, 0.0)
        moved = scene.draw()
        assert shadows.cascades_drawn >= 1 and shadows.caster_draws >= 1
        assert not np.array_equal(first, moved)  # the shadow went with it
        scene.draw()  # the box is dynamic a while: only it is drawn, on the copied ground
        assert shadows.static_draws == 0 and shadows.dynamic_draws >= 1
        for _ in range(shadows.dynamic_frames):
            scene.draw()
        scene.draw()
        assert shadows.cascades_drawn == 0
    finally:
        scene.release()


def test_sub_texel_camera_moves_keep_the_shadow_maps(ctx, world):
    ground_and_box(world, sun_direction(50.0, 30.0))
    scene = Scene(ctx, world)
    try:
        for _ in range(3):
            scene.draw()
        shadows = scene.renderer.pipeline.get("sun_shadows")
        camera = next(c for _, c in world.query_component(Camera))
        redraws = 0
        for _ in range(8):
            camera.position = camera.position + np.array([0.001, 0.0, 0.0])
            scene.draw()
            redraws += shadows.cascades_drawn
        assert redraws <= 2  # 8 mm in all: a texel boundary crossed at most once or twice
    finally:
        scene.release()


def test_without_a_sun_the_pass_changes_nothing(ctx, world):
    ground_and_box(world, sun_direction(50.0, 30.0))
    sun = next(e for e, _ in world.query_component(Sun))
    world.delete_entity(sun)
    with_pass = draw_once(ctx, world, ("sun_shadows", "lit"))
    without = draw_once(ctx, world, ("lit",))
    assert np.array_equal(with_pass, without)


def test_instanced_casters_are_culled_per_cascade(ctx, world):
    ground_and_box(world, sun_direction(50.0, 30.0), box=False)
    for i in range(400):  # a 20 x 20 grid 600 units wide: most of it far outside every map
        world.create_entity(
            Transform(position=((i % 20 - 10) * 30.0, 1.0, (i // 20 - 10) * 30.0)),
            Mesh("cube"),
            Material("lit", colour=(0.5, 0.5, 0.9, 1.0), uniforms=AMBIENT),
        )
    scene = Scene(ctx, world)
    try:
        scene.draw()
        shadows = scene.renderer.pipeline.get("sun_shadows")
        assert shadows.cascades_drawn == 2
        assert 0 < shadows.instances_drawn < 0.1 * 2 * 400, shadows.instances_drawn
        assert shadows.instances_culled > 0.9 * 2 * 400
    finally:
        scene.release()


def test_an_alpha_masked_material_casts_its_cut_out_shape(ctx, tmp_path):
    from PIL import Image

    (tmp_path / "textures").mkdir()
    stripes = np.zeros((64, 64, 4), dtype=np.uint8)
    stripes[..., :3] = 200
    stripes[:, ::16, 3] = 255  # opaque in 4 stripes of 8 texels, the rest cut out
    for offset in range(1, 8):
        stripes[:, offset::16, 3] = 255
    Image.fromarray(stripes, "RGBA").save(tmp_path / "textures" / "stripes.png")
    shadowed = {}
    for cutout in (0.0, 0.5):
        w = World()
        try:
            ground_and_box(w, sun_direction(45.0, 90.0), box=False)  # travels toward -X
            material = Material("lit", textures={"u_diffuse": "textures/stripes.png"},
                                alpha_cutoff=cutout, cast_shadows=True)  # fmt: skip
            w.create_entity(
                Transform(position=(6.0, 8.0, 0.0), rotation=(-90.0, 0.0, 0.0),
                          scale=(3.0, 3.0, 1.0)),
                Mesh("quad"),
                material,
            )  # fmt: skip
            resources = ResourceManager(ctx, AssetFinder([tmp_path, ASSETS]), [SHADERS])
            renderer = Renderer(ctx, resources, Pipeline.build(["sun_shadows", "lit"]))
            target = OffscreenTarget(ctx, SIZE)
            try:
                renderer.draw(w, target.framebuffer, SIZE, 0.0)
                picture = np.asarray(target.read_image().convert("L"), dtype=np.float64)
            finally:
                target.release()
                renderer.release()
                resources.close()
        finally:
            w.delete()
        points = ground_points()
        # 8 units up at 45 degrees: its shadow falls 8 units toward -X, clear of the quad
        near = (np.abs(points[..., 0] + 2.0) < 3.5) & (np.abs(points[..., 2]) < 3.5)
        lit = np.median(picture[~near])
        shadowed[cutout] = float((picture[near] < 0.5 * lit).mean())
    assert shadowed[0.0] > 0.0
    assert 0.3 < shadowed[0.5] / max(shadowed[0.0], 1e-9) < 0.8, shadowed


class GLWork:
    """Counts draw calls and bytes written into buffers while installed (``monkeypatch``)."""

    def __init__(self, monkeypatch: pytest.MonkeyPatch) -> None:
        self.draws = self.uploaded = 0
        render, write = moderngl.VertexArray.render, moderngl.Buffer.write

        def counted_render(vao, *args, **kwargs):
            self.draws += 1
            return render(vao, *args, **kwargs)

        def counted_write(buffer, data, *args, **kwargs):
            self.uploaded += len(data)
            return write(buffer, data, *args, **kwargs)

        monkeypatch.setattr(moderngl.VertexArray, "render", counted_render)
        monkeypatch.setattr(moderngl.Buffer, "write", counted_write)

    def take(self) -> tuple[int, int]:
        """Draws and bytes since the last call."""
        counts = (self.draws, self.uploaded)
        self.draws = self.uploaded = 0
        return counts


def test_a_still_scene_walks_no_material_and_uploads_nothing(ctx, world, monkeypatch):
    """Issue 22's single-sided anomaly: the shadow pass walked every material each frame.

    Work is counted, not timed: after the first frames, still frames look at no material,
    draw no shadow map and upload no instance record, one draw per batch; a material
    assigned to is looked at alone, and a new entity rebuilds the set once.
    """
    ground_and_box(world, sun_direction(50.0, 30.0), box_material={"double_sided": False})
    for index in range(200):
        world.create_entity(
            Transform(position=(index % 20 - 10.0, 4.0, index // 20 - 5.0), scale=(0.2,) * 3),
            Mesh("cube"),
            Material("lit", double_sided=False),
        )
    scene = Scene(ctx, world)
    work = GLWork(monkeypatch)
    try:
        scene.draw()
        shadows = scene.renderer.pipeline.get("sun_shadows")
        walks = shadows.non_casters.walks
        assert walks == 202
        first_draws, first_bytes = work.take()
        assert first_bytes > 200 * 64  # the instance records, once
        scene.draw()  # the store adopted the transforms during frame 1: its maps again
        work.take()
        for _ in range(3):
            scene.draw()
            draws, uploaded = work.take()
            assert draws == 3  # ground, box, cubes: one draw each, no shadow map
            assert uploaded < 4096  # uniforms that change at most; no instance records
        assert first_draws > draws
        assert shadows.cascades_drawn == 0
        assert shadows.non_casters.walks == walks
        box = world.entity_named("box")
        assert box is not None
        world.component(box, Material).cast_shadows = False
        scene.draw()
        assert shadows.non_casters.walks == walks + 1
        assert shadows.non_casters.get(world) == {box}
        assert shadows.cascades_drawn >= 1  # the box's shadow is gone from the maps
        world.create_entity(Transform(), Mesh("cube"), Material("lit"))
        scene.draw()
        assert shadows.non_casters.walks == walks + 1 + 203
        assert shadows.non_casters.get(world) == {box}
    finally:
        scene.release()


def test_static_groups_cast_and_receive_the_same_shadows(ctx, world):
    """A box merged into a static group (the STATIC variant, in the maps too) casts the
    shadow it cast instanced."""
    ground_and_box(world, sun_direction(50.0, 30.0))
    scene = Scene(ctx, world)
    try:
        instanced = scene.draw()
        lit = scene.renderer.pipeline.get("lit")
        lit.settle_frames = 2
        box = world.entity_named("box")
        assert box is not None
        for _ in range(4):
            scene.draw()
        assert box in lit._group_of
        world.component(box, Transform).position = (0.0, 1.001, 0.0)  # out, maps redrawn
        scene.draw()
        assert box not in lit._group_of
        world.component(box, Transform).position = (0.0, 1.0, 0.0)
        for _ in range(4):
            scene.draw()
        assert box in lit._group_of
        scene.renderer.pipeline.get("sun_shadows").caching = False  # maps from the groups
        grouped = scene.draw()
        assert np.abs(grouped - instanced).mean() < 0.05
        assert np.abs(grouped - instanced).max() <= 8
    finally:
        scene.release()


def ground_and_boxes(world: World) -> None:
    """The ground and box scene with three more still boxes, so a static set has weight."""
    ground_and_box(world, sun_direction(50.0, 30.0))
    for i, x in enumerate((-6.0, 6.0, 0.0)):
        world.create_entity(
            Name(f"still {i}"),
            Transform(position=(x, 1.0, -6.0)),
            Mesh("sphere"),  # not the box's batch: its draws are counted apart
            Material("lit", colour=(0.2, 0.6, 0.9, 1.0), uniforms=AMBIENT),
        )


def test_a_moving_box_redraws_only_itself_on_the_copied_static_map(ctx, world):
    """Issue 20: one mover costs its own draws in its own cascade; the ground and the still
    casters are neither drawn again nor lost; the picture is a full redraw's; once it has
    stopped ``dynamic_frames`` frames its cascade is read as drawn, with no copy."""
    ground_and_boxes(world)
    scene = Scene(ctx, world)
    full_world = World()
    ground_and_boxes(full_world)
    full = Scene(ctx, full_world)
    full.renderer.pipeline.get("sun_shadows").caching = False  # every caster, every frame
    try:
        shadows = scene.renderer.pipeline.get("sun_shadows")
        for _ in range(3):
            scene.draw()
        assert shadows.cascades_drawn == 0 and shadows.copies == 0
        assert shadows.static_atlas is None  # no mover yet: no second atlas
        box = world.entity_named("box")
        full_box = full_world.entity_named("box")
        pictures = []
        for step in range(1, 7):
            position = (0.5 * step, 1.0, 0.0)
            world.component(box, Transform).position = position
            full_world.component(full_box, Transform).position = position
            pictures.append((scene.draw(), full.draw()))
            if step >= 2:  # the first move turned the box dynamic: static maps redrawn
                assert shadows.static_draws == 0, step
                assert 1 <= shadows.dynamic_draws <= shadows.cascades_drawn, step
                assert shadows.instances_drawn <= shadows.cascades_drawn  # the box alone
                assert shadows.dynamic_draws == shadows.caster_draws
                assert shadows.copies <= shadows.cascades_drawn  # one per cascade at most,
                tile = shadows._layout[0] ** 2  # texels of one cascade
                assert shadows.copied_texels < 0.25 * tile * shadows.copies  # where it was
        for cached, redrawn in pictures:
            assert np.abs(cached - redrawn).max() <= 1.0
        assert not np.array_equal(pictures[0][0], pictures[-1][0])  # the shadow moved
        for _ in range(shadows.dynamic_frames):
            scene.draw()  # still, but dynamic until it has kept still long enough
        assert shadows.static_draws >= 1  # it joined the static set: its cascades redrawn
        still, redrawn = scene.draw(), full.draw()
        assert shadows.cascades_drawn == 0 and shadows.copies == 0  # read as drawn
        assert np.abs(still - redrawn).max() <= 1.0
    finally:
        full.release()
        full_world.delete()
        scene.release()


def test_the_static_atlas_is_released_with_the_pass(ctx, world):
    ground_and_box(world, sun_direction(50.0, 30.0))
    scene = Scene(ctx, world)
    shadows = scene.renderer.pipeline.get("sun_shadows")
    scene.draw()
    box = world.entity_named("box")
    for step in range(3):
        world.component(box, Transform).position = (0.5 * step, 1.0, 0.0)
        scene.draw()
    static_atlas = shadows.static_atlas
    assert static_atlas is not None
    scene.release()
    assert shadows.static_atlas is None and shadows.atlas is None


def test_a_box_jumping_about_leaves_no_stale_shadow(ctx, world):
    """Fresh random jumps (across cascades, off the map and back): the copied-back
    rectangle always covers where the box was drawn, so no ghost shadow stays behind."""
    rng = np.random.default_rng()
    ground_and_boxes(world)
    scene = Scene(ctx, world)
    full_world = World()
    ground_and_boxes(full_world)
    full = Scene(ctx, full_world)
    full.renderer.pipeline.get("sun_shadows").caching = False
    try:
        box, full_box = world.entity_named("box"), full_world.entity_named("box")
        scene.draw(), full.draw()
        for step in range(8):
            position = (*rng.uniform(-25.0, 25.0, 1), rng.uniform(0.5, 4.0), rng.uniform(-25, 25))
            if step == 5:
                position = (200.0, 1.0, 0.0)  # far outside every cascade
            turn = (0.0, float(rng.uniform(0.0, 360.0)), 0.0)
            for w, e in ((world, box), (full_world, full_box)):
                w.component(e, Transform).position = tuple(float(v) for v in position)
                w.component(e, Transform).rotation = turn
            cached, redrawn = scene.draw(), full.draw()
            assert np.abs(cached - redrawn).max() <= 1.0, (step, position)
    finally:
        full.release()
        full_world.delete()
        scene.release()


def test_a_moving_map_with_a_mover_is_drawn_once_whole(ctx, world):
    """A camera that moves every frame (a follow camera) moves every map: such a cascade
    is drawn once with every caster (or, with no mover near, its static ones), not
    static first and the mover again on a copy."""
    ground_and_boxes(world)
    scene = Scene(ctx, world)
    try:
        shadows = scene.renderer.pipeline.get("sun_shadows")
        scene.draw()
        camera = world.component(world.entity_named("camera"), Camera)
        box = world.component(world.entity_named("box"), Transform)
        for step in range(1, 5):
            camera.position = (1.5 * step, HEIGHT, 0.0)
            box.position = (0.5 * step, 1.0, 0.0)
            scene.draw()
            assert shadows.cascades_drawn >= 1
            assert shadows.dynamic_draws == shadows.copies == 0  # no cascade drawn twice
    finally:
        scene.release()
