"""Rigid bodies through pybullet (the ``physics`` extra): falling, bouncing, resting.

Why pybullet: a rigid-body solver (contact manifolds, friction cones, stacking that
comes to rest, restitution, sleeping) is years of careful work; Bullet has had them
for fifteen years, is kept up, ships wheels for every platform and runs headless
(``DIRECT``, no window). So Tarn keeps its own colliders for queries and events (numpy,
in bulk) and hands bodies to Bullet.

Each fixed step, :class:`BulletBodies` follows the world: every entity with a
``rigid_body`` and a ``collider`` is a body (mass 0 or ``kinematic``: moved by the game,
pushing others); every other solid collider is a static body (a level's boxes, a mesh
collider's triangles: give the terrain ``collider = { shape = "mesh" }``), moved when its
transform moves, with friction and restitution 1 (Bullet multiplies a pair's: so a body's
own values are what it has against the level). Bodies come and go with their entities.
Bullet steps by ``ctx.dt`` and the dynamic bodies' poses are written back in bulk into
the transform store (which the renderer and the colliders read).
"""

from __future__ import annotations

import logging
import math
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from itertools import chain
from typing import TYPE_CHECKING, Any

import numpy as np

from engine.components import Collider, RigidBody, Transform
from engine.errors import TarnError
from engine.physics.scene import PhysicsScene, physics_scene
from engine.physics.shapes import BOX, MESH, ROUND, ColliderSet
from engine.physics.systems import _Physics
from engine.world import World

if TYPE_CHECKING:
    from engine.resources.manager import ResourceManager

log = logging.getLogger(__name__)

MISSING = "rigid_body needs pybullet, the physics extra: pip install -e '.[physics]'"
GRAVITY = -9.81  # units a second squared along -Y (a unit is a metre to Bullet)
MESH_CHUNK = 40_000  # triangles a Bullet mesh shape: 120,000 vertices, under its 131,072
_Y_FROM_Z = (-math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5))  # Bullet's capsules lie along Z


def load_pybullet() -> Any:
    """The pybullet module, or a TarnError naming the extra to install."""
    try:
        import pybullet
    except ImportError as exc:
        raise TarnError(MISSING) from exc
    return pybullet


@dataclass
class _Body:
    ids: list[int]  # Bullet bodies: one, or a mesh's chunks
    dynamic: bool
    collider: Collider
    body: RigidBody | None
    shape_key: tuple[Any, ...]

    @property
    def id(self) -> int:
        return self.ids[0]


class BulletBodies:
    """One world's bodies in one pybullet client (``DIRECT``: no window, no GUI)."""

    def __init__(self, world: World, gravity: float = GRAVITY) -> None:
        self.world = world
        self.bullet = load_pybullet()
        self.client = self.bullet.connect(self.bullet.DIRECT)
        self._finalizer = weakref.finalize(
            self, self.bullet.disconnect, physicsClientId=self.client
        )
        self.bullet.setGravity(0.0, gravity, 0.0, physicsClientId=self.client)
        self.bodies: dict[int, _Body] = {}
        self._dt = 0.0
        self._seen: ColliderSet | None = None
        self._revision = -1
        self._tick = -1
        self._dynamic_ids: list[int] = []  # Bullet ids of the dynamic bodies, and their
        self._dynamic_rows = np.zeros(0, dtype=np.int64)  # transform store rows
        self._follows = np.zeros(0, dtype=bool)  # per collider row: a body that follows it

    def close(self) -> None:
        """Disconnect the Bullet client (also done when this object is dropped: a scene
        switched away from does not leave its simulation behind)."""
        self._finalizer()
        self.client = -1

    def step(self, scene: PhysicsScene, dt: float) -> None:
        """Follow the world, step Bullet by ``dt`` and write the bodies' poses back."""
        if dt <= 0.0:
            return
        scene.refresh(place_shapes=False)  # the collision step places them
        self._follow(scene.colliders)
        if dt != self._dt:
            self.bullet.setTimeStep(dt, physicsClientId=self.client)
            self._dt = dt
        self.bullet.stepSimulation(physicsClientId=self.client)
        self._write_back()

    # ---- bodies as entities come and go ------------------------------------------------

    def _follow(self, found: ColliderSet) -> None:
        """Bodies for a regathered collider set; moved static and kinematic bodies placed."""
        store = self.world.transforms
        if found is not self._seen or found.revision != self._revision:
            self._seen, self._revision = found, found.revision
            self._gather(found)
        moved = np.flatnonzero((store.versions[found.rows] > self._tick) & self._follows)
        self._tick = store.tick
        for entity in found.entity[moved].tolist():
            known = self.bodies.get(entity)
            if known is not None:
                self._place(known.ids, self.world.component(entity, Transform))

    def _gather(self, found: ColliderSet) -> None:
        """Make the bodies that are new or changed, remove those whose entity went."""
        seen: set[int] = set()
        for row, entity in enumerate(found.entity.tolist()):
            if entity < 0 or found.trigger[row] or found.world.kind[row] not in (ROUND, BOX, MESH):
                continue
            seen.add(entity)
            body = self.world.try_component(entity, RigidBody)
            key = _shape_key(found, row, body)
            known = self.bodies.get(entity)
            if known is not None and (
                known.shape_key != key or known.collider is not found.colliders[row]
            ):
                self._remove(entity)
                known = None
            if known is None:
                transform = self.world.component(entity, Transform)
                try:
                    self.bodies[entity] = self._add(found, row, transform, body, key)
                except self.bullet.error as exc:  # one body, not the simulation
                    _say_once(self.world, entity, f"has no body: Bullet refused it ({exc})")
        for entity in [e for e in self.bodies if e not in seen]:
            self._remove(entity)
        rows = dict(zip(found.entity.tolist(), found.rows.tolist(), strict=True))
        dynamic = [(b.id, rows[e]) for e, b in self.bodies.items() if b.dynamic]
        self._dynamic_ids = [i for i, _ in dynamic]
        self._dynamic_rows = np.array([r for _, r in dynamic], dtype=np.int64)
        bodies = self.bodies
        self._follows = np.array(
            [e in bodies and not bodies[e].dynamic for e in found.entity.tolist()], dtype=bool
        )

    def _add(
        self,
        found: ColliderSet,
        row: int,
        transform: Transform,
        body: RigidBody | None,
        key: tuple[Any, ...],
    ) -> _Body:
        """A collider's Bullet body (bodies, for a mesh's chunks) at its entity's pose."""
        shapes = self._shapes(found, row, transform)
        dynamic = body is not None and body.mass > 0.0 and not body.kinematic
        mass = body.mass if dynamic and body is not None else 0.0
        position, orientation = _pose(transform)
        bullet, client = self.bullet, self.client
        # Bullet multiplies two bodies' friction and restitution: the level's colliders
        # are 1 for both, so a body's own values are what it has against the level.
        friction = 1.0 if body is None else body.friction
        restitution = 1.0 if body is None else body.restitution
        made = []
        for shape in shapes:
            made.append(
                bullet.createMultiBody(
                    baseMass=mass,
                    baseCollisionShapeIndex=shape,
                    basePosition=position,
                    baseOrientation=orientation,
                    physicsClientId=client,
                )
            )
            bullet.changeDynamics(
                made[-1],
                -1,
                lateralFriction=friction,
                restitution=restitution,
                physicsClientId=client,
            )
        collider = found.colliders[row]
        assert collider is not None  # a live row
        return _Body(made, dynamic, collider, body, key)

    def _shapes(self, found: ColliderSet, row: int, transform: Transform) -> list[int]:
        """Collision shapes in the body's frame (the entity's transform, scale baked in):
        one, or a mesh's chunks."""
        kind = int(found.world.kind[row])
        if kind == MESH:
            scale = np.abs(np.asarray(transform.scale, np.float64))
            return self._mesh_shapes(found, row, scale)
        return [self._shape(found, row, transform)]

    def _shape(self, found: ColliderSet, row: int, transform: Transform) -> int:
        """A box, sphere or capsule's collision shape in the body's frame."""
        bullet, client = self.bullet, self.client
        kind = int(found.world.kind[row])
        centre = (found.local_centre[row] * np.asarray(transform.scale, np.float64)).tolist()
        if kind == BOX:
            return int(
                bullet.createCollisionShape(
                    bullet.GEOM_BOX,
                    halfExtents=found.world.half[row].tolist(),
                    collisionFramePosition=centre,
                    physicsClientId=client,
                )
            )
        if kind == ROUND:
            radius = float(found.world.radius[row])
            length = float(np.linalg.norm(found.world.seg_b[row] - found.world.seg_a[row]))
            if length <= 1e-9:
                return int(
                    bullet.createCollisionShape(
                        bullet.GEOM_SPHERE,
                        radius=radius,
                        collisionFramePosition=centre,
                        physicsClientId=client,
                    )
                )
            return int(
                bullet.createCollisionShape(
                    bullet.GEOM_CAPSULE,
                    radius=radius,
                    height=length,
                    collisionFramePosition=centre,
                    collisionFrameOrientation=_Y_FROM_Z,
                    physicsClientId=client,
                )
            )
        raise ValueError(f"collider kind {kind} has no Bullet shape")

    def _mesh_shapes(self, found: ColliderSet, row: int, scale: np.ndarray) -> list[int]:
        """Static triangle meshes: the collider's triangles, scaled into the body's frame,
        in chunks (Bullet takes at most 131,072 vertices a shape; a 257 x 257 terrain
        has 131,072 triangles)."""
        geometry = found.geometries[int(found.world.geometry[row])]
        assert geometry is not None
        corners = _triangles(geometry) * scale
        shapes = []
        for start in range(0, len(corners), MESH_CHUNK):
            vertices = corners[start : start + MESH_CHUNK].reshape(-1, 3)
            shapes.append(
                int(
                    self.bullet.createCollisionShape(
                        self.bullet.GEOM_MESH,
                        vertices=vertices.tolist(),
                        indices=list(range(len(vertices))),
                        physicsClientId=self.client,
                    )
                )
            )
        return shapes

    def _place(self, ids: list[int], transform: Transform) -> None:
        position, orientation = _pose(transform)
        for body in ids:
            self.bullet.resetBasePositionAndOrientation(
                body, position, orientation, physicsClientId=self.client
            )

    def _remove(self, entity: int) -> None:
        known = self.bodies.pop(entity, None)
        if known is not None:
            for body in known.ids:
                self.bullet.removeBody(body, physicsClientId=self.client)

    def _write_back(self) -> None:
        """The dynamic bodies' poses into the transform store, in bulk."""
        if not self._dynamic_ids:
            return
        bullet, client = self.bullet, self.client
        count = len(self._dynamic_ids)
        read = bullet.getBasePositionAndOrientation
        poses = chain.from_iterable(
            chain(*read(i, physicsClientId=client)) for i in self._dynamic_ids
        )
        flat = np.fromiter(poses, dtype=np.float64, count=7 * count).reshape(count, 7)
        positions, quaternions = flat[:, :3], flat[:, 3:]
        store = self.world.transforms
        store.write(self._dynamic_rows, "position", positions)
        store.write(self._dynamic_rows, "rotation", np.degrees(euler_xyz(quaternions)))


def euler_xyz(quaternions: np.ndarray) -> np.ndarray:
    """(x, y, z, w) quaternions as the angles of ``Rz @ Ry @ Rx`` (radians), in bulk: what
    ``pybullet.getEulerFromQuaternion`` gives one at a time."""
    x, y, z, w = quaternions.T
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=1)


def _pose(transform: Transform) -> tuple[list[float], Any]:
    """A transform's position and its X-then-Y-then-Z rotation as Bullet's quaternion
    (Bullet's Euler order is the same: roll about X, pitch about Y, then yaw about Z)."""
    import pybullet

    angles = np.radians(np.asarray(transform.rotation, np.float64)).tolist()
    return np.asarray(transform.position, np.float64).tolist(), pybullet.getQuaternionFromEuler(
        angles
    )


def _shape_key(found: ColliderSet, row: int, body: RigidBody | None) -> tuple[Any, ...]:
    """What a body is made from: when it changes, the body is made again."""
    sizes = (found.world.half[row].round(6).tobytes(), round(float(found.world.radius[row]), 6))
    settings = (
        None if body is None else (body.mass, body.friction, body.restitution, body.kinematic)
    )
    return (int(found.world.kind[row]), sizes, settings)


def _triangles(geometry: Any) -> np.ndarray:
    """Every triangle of a mesh collider's geometry as (n, 3, 3) corners."""
    from engine.queries.geometry import HeightfieldGeometry

    if isinstance(geometry, HeightfieldGeometry):
        cells = geometry.tree.count
        items = np.arange(2 * cells)
        p0, e1, e2 = geometry._corners(items)
    else:
        p0, e1, e2 = geometry.v0, geometry.e1, geometry.e2
    return np.stack([p0, p0 + e1, p0 + e2], axis=1)


def _say_once(world: World, entity: int, what: str) -> None:
    from engine.queries import entity_label

    key = f"rigid_body:{entity}:{what}"
    if key not in world.said:
        world.said.add(key)
        log.warning("%s %s", entity_label(world, entity), what)


class RigidBodySystem(_Physics):
    """Step the world's rigid bodies through pybullet, after the characters moved and
    before the contacts are found (see :mod:`engine.physics.rigid`)."""

    requires = (RigidBody,)

    def __init__(self, world: World, resources: Callable[[], ResourceManager] | None = None):
        super().__init__(world, resources)
        self.bodies: BulletBodies | None = None
        self._failed = False

    def process(self, ctx: Any) -> None:
        """One Bullet step of ``ctx.dt``; Bullet is started with the first body and
        closed with the last."""
        if self._failed:
            return
        if not self.world.component_list(RigidBody):
            if self.bodies is not None:  # the last body went: so does the Bullet client
                self.bodies.close()
                self.bodies = None
            return
        if self.bodies is None:
            try:
                self.bodies = BulletBodies(self.world)
            except TarnError:
                self._failed = True  # said once: the scene plays on without bodies
                raise
        self._scene_source(ctx)
        self.bodies.step(physics_scene(self.world), float(ctx.dt))
