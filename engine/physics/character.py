"""The character controller: a capsule that walks, slides, climbs steps, falls and jumps.

A kinematic controller, as Godot's ``CharacterBody3D`` and PhysX's controller are: no
forces, a position moved by what the game asks (:class:`~engine.components.CharacterMotion`)
and pushed out of whatever it would overlap. Each step is cut into sub-steps no longer
than half the radius (so no wall is stepped through at a large ``dt``), and each
sub-step goes *up* by ``step_height`` (when on the ground), *across* by the walk, then
*down* by the lift, the fall and, on the ground, a snap of ``step_height`` (so it walks
down slopes and stairs instead of flying off them). A contact steeper than ``max_slope``
pushes only sideways, so a wall or a steep ramp is slid along, not climbed; a ledge no
higher than the lift is walked onto. The terrain is the ground's surface
(``ctx.ground``): the feet never end a sub-step below it, and where it is steeper than
``max_slope`` the walk uphill is turned along the slope's contour instead. A character
with ``water = "shore"`` walks into water (``ctx.ground.water_depth``) only as deep as
``wade_depth``, and is turned along the shore there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from engine.components import Character, CharacterMotion, Collider, Transform
from engine.gameplay.ground import WorldGround
from engine.physics.narrow import Contacts
from engine.physics.scene import PhysicsScene, physics_scene
from engine.physics.shapes import ALL_LAYERS, ROUND, Shapes
from engine.world import World

MAX_SUBSTEPS = 64  # a huge dt moves at most this many sub-steps (each then longer)
RESOLVE_PASSES = 6  # push-outs a sub-step tries before it stops where it is
SKIN = 1e-4  # pushed this much beyond touching, so the next test starts apart
TOUCH_STEPS = 8  # halvings that find where a falling capsule touches: 1/256 of a slice
_UP = np.array([0.0, 1.0, 0.0])


@dataclass
class _Walker:
    """One character's step: its shape, its limits, what it stands on."""

    scene: PhysicsScene
    ground: WorldGround | None
    entity: int
    character: Character
    layer: int
    mask: int
    cos_max: float

    def probe(self, feet: np.ndarray) -> tuple[Shapes, np.ndarray, np.ndarray]:
        r, h = self.character.radius, self.character.height
        shape = Shapes.zeros(1)
        shape.kind[0] = ROUND
        shape.seg_a[0] = feet + (0.0, r, 0.0)
        shape.seg_b[0] = feet + (0.0, max(h - r, r), 0.0)
        shape.centre[0] = (shape.seg_a[0] + shape.seg_b[0]) / 2.0
        shape.radius[0] = r
        return shape, feet - (r, 0.0, r), feet + (r, max(h, 2 * r), r)

    def contacts(self, feet: np.ndarray) -> Contacts:
        shape, low, high = self.probe(feet)
        # On a terrain, the ground's surface is what it stands on; its mesh collider (the
        # same ground, as triangles) would only make it stand twice.
        _rows, found = self.scene.touching(
            shape, low, high, self.layer, self.mask, self.entity, terrain=self.ground is None
        )
        return found

    def resolve(self, feet: np.ndarray) -> tuple[np.ndarray, bool, bool, np.ndarray]:
        """Push the feet out of the colliders along the contact normals: (feet, on walkable
        ground, hit a ceiling, the ground's normal)."""
        grounded, ceiling, normal = False, False, _UP.copy()
        for _ in range(RESOLVE_PASSES):
            found = self.contacts(feet)
            if not found.overlap.any():
                break
            k = int(np.argmax(found.depth))
            out = -found.normal[k]  # from the collider towards the character
            feet = feet + out * (float(found.depth[k]) + SKIN)
            if found.surface[k][1] >= self.cos_max and out[1] > 0.0:
                grounded, normal = True, found.surface[k]
            ceiling |= bool(out[1] < -self.cos_max)
        return feet, grounded, ceiling, normal

    def sideways(self, feet: np.ndarray) -> np.ndarray:
        """Push the feet out of walls sideways only: a walk slides along a wall or a ledge
        too high for the lift, and never climbs it."""
        for _ in range(RESOLVE_PASSES):
            found = self.contacts(feet)
            side = -found.normal.copy()
            side[:, 1] = 0.0
            length = np.linalg.norm(side, axis=1)
            usable = found.overlap & (length > 0.05)
            if not usable.any():
                break
            k = int(np.argmax(np.where(usable, found.depth, -np.inf)))
            push = (float(found.depth[k]) + SKIN) / max(float(length[k]), 0.3)
            feet = feet + side[k] / length[k] * push
        return feet

    def terrain(self, feet: np.ndarray) -> tuple[float, np.ndarray] | None:
        """The terrain's height and normal under the feet, or None off every terrain."""
        if self.ground is None:
            return None
        height = float(self.ground.height(feet[0], feet[2]))
        if math.isnan(height):
            return None
        return height, np.asarray(self.ground.normal(feet[0], feet[2]), np.float64)

    def walkable_walk(self, start: np.ndarray, walk: np.ndarray) -> np.ndarray:
        """The walk, turned along the contour where the terrain ahead is too steep to
        climb, or (``water = "shore"``) where the water ahead is too deep to wade."""
        for _ in range(3):
            ahead = self.terrain(start + walk)
            if ahead is None:
                return walk
            height, normal = ahead
            downhill = np.array([normal[0], 0.0, normal[2]])
            downhill /= max(float(np.linalg.norm(downhill)), 1e-12)
            if self._too_steep(start, walk, height, normal):
                walk = walk - downhill * float(walk @ downhill)  # along the slope's contour
            elif self._too_deep(start, walk):
                walk = walk - downhill * max(float(walk @ downhill), 0.0)  # along the shore
                if not self._too_deep(start, walk):
                    return walk
                return np.zeros(3)
            else:
                return walk
        return np.zeros(3)

    def _too_steep(
        self, start: np.ndarray, walk: np.ndarray, height: float, normal: np.ndarray
    ) -> bool:
        """Uphill onto ground steeper than ``max_slope``."""
        uphill = float(walk @ np.array([normal[0], 0.0, normal[2]])) < 0.0
        return normal[1] < self.cos_max and height > start[1] + 1e-6 and uphill

    def _too_deep(self, start: np.ndarray, walk: np.ndarray) -> bool:
        """Deeper into water than ``wade_depth`` (a shore-bound character's rule)."""
        if self.character.water != "shore" or self.ground is None or not walk.any():
            return False
        here = float(self.ground.water_depth(start[0], start[2]))
        ahead = float(self.ground.water_depth(start[0] + walk[0], start[2] + walk[2]))
        if math.isnan(ahead):
            return False
        deeper = math.isnan(here) or ahead > here
        return deeper and ahead > self.character.wade_depth

    def substep(
        self, feet: np.ndarray, walk: np.ndarray, rise: float, grounded: bool
    ) -> tuple[np.ndarray, bool, bool, np.ndarray]:
        """Up, across, down (see the module); (feet, grounded, ceiling, ground normal)."""
        lift = self.character.step_height if grounded else 0.0
        up, _, ceiling, _ = self.resolve(feet + (0.0, lift, 0.0))
        lift = max(float(up[1] - feet[1]), 0.0)
        walk = self.walkable_walk(feet, walk)
        across = self.sideways(up + walk)
        drop = lift - rise
        if drop <= 0.0:  # rising faster than the lift: up, against any ceiling
            risen, _, hit, _ = self.resolve(across + (0.0, -drop, 0.0))
            landed, on_ground, normal = self._on_terrain(risen, False, _UP.copy())
            return landed, on_ground, ceiling | hit, normal
        snap = self.character.step_height if grounded and rise <= 0.0 else 0.0
        top = float(feet[1]) + (self.character.step_height if grounded else 0.0)  # stands on
        landed, on_ground, normal = self._drop(across, drop, snap, top)
        return landed, on_ground, ceiling, normal

    def _drop(
        self, feet: np.ndarray, drop: float, snap: float, top: float
    ) -> tuple[np.ndarray, bool, np.ndarray]:
        """Lower the feet by ``drop`` in slices of half a radius and stand on the first
        thing met, at the height where it is just touched; met only in the ``snap``
        beyond, the feet stick to it if it is walkable; otherwise they fall by ``drop``.
        Something too steep to stand on, or an edge above ``top`` (which the capsule's
        round bottom could ride up), pushes the feet off it instead."""
        reach = drop + snap
        count = max(math.ceil(reach / (0.5 * self.character.radius)), 1)
        floor = self.terrain(feet)
        free, k, pushes = 0.0, 1, 0
        while k <= count:
            down = reach * k / count
            probe = feet - (0.0, down, 0.0)
            if floor is not None and probe[1] <= floor[0]:
                if down > drop and floor[1][1] < self.cos_max:
                    break  # a snap never sticks to ground too steep to stand on
                return self._on_terrain(probe, False, _UP.copy())
            if not self.contacts(probe).overlap.any():
                free, k = down, k + 1
                continue
            touch, surface, point = self._touching(feet, free, down)
            if surface[1] >= self.cos_max and point[1] <= top + 1e-6:
                return self._on_terrain(feet - (0.0, touch, 0.0), True, surface)
            if down > drop:
                break
            # Too steep, or an edge too high: off it sideways, and on down from there.
            shifted = self.sideways(probe) - probe
            if pushes == RESOLVE_PASSES or not shifted.any():
                return self._on_terrain(probe + shifted, False, _UP.copy())
            feet, pushes = feet + shifted, pushes + 1
            floor = self.terrain(feet)
        return self._on_terrain(feet - (0.0, drop, 0.0), False, _UP.copy())

    def _touching(
        self, feet: np.ndarray, free: float, hit: float
    ) -> tuple[float, np.ndarray, np.ndarray]:
        """How far down the feet just touch (between ``free`` and ``hit``, halving the gap
        ``TOUCH_STEPS`` times), the surface they touch there and the point."""
        found = self.contacts(feet - (0.0, hit, 0.0))
        k = int(np.argmax(found.depth))
        surface, point = found.surface[k], found.point[k]
        for _ in range(TOUCH_STEPS):
            middle = (free + hit) / 2.0
            found = self.contacts(feet - (0.0, middle, 0.0))
            if found.overlap.any():
                hit = middle
                k = int(np.argmax(found.depth))
                surface, point = found.surface[k], found.point[k]
            else:
                free = middle
        return free, surface, point

    def _on_terrain(
        self, feet: np.ndarray, grounded: bool, normal: np.ndarray
    ) -> tuple[np.ndarray, bool, np.ndarray]:
        """Never below the terrain; standing on it where it is not too steep."""
        below = self.terrain(feet)
        if below is not None and feet[1] <= below[0] + 1e-5:
            feet = np.array([feet[0], below[0], feet[2]])
            if below[1][1] >= self.cos_max:
                grounded, normal = True, below[1]
        return feet, grounded, normal


def move_characters(world: World, dt: float, ground: WorldGround | None) -> None:
    """One step of every character (the transform's position is its feet)."""
    scene = physics_scene(world)
    scene.refresh()
    for entity, (transform, character) in world.query(Transform, Character):
        motion = world.try_component(entity, CharacterMotion)
        if motion is None:
            motion = CharacterMotion()
            world.add_component(entity, motion)
        step_character(scene, ground, entity, transform, character, motion, dt)


def step_character(
    scene: PhysicsScene,
    ground: WorldGround | None,
    entity: int,
    transform: Transform,
    character: Character,
    motion: CharacterMotion,
    dt: float,
) -> None:
    """Move one character by ``motion`` over ``dt`` seconds and say what it found."""
    if dt <= 0.0:
        return
    collider = scene.world.try_component(entity, Collider) or scene.capsules.get(entity)
    layer = scene.layers.bit(collider.layer) if collider is not None else 1
    mask = scene.layers.mask(list(collider.mask)) if collider is not None else ALL_LAYERS
    cos_max = math.cos(math.radians(character.max_slope)) - 1e-9
    walker = _Walker(scene, ground, entity, character, layer, mask, cos_max)
    feet = np.asarray(transform.position, np.float64).copy()
    start = feet.copy()
    grounded = bool(motion.grounded)
    fall = float(motion.velocity[1])
    if grounded and motion.jump:
        fall, grounded = float(character.jump_speed), False
    motion.jump = False
    fall -= character.gravity * dt
    walk = np.array([motion.move[0], 0.0, motion.move[2]], np.float64)
    length = float(np.linalg.norm(walk))
    if length > 1.0:
        walk /= length
    walk *= character.speed * dt
    reach = max(float(np.linalg.norm(walk)), abs(fall * dt))
    count = int(min(max(math.ceil(reach / (0.5 * character.radius)), 1), MAX_SUBSTEPS))
    normal = _UP.copy()
    for _ in range(count):
        feet, grounded, ceiling, normal = walker.substep(
            feet, walk / count, fall * dt / count, grounded
        )
        if grounded and fall < 0.0:
            fall = 0.0
        if ceiling and fall > 0.0:
            fall = 0.0
    transform.position = feet
    moved = (feet - start) / dt
    motion.velocity = np.array([moved[0], fall, moved[2]], np.float32)
    motion.grounded = grounded
    motion.ground_normal = np.asarray(normal, np.float32)
