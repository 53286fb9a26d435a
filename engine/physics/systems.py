"""The physics systems the engine installs (``engine.systems.engine_systems``).

All run at the end of ``fixed_update`` (once a frame with the frame's ``dt`` when the
scene sets no ``fixed_timestep``), after the game's own fixed-step systems have said
where to go: characters move first, then bodies, then the contacts of where everything
now is become events, which the game's systems read in the same frame's ``update``.
Each does nothing, at the cost of a look-up, in a scene without its components.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import esper

from engine.components import Character, Collider
from engine.physics.character import move_characters
from engine.physics.scene import Pairs, contact_events, physics_scene
from engine.world import World

if TYPE_CHECKING:
    from engine.resources.manager import ResourceManager


class _Physics(esper.Processor):
    stage = "fixed_update"

    def __init__(self, world: World, resources: Callable[[], ResourceManager] | None = None):
        super().__init__()
        self.world = world
        self.resources = resources

    def _scene_source(self, ctx: Any) -> None:
        scene = physics_scene(self.world)
        services = getattr(ctx, "services", None)
        source = getattr(services, "geometry", None)
        if source is None and self.resources is not None:
            source = self.resources()
        if source is not None:
            scene.source = source


class CharacterSystem(_Physics):
    """Move every :class:`~engine.components.Character` by its motion (see
    :mod:`engine.physics.character`)."""

    requires = (Character,)

    def process(self, ctx: Any) -> None:
        if not self.world.component_list(Character):
            return
        self._scene_source(ctx)
        move_characters(self.world, float(ctx.dt), getattr(ctx, "ground", None))


class CollisionSystem(_Physics):
    """Find which colliders touch and send the changes as events (:mod:`.events`)."""

    requires = (Collider,)

    def __init__(self, world: World, resources: Callable[[], ResourceManager] | None = None):
        super().__init__(world, resources)
        self._pairs: Pairs = {}

    def process(self, ctx: Any) -> None:
        if not self.world.component_list(Collider) and not self._pairs:
            return
        self._scene_source(ctx)
        contacts = physics_scene(self.world).step()
        self._pairs = contact_events(self._pairs, contacts, ctx.events.send)
