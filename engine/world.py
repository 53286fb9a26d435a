"""A scene's esper world, named, so that several scenes (and tests) never share state."""

from __future__ import annotations

import uuid
from collections.abc import Iterator
from typing import Any, TypeVar

import esper

from engine.components import Transform
from engine.transform_store import TransformStore

T = TypeVar("T")


class World:
    """Owns one esper world; every call switches to it first, so callers never have to.

    It also owns the world's :class:`TransformStore`: a transform added through the world
    is adopted at once (its vectors become views into the store), and the renderer adopts
    any others, and lets go of removed ones, when it next draws.
    """

    def __init__(self, name: str | None = None) -> None:
        if name == "default":
            raise ValueError("esper's 'default' world cannot be owned (or deleted) by a World")
        self.name = name or f"tarn-world-{uuid.uuid4().hex[:12]}"
        self.transforms = TransformStore()
        self.said: set[str] = set()  # warnings about this world given already: each once
        self._names: tuple[list[Any], dict[str, int]] | None = None  # entity_named's index
        self._processors: list[esper.Processor] = []  # in running order
        esper.switch_world(self.name)

    def activate(self) -> None:
        if esper.current_world != self.name:
            esper.switch_world(self.name)

    def create_entity(self, *components: Any) -> int:
        self.activate()
        entity = esper.create_entity(*components)
        for component in components:
            if type(component) is Transform:
                self.transforms.adopt(component)
        return entity

    def delete_entity(self, entity: int) -> None:
        self.activate()
        transform = esper.try_component(entity, Transform)
        esper.delete_entity(entity, immediate=True)
        if transform is not None:
            self.transforms.release(transform)

    def entity_exists(self, entity: int) -> bool:
        self.activate()
        return bool(esper.entity_exists(entity))

    def entity_named(self, name: str) -> int | None:
        """The entity whose :class:`~engine.components.Name` is ``name`` (the first one).

        A dict look-up: the index is rebuilt only when esper's list of names is a new
        one (an entity or a Name was added or removed), or a name was edited in place."""
        from engine.components import Name

        names = self.component_list(Name)
        index = self._names
        if index is None or index[0] is not names:
            built: dict[str, int] = {}
            for entity, each in names:
                built.setdefault(each.value, entity)
            index = self._names = (names, built)
        indexed = index[1].get(name)
        if indexed is not None:
            current = self.try_component(indexed, Name)
            if current is not None and current.value == name:
                return indexed
        for entity, each in names:  # not indexed, or renamed in place since: scan once
            if each.value == name:
                self._names = None
                return entity
        return None

    def add_component(self, entity: int, component: Any) -> None:
        self.activate()
        old = esper.try_component(entity, type(component))
        esper.add_component(entity, component)
        if type(component) is Transform:
            if old is not None and old is not component:
                self.transforms.release(old)
            self.transforms.adopt(component)

    def remove_component(self, entity: int, component_type: type) -> None:
        self.activate()
        removed: object = esper.remove_component(entity, component_type)
        if type(removed) is Transform:
            self.transforms.release(removed)

    def component(self, entity: int, component_type: type[T]) -> T:
        self.activate()
        return esper.component_for_entity(entity, component_type)

    def try_component(self, entity: int, component_type: type[T]) -> T | None:
        self.activate()
        return esper.try_component(entity, component_type)

    def components_for_entity(self, entity: int) -> tuple[Any, ...]:
        self.activate()
        return esper.components_for_entity(entity)

    def query(self, *component_types: type) -> list[tuple[int, Any]]:
        """Entities with all the given components, as esper's ``get_components`` gives them."""
        self.activate()
        return esper.get_components(*component_types)

    def query_component(self, component_type: type[T]) -> Iterator[tuple[int, T]]:
        """Every entity with a ``component_type``, as esper's ``get_component`` gives them."""
        self.activate()
        return iter(esper.get_component(component_type))

    def component_list(self, component_type: type[T]) -> list[tuple[int, T]]:
        """esper's cached list for ``component_type``: the same object until any entity or
        component is added or removed, so ``is`` tells a caller nothing changed."""
        self.activate()
        return esper.get_component(component_type)

    def entities(self) -> list[int]:
        self.activate()
        return list(esper.get_entities())

    def add_processor(self, processor: esper.Processor, priority: int = 0) -> None:
        """Add a system at ``priority`` (higher runs first); :meth:`processors` lists
        them in running order, as esper keeps them but through no private name."""
        self.activate()
        esper.add_processor(processor, priority)
        self._processors = sorted(
            [p for p in self._processors if type(p) is not type(processor)] + [processor],
            key=lambda p: -int(getattr(p, "priority", 0)),
        )

    def remove_processor(self, processor_type: type) -> None:
        self.activate()
        esper.remove_processor(processor_type)
        self._processors = [p for p in self._processors if type(p) is not processor_type]

    def processors(self) -> list[esper.Processor]:
        """The systems added through this world, in running order (highest priority first)."""
        return list(self._processors)

    def process(self, *args: Any) -> None:
        self.activate()
        esper.process(*args)

    def clear(self) -> None:
        self.activate()
        esper.clear_database()
        self.transforms.follow([])  # every transform gets its own arrays back

    def delete(self) -> None:
        """Drop the world and everything in it; switch to the default world first."""
        self._processors = []
        if self.name in esper.list_worlds():
            esper.switch_world("default")
            esper.delete_world(self.name)
