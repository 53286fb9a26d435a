"""Colliders, triggers and the character controller (engine.physics), without GL.

Narrow-phase answers are held to brute force over fine samples, the broad phase to every
pair of boxes, events to what a body passing through must give, and the controller to
walls, steps, slopes, jumps and a large dt on a terrain.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from engine.clock import SceneClock
from engine.components import (
    Character,
    CharacterMotion,
    Collider,
    Mesh,
    Name,
    Terrain,
    Transform,
)
from engine.gameplay.commands import Commands
from engine.gameplay.context import FrameContext
from engine.gameplay.events import Events
from engine.gameplay.ground import WorldGround
from engine.input import InputState
from engine.physics import (
    CollisionEnded,
    CollisionStarted,
    CollisionStay,
    TriggerEntered,
    TriggerExited,
    TriggerStayed,
    narrow,
    physics_scene,
)
from engine.physics.broadphase import GridBroadPhase, boxes_overlap, pair_keys
from engine.physics.systems import CharacterSystem, CollisionSystem
from engine.scene import SceneLoadError, loads_scene
from engine.world import World
from tests.conftest import ASSETS, SHADERS

FLAT = np.zeros((33, 33), dtype=np.float32)
STEEP = np.tile(np.arange(33, dtype=np.float32), (33, 1))  # 45 degrees up along +x (cell 1)


@pytest.fixture
def world():
    w = World()
    yield w
    w.delete()


def terrain(world: World, heights: np.ndarray, cell: float = 1.0) -> WorldGround:
    world.create_entity(
        Terrain(), Mesh("heightmap", "h.raw", {"cell_size": cell, "height_scale": 1.0}), Transform()
    )
    ground = WorldGround(world, {"h.raw": heights}.__getitem__)
    ground.refresh()
    return ground


def context(world: World, ground: WorldGround | None = None, dt: float = 1 / 60) -> FrameContext:
    clock = SceneClock()
    clock.dt = dt
    return FrameContext(world, clock, InputState(), Commands(world), Events(), ground=ground)


# ---- the narrow phase against brute force ----------------------------------------------


def _rotation(rng: np.random.Generator, count: int) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(count, 3, 3)))
    return q * np.sign(np.diagonal(r, axis1=1, axis2=2))[:, None, :]


def test_round_shapes_against_boxes_and_triangles_match_fine_sampling():
    rng = np.random.default_rng(7)
    n = 300
    a, b = rng.uniform(-3, 3, (n, 3)), rng.uniform(-3, 3, (n, 3))
    centre, rotation, half = (
        rng.uniform(-1, 1, (n, 3)),
        _rotation(rng, n),
        rng.uniform(0.2, 2, (n, 3)),
    )
    radius = rng.uniform(0.05, 1.0, n)
    t = np.linspace(0.0, 1.0, 2001)
    points = a[:, None] + (b - a)[:, None] * t[None, :, None]  # (n, 2001, 3)
    flat = points.reshape(-1, 3)
    rep = lambda x: np.repeat(x, t.size, axis=0)  # noqa: E731
    q = narrow.closest_on_box(flat, rep(centre), rep(rotation), rep(half))
    distance = np.linalg.norm(flat - q, axis=1).reshape(n, -1).min(axis=1)
    found = narrow.round_against_box(a, b, radius, centre, rotation, half)
    near_edge = np.abs(distance - radius) < 1e-3
    assert np.array_equal(found.overlap[~near_edge], (distance <= radius)[~near_edge])
    apart = distance > 1e-3
    assert np.allclose(found.depth[apart], (radius - distance)[apart], atol=1e-4)

    v0, v1, v2 = (rng.uniform(-2, 2, (n, 3)) for _ in range(3))
    q = narrow.closest_on_triangles(flat, rep(v0), rep(v1), rep(v2))
    distance = np.linalg.norm(flat - q, axis=1).reshape(n, -1).min(axis=1)
    found = narrow.round_against_triangles(a, b, radius, v0, v1, v2)
    near_edge = np.abs(distance - radius) < 1e-3
    assert np.array_equal(found.overlap[~near_edge], (distance <= radius)[~near_edge])


def test_boxes_overlap_exactly_when_a_sample_of_one_lies_in_the_other_or_apart_by_an_axis():
    rng = np.random.default_rng(3)
    n = 400
    c1, c2 = rng.uniform(-2, 2, (n, 3)), rng.uniform(-2, 2, (n, 3))
    r1, r2 = _rotation(rng, n), _rotation(rng, n)
    h1, h2 = rng.uniform(0.1, 1.5, (n, 3)), rng.uniform(0.1, 1.5, (n, 3))
    found = narrow.box_against_box(c1, r1, h1, c2, r2, h2)
    # Points of box 1 inside box 2 prove an overlap; SAT's "apart" must never see one.
    grid = rng.uniform(-1, 1, (4000, 3))
    for k in range(n):
        inside1 = c1[k] + (grid * h1[k]) @ r1[k].T
        local = (inside1 - c2[k]) @ r2[k]
        sampled = bool((np.abs(local) <= h2[k]).all(axis=1).any())
        if sampled:
            assert found.overlap[k], k
    # Two axis-aligned boxes: overlap and depth are known exactly.
    one = np.identity(3)[None]
    touching = narrow.box_against_box(
        np.zeros((1, 3)), one, np.ones((1, 3)), np.array([[1.5, 0.2, 0]]), one, np.ones((1, 3))
    )
    assert touching.overlap[0] and touching.depth[0] == pytest.approx(0.5)
    assert touching.normal[0] == pytest.approx([1.0, 0.0, 0.0])


def test_the_broad_phase_finds_every_overlapping_pair_as_boxes_move():
    rng = np.random.default_rng(11)
    n = 1500
    centre, half = rng.uniform(0, 80, (n, 3)), rng.uniform(0.2, 1.5, (n, 3))
    half[0] = 30.0  # one big box (a floor) outside the grid
    broad = GridBroadPhase()
    broad.build(centre - half, centre + half)

    def every_pair() -> np.ndarray:
        i, j = np.triu_indices(n, 1)
        ok = boxes_overlap(centre - half, centre + half, i, j)
        return np.sort(pair_keys(i[ok], j[ok]))

    nothing = np.zeros(0, dtype=np.int64)
    assert np.array_equal(broad.update(nothing, np.zeros((0, 3)), np.zeros((0, 3))), every_pair())
    for _ in range(6):  # 10% move a step; past a quarter moved the grid is rebuilt
        moved = rng.choice(n, n // 10, replace=False)
        centre[moved] += rng.normal(0, 2, (moved.size, 3))
        got = broad.update(moved, (centre - half)[moved], (centre + half)[moved])
        assert np.array_equal(np.sort(got), every_pair())


# ---- events through the collision system ---------------------------------------------


def run(system: CollisionSystem, ctx: FrameContext) -> list:
    system.process(ctx)
    found = ctx.events.peek(object)
    ctx.events.next_frame()
    ctx.events.next_frame()
    return found


def test_a_body_passing_through_a_trigger_enters_once_and_exits_once(world):
    ball = Transform(position=(-5.0, 0.0, 0.0))
    body = world.create_entity(Name("ball"), ball, Collider(shape="sphere", radius=0.5))
    gate = world.create_entity(Transform(), Collider(size=(1, 4, 4), trigger=True))
    system, ctx = CollisionSystem(world), context(world)
    seen = []
    for x in np.linspace(-5.0, 5.0, 41):
        ball.position = (x, 0.0, 0.0)
        seen += run(system, ctx)
    kinds = [type(e) for e in seen]
    assert kinds.count(TriggerEntered) == 1 and kinds.count(TriggerExited) == 1
    assert kinds.count(TriggerStayed) == 8  # touching from x = -1 to 1 (touching counts)
    entered = next(e for e in seen if type(e) is TriggerEntered)
    assert (entered.trigger, entered.other) == (gate, body)


def test_solid_contacts_start_stay_and_end_when_a_body_goes(world):
    ball = Transform(position=(0.0, 3.0, 0.0))
    body = world.create_entity(ball, Collider(shape="sphere", radius=1.0))
    floor = world.create_entity(Transform(position=(0.0, -1.0, 0.0)), Collider(size=(10, 2, 10)))
    system, ctx = CollisionSystem(world), context(world)
    assert run(system, ctx) == []
    ball.position = (0.0, 0.5, 0.0)
    (started,) = run(system, ctx)
    assert type(started) is CollisionStarted and {started.entity, started.other} == {body, floor}
    assert started.depth == pytest.approx(0.5)
    sign = 1.0 if started.entity == floor else -1.0  # the normal points from entity to other
    assert started.normal == pytest.approx([0.0, sign, 0.0])
    assert [type(e) for e in run(system, ctx)] == [CollisionStay]
    world.delete_entity(body)
    (ended,) = run(system, ctx)
    assert type(ended) is CollisionEnded and {ended.entity, ended.other} == {body, floor}


def test_layers_and_masks_choose_which_pairs_meet(world):
    mover = Transform(position=(9.0, 0.0, 0.0))
    world.create_entity(mover, Collider(shape="sphere", radius=1.0, layer="player"))
    world.create_entity(Transform(), Collider(layer="coins", mask=["player"], trigger=True))
    world.create_entity(Transform(), Collider(layer="ghosts", mask=["ghosts"]))
    world.create_entity(Transform(), Collider(layer="walls"))
    system, ctx = CollisionSystem(world), context(world)
    run(system, ctx)
    mover.position = (0.0, 0.0, 0.0)
    kinds = sorted(type(e).__name__ for e in run(system, ctx))
    assert kinds == ["CollisionStarted", "TriggerEntered"]  # the walls and the coin; no ghost


def test_sizes_left_out_fit_the_mesh_bounds_under_the_transform(world):
    world.create_entity(Transform(scale=(2.0, 1.0, 3.0)), Mesh("cube"), Collider())
    world.create_entity(
        Transform(position=(10.0, 0.0, 0.0)), Mesh("sphere"), Collider(shape="sphere")
    )
    world.create_entity(
        Transform(position=(20.0, 0.0, 0.0), scale=(1.0, 3.0, 1.0)),
        Mesh("cube"),
        Collider(shape="capsule", offset=(0.0, 1.0, 0.0)),
    )
    found = physics_scene(world).step() and physics_scene(world).colliders
    assert found.world.half[0] == pytest.approx([2.0, 1.0, 3.0])
    assert found.world.radius[1] == pytest.approx(1.0)
    assert found.world.radius[2] == pytest.approx(1.0)
    assert found.lows[2] == pytest.approx([19.0, 0.0, -1.0])  # raised by the offset: 1 x 3
    assert found.highs[2] == pytest.approx([21.0, 6.0, 1.0])


def test_a_mesh_collider_is_the_terrains_own_triangles(world):
    heights = np.zeros((17, 17), dtype=np.float32)
    heights[8, 8] = 4.0  # one spike
    world.create_entity(
        Terrain(),
        Mesh("heightmap", "h.raw", {"cell_size": 2.0, "height_scale": 1.0}),
        Transform(),
        Collider(shape="mesh"),
    )
    physics_scene(world).source = _Heights({"h.raw": heights})
    ball = Transform(position=(16.0, 4.4, 16.0))
    world.create_entity(ball, Collider(shape="sphere", radius=0.5))
    system, ctx = CollisionSystem(world), context(world)
    assert [type(e) for e in run(system, ctx)] == []  # resting since load: nothing said
    ball.position = (16.0, 4.6, 16.0)
    assert run(system, ctx) == []  # 0.6 over the spike's tip
    ball.position = (16.0, 4.45, 16.0)  # the tip of the spike is 0.45 below its centre
    assert [type(e) for e in run(system, ctx)] == [CollisionStarted]
    ball.position = (4.0, 0.6, 4.0)  # above flat ground, clear of it
    assert [type(e) for e in run(system, ctx)] == [CollisionEnded]
    ball.position = (4.0, 0.4, 4.0)
    assert [type(e) for e in run(system, ctx)] == [CollisionStarted]


class _Heights:
    def __init__(self, maps: dict[str, np.ndarray]) -> None:
        self.maps = maps

    def heightmap(self, name: str) -> np.ndarray:
        return self.maps[name]

    def model(self, name: str):
        raise KeyError(name)


def test_a_broken_collider_field_is_one_error_naming_it(tmp_path: Path):
    text = """
[scene]
name = "t"
version = 1

[[entities]]
name = "box"
transform = {}
collider = { shape = "cone" }
"""
    path = tmp_path / "t.toml"
    with pytest.raises(SceneLoadError) as caught:
        loads_scene(text, path=path, asset_roots=[ASSETS], shader_roots=[SHADERS])
    message = str(caught.value)
    assert "collider.shape" in message and "'capsule'" in message and "cone" in message
    good = text.replace('{ shape = "cone" }', '{ shape = "capsule", mask = ["walls"] }')
    scene = loads_scene(good, path=path, asset_roots=[ASSETS], shader_roots=[SHADERS])
    assert scene.entity("box").components["collider"]["mask"] == ["walls"]


# ---- the character controller ------------------------------------------------------------


def walker(world: World, x: float = 5.0, z: float = 5.0, **kw) -> tuple[int, Transform]:
    feet = Transform(position=(x, 0.0, z))
    entity = world.create_entity(feet, Character(radius=0.4, height=1.8, **kw))
    return entity, feet


def walk(world, system, ctx, entity, move, steps: int) -> CharacterMotion:
    for _ in range(steps):
        motion = world.try_component(entity, CharacterMotion)
        if motion is not None:
            motion.move = np.array(move, dtype=np.float32)
        system.process(ctx)
    return world.component(entity, CharacterMotion)


def test_walking_into_a_wall_at_an_angle_slides_along_it(world):
    ground = terrain(world, FLAT)
    entity, feet = walker(world)
    world.create_entity(Transform(position=(10.5, 1.0, 16.0)), Collider(size=(1, 2, 32)))
    ctx = context(world, ground, dt=1 / 30)
    motion = walk(world, CharacterSystem(world), ctx, entity, (1.0, 0.0, 0.5), 60)
    assert feet.position[0] == pytest.approx(10.0 - 0.4, abs=1e-3)  # against the wall
    assert feet.position[2] > 9.0  # still going along it
    assert motion.grounded and motion.velocity[2] == pytest.approx(5.0 * 0.5 / np.hypot(1, 0.5))


@pytest.mark.parametrize(("ledge", "climbs"), [(0.3, True), (0.5, False)])
def test_a_ledge_is_climbed_up_to_the_step_height_and_not_above(world, ledge, climbs):
    ground = terrain(world, FLAT)
    entity, feet = walker(world, step_height=0.4)
    world.create_entity(Transform(position=(12.0, ledge / 2, 5.0)), Collider(size=(10, ledge, 8)))
    ctx = context(world, ground, dt=1 / 60)
    motion = walk(world, CharacterSystem(world), ctx, entity, (1.0, 0.0, 0.0), 90)
    if climbs:
        assert feet.position[1] == pytest.approx(ledge, abs=1e-3) and feet.position[0] > 7.5
    else:
        assert feet.position[1] == pytest.approx(0.0, abs=1e-3)
        assert feet.position[0] == pytest.approx(7.0 - 0.4, abs=1e-3)
    assert motion.grounded


def test_a_slope_steeper_than_max_slope_blocks_and_a_gentle_one_is_walked(world):
    heights = np.where(np.arange(33) < 10, 0.0, np.arange(33) - 10.0).astype(np.float32)
    ground = terrain(world, np.tile(heights, (33, 1)))  # flat, then 45 degrees from x = 10
    entity, feet = walker(world, max_slope=40.0)
    ctx = context(world, ground, dt=1 / 30)
    walk(world, CharacterSystem(world), ctx, entity, (1.0, 0.0, 0.0), 60)
    assert feet.position[0] < 10.6 and feet.position[1] < 0.6
    other = World()
    try:
        ground = terrain(other, heights.reshape(1, -1).repeat(33, axis=0) * 0 + STEEP / 8.0)
        entity, feet = walker(other, max_slope=40.0)
        ctx = context(other, ground, dt=1 / 30)
        walk(other, CharacterSystem(other), ctx, entity, (1.0, 0.0, 0.0), 60)
        assert feet.position[0] > 14.0  # 7 degrees: walked up, on the surface
        assert feet.position[1] == pytest.approx(ground.height(feet.position[0], 5.0), abs=0.05)
    finally:
        other.delete()


def test_a_jump_rises_and_lands_grounded_again(world):
    ground = terrain(world, FLAT)
    entity, feet = walker(world, jump_speed=6.0, gravity=20.0)
    system, ctx = CharacterSystem(world), context(world, ground, dt=1 / 60)
    motion = walk(world, system, ctx, entity, (0.0, 0.0, 0.0), 3)
    assert motion.grounded
    motion.jump = True
    heights = []
    for _ in range(50):
        system.process(ctx)
        heights.append(float(feet.position[1]))
    assert max(heights) == pytest.approx(6.0**2 / (2 * 20.0), abs=0.06)  # v^2 / 2g
    assert heights[-1] == 0.0 and motion.grounded


def test_a_large_dt_never_leaves_the_feet_below_the_terrain(world):
    ground = terrain(world, STEEP * 0.5, cell=1.0)
    entity, feet = walker(world, x=3.0, z=3.0, max_slope=60.0)
    feet.position = (3.0, 40.0, 3.0)
    ctx = context(world, ground, dt=0.5)
    system = CharacterSystem(world)
    rng = np.random.default_rng(5)
    for _ in range(40):
        direction = rng.normal(size=3)
        walk(world, system, ctx, entity, direction, 1)
        x, y, z = (float(v) for v in feet.position)
        below = float(ground.height(x, z))
        assert np.isnan(below) or y >= below - 1e-4


def test_a_character_walking_into_a_trigger_enters_it_though_it_moved_before_the_step(world):
    ground = terrain(world, FLAT)
    entity, feet = walker(world)
    coin = Transform(position=(8.0, 0.5, 5.0))
    pickup = world.create_entity(coin, Collider(shape="sphere", radius=0.3, trigger=True))
    ctx = context(world, ground, dt=1 / 30)
    characters, collisions = CharacterSystem(world), CollisionSystem(world)
    entered = []
    for _ in range(40):
        motion = world.try_component(entity, CharacterMotion)
        if motion is not None:
            motion.move = np.array([1.0, 0.0, 0.0], dtype=np.float32)
        coin.position[1] = 0.5  # the game touches it: a move the controller's refresh sees
        characters.process(ctx)
        ctx.commands.apply()
        collisions.process(ctx)
        entered += ctx.read(TriggerEntered)
    assert [(e.trigger, e.other) for e in entered] == [(pickup, entity)]
    assert world.try_component(entity, Collider) is None  # its capsule is the engine's own
    assert physics_scene(world).capsules[entity].layer == "character"


def test_the_benchmark_runs_and_its_table_names_every_figure():
    from tools.bench_physics import bench, table

    results = {"100": bench(100, 1, baseline_limit=100)}
    assert results["100"]["contacts per step"] > 0 and results["100"]["10% moving"] > 0
    text = table(results)
    assert "static" in text and "broad phase alone" in text and "baseline" in text


# ---- the docs' examples ---------------------------------------------------------------


def _section() -> str:
    from tests.conftest import REPO

    doc = (REPO / "docs" / "authoring.md").read_text()
    start = doc.index("### Colliders, triggers and characters")
    return doc[start : doc.index("## 9. Sound")]


def test_the_docs_scene_loads_and_its_python_runs_as_written(tmp_path: Path, capsys):
    section = _section()
    toml = section[
        section.index("```toml\n") + 8 : section.index("```\n", section.index("```toml"))
    ]
    scene = loads_scene(
        toml, path=tmp_path / "yard.toml", asset_roots=[ASSETS], shader_roots=[SHADERS]
    )
    assert scene.entity("coin").components["collider"]["mask"] == ["character"]
    assert scene.entity("barrel").components["rigid_body"]["mass"] == 20.0
    assert scene.entity("player").components["character"]["speed"] == 6.0
    blocks = section.split("```python\n")[1:]
    assert len(blocks) == 2
    names: dict[str, object] = {}
    exec(compile(blocks[0].split("```")[0], "docs/authoring.md", "exec"), names)
    assert {"Steer", "Collect"} <= set(names)
    names = {}
    exec(compile(blocks[1].split("```")[0], "docs/authoring.md", "exec"), names)
    try:
        assert capsys.readouterr().out.strip() == "1 [0.1]"
    finally:
        names["world"].delete()  # type: ignore[attr-defined]


def test_a_changed_collider_field_is_seen_and_a_mesh_collider_without_triangles_never_meets(
    world, caplog
):
    ball = Transform(position=(0.0, 0.0, 0.0))
    shape = Collider(shape="sphere", radius=0.5)
    world.create_entity(ball, shape)
    world.create_entity(Transform(position=(3.0, 0.0, 0.0)), Collider(size=(1, 1, 1)))
    world.create_entity(Transform(), Collider(shape="mesh"))  # no mesh: nothing to touch
    system, ctx = CollisionSystem(world), context(world)
    assert run(system, ctx) == []
    assert "mesh collider on an entity with no triangles" in caplog.text
    shape.radius = 2.6  # assigned: the colliders are gathered again (it counts as moved)
    assert [type(e) for e in run(system, ctx)] == [CollisionStarted]
    shape.trigger = True  # now it passes through and says so
    assert sorted(type(e).__name__ for e in run(system, ctx)) == [
        "CollisionEnded",
        "TriggerEntered",
    ]


@pytest.mark.parametrize(("rule", "stops"), [("shore", True), ("wade", False)])
def test_a_shore_bound_character_wades_only_as_deep_as_its_wade_depth(world, rule, stops):
    from engine.components import Water

    slope = np.tile(10.0 - 0.25 * np.arange(33, dtype=np.float32), (33, 1))  # down along +x
    ground = terrain(world, slope)
    lake = Transform(position=(16.0, 6.0, 16.0), rotation=(-90.0, 0.0, 0.0), scale=(16, 16, 1))
    world.create_entity(lake, Water())  # level 6: 1 deep at x = 20, deeper beyond
    entity, feet = walker(world, water=rule, wade_depth=1.0)
    feet.position = (5.0, 8.75, 5.0)
    ctx = context(world, ground, dt=1 / 30)
    walk(world, CharacterSystem(world), ctx, entity, (1.0, 0.0, 0.3), 150)
    if stops:
        assert feet.position[0] == pytest.approx(20.0, abs=0.2)
        assert feet.position[2] > 9.0  # turned along the shore, still walking
    else:
        assert feet.position[0] > 24.0


def test_the_engines_systems_run_physics_at_the_fixed_step_before_the_games_update(world):
    import esper

    from engine.gameplay.runner import SystemRunner
    from engine.systems import engine_system_classes, install_scene_systems

    ground = terrain(world, FLAT)
    entity, feet = walker(world)
    coin = world.create_entity(Transform(position=(6.5, 0.5, 5.0)), Collider(trigger=True))
    heard: list[object] = []

    class Steer(esper.Processor):
        stage = "fixed_update"
        requires = ()

        def process(self, ctx):
            motion = ctx.world.try_component(entity, CharacterMotion)
            if motion is not None:
                motion.move = np.array([1.0, 0.0, 0.0])

    class Listen(esper.Processor):
        requires = ()

        def process(self, ctx):
            heard.extend((ctx.time, e) for e in ctx.read(TriggerEntered))

    registry = {"steer": Steer, "listen": Listen}
    resources = SimpleNamespace(model_revision=0, heightmap={"h.raw": FLAT}.__getitem__)
    install_scene_systems(world, lambda: resources, registry)  # type: ignore[arg-type,return-value]
    runner = SystemRunner(
        world,
        {cls: n for n, cls in registry.items()},
        listed=registry,
        engine_owned=engine_system_classes(),
    )
    ctx = context(world, ground, dt=0.0)
    ctx.fixed_timestep = 0.02
    for _ in range(30):
        ctx.clock.advance(1 / 60)
        runner.run(ctx)
        ctx.events.next_frame()
    (when, event) = heard[0]
    assert len(heard) == 1 and (event.trigger, event.other) == (coin, entity)
    assert 0.0 < when < 0.5 and feet.position[0] > 6.5  # walked 5 units a second from x = 5


def test_entities_coming_and_going_keep_the_others_contacts_and_reuse_rows(world):
    ball = Transform(position=(0.0, 3.0, 0.0))
    body = world.create_entity(ball, Collider(shape="sphere", radius=1.0))
    world.create_entity(Transform(position=(0.0, -1.0, 0.0)), Collider(size=(10, 2, 10)))
    system, ctx = CollisionSystem(world), context(world)
    run(system, ctx)
    ball.position = (0.0, 0.5, 0.0)
    assert [type(e) for e in run(system, ctx)] == [CollisionStarted]
    world.create_entity(Transform(position=(50.0, 0.0, 0.0)))  # unrelated: nothing changes
    assert [type(e) for e in run(system, ctx)] == [CollisionStay]
    scene = physics_scene(world)
    rows_before = len(scene.colliders)
    extra = world.create_entity(Transform(position=(3.0, 0.5, 0.0)), Collider(shape="sphere"))
    kinds = sorted(type(e).__name__ for e in run(system, ctx))
    assert kinds == ["CollisionStarted", "CollisionStay"]  # the new one lands on the floor
    world.delete_entity(extra)
    assert sorted(type(e).__name__ for e in run(system, ctx)) == ["CollisionEnded", "CollisionStay"]
    world.create_entity(Transform(position=(-3.0, 0.5, 0.0)), Collider(shape="sphere"))
    run(system, ctx)
    assert len(scene.colliders) == rows_before  # the freed row was taken again
    assert int((scene.colliders.entity >= 0).sum()) == 3 and body in scene.colliders.entity


def test_a_move_right_after_the_first_look_reaches_the_broad_phase(world):
    ball = Transform(position=(-5.0, 0.0, 0.0))
    world.create_entity(ball, Collider(shape="sphere", radius=0.5))
    world.create_entity(Transform(), Collider(trigger=True))
    physics_scene(world).refresh()  # the first look: a controller's, before anything moved
    ball.position = (0.0, 0.0, 0.0)  # then it moves once and stays
    system, ctx = CollisionSystem(world), context(world)
    assert [type(e) for e in run(system, ctx)] == [TriggerEntered]
    assert [type(e) for e in run(system, ctx)] == [TriggerStayed]
