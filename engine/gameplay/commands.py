"""Changes a system asks for, applied together after its stage: spawn, despawn, add, remove.

Deferred, so a system can spawn or delete while it iterates a query, and every system of
a stage sees the same world. A prefab spawned from code goes through the scene loader's
own checks (:meth:`engine.scene.loader.SceneLoader.entity`), so it is the same entity the
scene file would make, and a wrong override is the same clear error.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from engine.components import Name
from engine.errors import TarnError
from engine.world import World

log = logging.getLogger(__name__)

# (prefab or None, name, component tables as in a scene file) -> fresh component objects
BuildEntity = Callable[[str | None, str, Mapping[str, Any]], list[Any]]


@dataclass
class Spawned:
    """A spawn asked for; ``entity`` is its id once the commands are applied."""

    name: str
    entity: int | None = None


@dataclass
class Commands:
    """The queue of world changes; :meth:`apply` makes them, in the order asked.

    ``build`` makes component objects from a prefab name and scene-file tables (the
    app supplies the loaded scene's); ``on_despawn(entities, delete)`` is handed the
    entities a stage despawned and the call that deletes them, so it can note what they
    used, delete them, and release what nothing uses any more.
    """

    world: World
    build: BuildEntity | None = None
    on_despawn: Callable[[list[int], Callable[[], None]], None] | None = None
    _queue: list[Callable[[], None]] = field(default_factory=list)
    _count: int = 0
    _despawned: list[int] = field(default_factory=list)

    def spawn(
        self, prefab: str | None = None, *components: Any, name: str | None = None, **tables: Any
    ) -> Spawned:
        """Spawn an entity: from a scene prefab with scene-file overrides, or from objects.

        ``spawn("crate", name="crate-3", transform={"position": [1, 2, 3]})`` makes what
        the same ``[[entities]]`` table in the scene file makes; ``spawn(None,
        Transform(...), Mesh(...))`` takes component objects as they are. A name left out
        is the prefab's (or ``entity``) with a number.
        """
        self._count += 1
        handle = Spawned(name or f"{prefab or 'entity'}-{self._count}")
        if prefab is not None or tables:
            if self.build is None:
                raise TarnError("spawn from a prefab needs a loaded scene (none is running)")
            built = self.build(prefab, handle.name, tables)  # checked now: errors name the call
        else:
            built = [Name(handle.name)]
        objects = [*built, *components]

        def apply() -> None:
            handle.entity = self.world.create_entity(*objects)

        self._queue.append(apply)
        return handle

    def despawn(self, entity: int) -> None:
        """Delete ``entity`` (and whatever it owns, as deleting it in the world does)."""
        self._queue.append(lambda: self._despawn(entity))

    def add(self, entity: int, component: Any) -> None:
        self._queue.append(lambda: self.world.add_component(entity, component))

    def remove(self, entity: int, component_type: type) -> None:
        def apply() -> None:
            if self.world.try_component(entity, component_type) is not None:
                self.world.remove_component(entity, component_type)

        self._queue.append(apply)

    def _despawn(self, entity: int) -> None:
        if self.world.entity_exists(entity) and entity not in self._despawned:
            self._despawned.append(entity)

    def apply(self) -> int:
        """Make every queued change; returns how many were made."""
        done = 0
        while self._queue:
            queue, self._queue = self._queue, []
            for change in queue:
                change()
                done += 1
        if self._despawned:
            gone, self._despawned = self._despawned, []

            def delete() -> None:
                for entity in gone:
                    if self.world.entity_exists(entity):
                        self.world.delete_entity(entity)

            if self.on_despawn is not None:
                self.on_despawn(gone, delete)
            else:
                delete()
        return done

    def __len__(self) -> int:
        return len(self._queue)
