"""Rigid bodies through pybullet (the physics extra); skipped where it is not installed,
except the one test that the engine says what to install."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from engine.clock import SceneClock
from engine.components import Collider, RigidBody, Transform
from engine.errors import TarnError
from engine.gameplay.commands import Commands
from engine.gameplay.context import FrameContext
from engine.gameplay.events import Events
from engine.input import InputState
from engine.physics.rigid import MISSING, RigidBodySystem, load_pybullet
from engine.world import World


def _have_bullet() -> bool:
    try:
        import pybullet  # noqa: F401
    except ImportError:
        return False
    return True


needs_bullet = pytest.mark.skipif(
    not _have_bullet(), reason="pybullet is not installed (pip install -e '.[physics]')"
)


@pytest.fixture
def world():
    w = World()
    yield w
    w.delete()


def context(world: World, dt: float = 1 / 60) -> FrameContext:
    clock = SceneClock()
    clock.dt = dt
    return FrameContext(world, clock, InputState(), Commands(world), Events())


def floor(world: World) -> int:
    return world.create_entity(Transform(position=(0.0, -0.5, 0.0)), Collider(size=(40, 1, 40)))


def settle(system: RigidBodySystem, ctx: FrameContext, steps: int) -> None:
    for _ in range(steps):
        system.process(ctx)


def test_without_pybullet_a_scene_with_bodies_fails_once_naming_the_extra(world, monkeypatch):
    monkeypatch.setitem(sys.modules, "pybullet", None)  # import pybullet now raises
    with pytest.raises(TarnError, match=r"pip install -e '\.\[physics\]'"):
        load_pybullet()
    world.create_entity(Transform(), Collider(), RigidBody())
    system = RigidBodySystem(world)
    with pytest.raises(TarnError) as caught:
        system.process(context(world))
    assert str(caught.value) == MISSING
    system.process(context(world))  # said once: later steps do nothing


@needs_bullet
def test_a_box_falls_onto_the_floor_and_comes_to_rest_on_it(world):
    floor(world)
    box = Transform(position=(0.0, 3.0, 0.0), rotation=(0.0, 30.0, 0.0))
    world.create_entity(box, Collider(size=(1, 1, 1)), RigidBody(mass=2.0))
    system, ctx = RigidBodySystem(world), context(world)
    settle(system, ctx, 240)
    assert box.position[1] == pytest.approx(0.5, abs=0.02)
    assert abs(box.rotation[0]) < 1.0 and abs(box.rotation[2]) < 1.0  # flat on its face
    assert box.rotation[1] == pytest.approx(30.0, abs=1.0)


@needs_bullet
def test_a_stack_of_boxes_comes_to_rest(world):
    floor(world)
    boxes = [Transform(position=(0.0, 0.6 + 1.05 * k, 0.0)) for k in range(4)]
    for t in boxes:
        world.create_entity(t, Collider(size=(1, 1, 1)), RigidBody(mass=1.0, friction=0.8))
    system, ctx = RigidBodySystem(world), context(world)
    settle(system, ctx, 300)
    heights = [float(t.position[1]) for t in boxes]
    assert heights == pytest.approx([0.5, 1.5, 2.5, 3.5], abs=0.05)
    before = np.array([t.position.copy() for t in boxes])
    settle(system, ctx, 30)
    assert np.abs(np.array([t.position for t in boxes]) - before).max() < 1e-3  # at rest


@needs_bullet
def test_removing_an_entity_removes_its_body_and_the_last_one_closes_bullet(world):
    floor(world)
    ball = world.create_entity(
        Transform(position=(0.0, 2.0, 0.0)), Collider(shape="sphere", radius=0.5), RigidBody()
    )
    crate = world.create_entity(Transform(position=(3.0, 2.0, 0.0)), Collider(), RigidBody())
    system, ctx = RigidBodySystem(world), context(world)
    settle(system, ctx, 2)
    assert system.bodies is not None
    bullet, client = system.bodies.bullet, system.bodies.client
    assert bullet.getNumBodies(physicsClientId=client) == 3  # the floor is a static body
    world.delete_entity(ball)
    settle(system, ctx, 1)
    assert bullet.getNumBodies(physicsClientId=client) == 2 and ball not in system.bodies.bodies
    world.delete_entity(crate)
    settle(system, ctx, 1)
    assert system.bodies is None


@needs_bullet
def test_a_bouncy_ball_bounces_and_a_kinematic_paddle_follows_its_transform(world):
    floor(world)
    ball = Transform(position=(0.0, 2.0, 0.0))
    world.create_entity(ball, Collider(shape="sphere", radius=0.5), RigidBody(restitution=0.9))
    paddle = Transform(position=(5.0, 0.5, 0.0))
    world.create_entity(paddle, Collider(size=(1, 1, 1)), RigidBody(kinematic=True))
    system, ctx = RigidBodySystem(world), context(world)
    heights = []
    for k in range(120):
        paddle.position = (5.0, 0.5, k * 0.01)
        system.process(ctx)
        heights.append(float(ball.position[1]))
    lowest = int(np.argmin(heights))
    assert heights[lowest] < 0.6 and max(heights[lowest:]) > 1.2  # it came back up
    assert system.bodies is not None
    bullet, bodies = system.bodies.bullet, system.bodies.bodies
    (kinematic,) = [b for b in bodies.values() if b.body is not None and b.body.kinematic]
    position, _ = bullet.getBasePositionAndOrientation(
        kinematic.id, physicsClientId=system.bodies.client
    )
    assert position == pytest.approx((5.0, 0.5, 1.19), abs=1e-5)


@needs_bullet
def test_a_ball_rolls_down_a_mesh_collider_terrain_and_stays_on_it(world, monkeypatch):
    from engine.components import Mesh, Terrain
    from engine.physics import physics_scene, rigid

    monkeypatch.setattr(rigid, "MESH_CHUNK", 100)  # Bullet takes big meshes in chunks

    heights = np.tile(np.arange(17, dtype=np.float32)[::-1] * 0.5, (17, 1))  # falls along +x
    world.create_entity(
        Terrain(),
        Mesh("heightmap", "h.raw", {"cell_size": 1.0, "height_scale": 1.0}),
        Transform(),
        Collider(shape="mesh"),
    )

    class Heights:
        def heightmap(self, name: str) -> np.ndarray:
            return heights

        def model(self, name: str):
            raise KeyError(name)

    physics_scene(world).source = Heights()
    ball = Transform(position=(4.0, 7.0, 8.0))
    world.create_entity(ball, Collider(shape="sphere", radius=0.5), RigidBody(friction=0.5))
    system, ctx = RigidBodySystem(world), context(world)
    for _ in range(90):
        system.process(ctx)
        x = float(ball.position[0])
        ground = (16 - x) * 0.5 if 0 <= x <= 16 else -np.inf
        assert ball.position[1] >= ground + 0.5 - 0.05  # never sinks into the slope
    assert ball.position[0] > 5.0  # rolled downhill, along +x
    assert system.bodies is not None
    chunks = [b for b in system.bodies.bodies.values() if len(b.ids) > 1]
    assert [len(b.ids) for b in chunks] == [6]  # 16 x 16 cells, 512 triangles


@needs_bullet
def test_a_dropped_simulation_disconnects_its_bullet_client(world):
    import gc

    world.create_entity(Transform(), Collider(), RigidBody())
    system = RigidBodySystem(world)
    system.process(context(world))
    assert system.bodies is not None
    bullet, client = system.bodies.bullet, system.bodies.client
    assert bullet.isConnected(physicsClientId=client)
    del system
    gc.collect()
    assert not bullet.isConnected(physicsClientId=client)
