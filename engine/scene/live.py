"""Bring a running world in line with a (re)loaded scene, in place, matching entities by name.

Used by scene hot reload. It is a three-way merge of the file as last loaded (``previous``),
the file as saved now (``scene``) and the running world: for every field of every entity,
a value the save changed is applied, and a value it left alone stays whatever the game
made of it (a player a system moved, a water's texture matrix the flow system turns). A
value is the entity's complete one, its prefab merged with its overrides, so a prefab
change reaches every entity whose own value it changes. Tables (textures, uniforms,
settings) merge key by key. Entities keep their ids and their component objects (systems
and controllers that hold one keep seeing the live one), and components the scene format
does not describe (a game's runtime state) are left alone.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from engine.components import Camera, Name, Prefab
from engine.scene.document import EntityDef, Scene
from engine.scene.schema import ComponentSpec, Schema
from engine.world import World

log = logging.getLogger(__name__)

# The player steers the active camera: a file's pose for it is where the view starts, so
# even a save that changes it leaves the view where the player took it.
STEERED = ("position", "yaw", "pitch")
SHOWN_FIELDS = 3  # changed fields the summary names before it counts the rest


@dataclass
class SceneChanges:
    """What :func:`apply_scene` did, by entity name; ``fields`` as ``entity.table.field``."""

    added: list[str] = field(default_factory=list)
    removed: list[str] = field(default_factory=list)
    updated: list[str] = field(default_factory=list)
    fields: list[str] = field(default_factory=list)

    def __bool__(self) -> bool:
        return bool(self.added or self.removed or self.updated)

    def summary(self) -> str:
        text = f"{len(self.added)} added, {len(self.removed)} removed, {len(self.updated)} updated"
        if self.fields:
            shown = ", ".join(self.fields[:SHOWN_FIELDS])
            more = len(self.fields) - SHOWN_FIELDS
            text += f" ({shown}" + (f" and {more} more" if more > 0 else "") + ")"
        return text


@dataclass
class _Edit:
    """One entity's changes, worked out before any is made (so a failure changes nothing)."""

    assign: list[tuple[Any, str, Any]] = field(default_factory=list)
    add: list[Any] = field(default_factory=list)
    remove: list[type] = field(default_factory=list)
    fields: list[str] = field(default_factory=list)

    def __bool__(self) -> bool:
        return bool(self.assign or self.add or self.remove)


def _active_camera_entity(world: World) -> int | None:
    for entity, camera in world.query_component(Camera):
        if camera.active:
            return entity
    return None


def _from_a_scene(world: World, entity: int, schema: Schema) -> bool:
    """True for an entity a scene could have made: only described components and a Name.

    The app's own named entities (overlay state, error banners) carry components no scene
    describes, so a reload never removes them.
    """
    return all(
        schema.spec_for(c) is not None or type(c) in (Name, Prefab)
        for c in world.components_for_entity(entity)
    )


def apply_scene(world: World, scene: Scene, previous: Scene | None = None) -> SceneChanges:
    """Add, remove and update ``world``'s named entities so they follow ``scene``.

    ``previous`` is the scene the world was made from (as last loaded): what the save
    changed is what differs from it, and only that is applied. An entity the new scene
    lacks is removed if ``previous`` had it; one the game deleted stays deleted unless
    the save changed it. Without ``previous`` every value the world does not share with
    the file counts as changed (the file wins), and an entity the new scene lacks is
    removed if a scene could have made it. Either way the active camera's position, yaw
    and pitch stay the player's; its field of view and clip planes follow the file.
    """
    changes = SceneChanges()
    existing: dict[str, int] = {}
    for entity, named in world.query_component(Name):
        existing.setdefault(named.value, entity)
    schema = scene.schema
    before = {d.name: d for d in previous.entities} if previous is not None else None
    camera_entity = _active_camera_entity(world)

    # Work everything out first: if anything here raises, the world is still untouched.
    gone = _removed(world, scene, existing, before)
    made: list[tuple[str, list[Any]]] = []
    edits: list[tuple[str, int, _Edit]] = []
    for definition in scene.entities:
        name = definition.name
        old = before.get(name) if before is not None else None
        found = existing.get(name)
        if found is None:
            if old is None or old != definition:  # new, or changed since the game deleted it
                made.append((name, definition.build(schema)))
        elif old != definition:
            edit = _edit(world, found, definition, old, schema, found == camera_entity)
            if edit:
                edits.append((name, found, edit))

    for name, entity in gone:
        world.delete_entity(entity)
        changes.removed.append(name)
    for name, components in made:
        world.create_entity(*components)
        changes.added.append(name)
    for name, entity, edit in edits:
        _make(world, entity, edit)
        changes.updated.append(name)
        changes.fields += edit.fields
    if changes:  # debug: whoever applies a scene says so (the reloader logs its reloads)
        log.debug("scene %s: %s", scene.name, changes.summary())
    return changes


def _removed(
    world: World, scene: Scene, existing: dict[str, int], before: dict[str, EntityDef] | None
) -> list[tuple[str, int]]:
    """The named entities the new scene no longer has that a file made (so it may remove)."""
    wanted = set(scene.names())
    gone = []
    for name, entity in existing.items():
        if name in wanted:
            continue
        owned = name in before if before is not None else _from_a_scene(world, entity, scene.schema)
        if owned:
            gone.append((name, entity))
    return gone


def _edit(
    world: World,
    entity: int,
    new: EntityDef,
    old: EntityDef | None,
    schema: Schema,
    steered: bool,
) -> _Edit:
    """What ``entity`` needs for the save's changes (``old`` -> ``new``) to reach it.

    A table the save added is added, one it removed is removed; a table the game added or
    removed at run time stays that way unless the save changed it.
    """
    edit = _Edit()
    running = {type(c): c for c in world.components_for_entity(entity)}
    _edit_prefab(edit, running.get(Prefab), new, old)
    for key, values in new.components.items():
        spec = schema[key]
        was = old.components.get(key) if old is not None else None
        if was is not None and was == values:
            continue  # the save did not touch this table: whatever it is now stays
        component = running.get(spec.cls)
        if component is None:
            edit.add.append(spec.make(values))
            edit.fields.append(f"{new.name}.{key}")
            continue
        kept = STEERED if steered and spec.cls is Camera else ()
        _merge_fields(edit, f"{new.name}.{key}", spec, component, values, was, kept)
    for kind in running:
        described = schema.by_type.get(kind)
        if described is None or described.key in new.components:
            continue
        if old is None or described.key in old.components:
            edit.remove.append(kind)
            edit.fields.append(f"{new.name}.{described.key}")
    return edit


def _edit_prefab(
    edit: _Edit, running: Prefab | None, new: EntityDef, old: EntityDef | None
) -> None:
    """Follow a save that changed which prefab the entity names (saving reads it)."""
    was = old.prefab if old is not None else (running.name if running is not None else None)
    if new.prefab == was:
        return
    if new.prefab is None:
        if running is not None:
            edit.remove.append(Prefab)
    elif running is None:
        edit.add.append(Prefab(new.prefab))
    else:
        edit.assign.append((running, "name", new.prefab))
    edit.fields.append(f"{new.name}.prefab")


def _merge_fields(
    edit: _Edit,
    where: str,
    spec: ComponentSpec,
    component: Any,
    values: dict[str, Any],
    was: dict[str, Any] | None,
    kept: tuple[str, ...],
) -> None:
    """Assign each field of ``component`` the save changed; leave the others as they run.

    All three sides are compared as the component would dump them (float32 vectors
    included), so a value that merely round-trips through the component is no change.
    """
    now = spec.dump(component)
    new = spec.dump(spec.make(values))
    base = spec.dump(spec.make(was)) if was is not None else None
    for item in spec.fields:
        if item.attr in kept:
            continue
        running = now[item.key]
        merged = new[item.key] if base is None else merge3(base[item.key], new[item.key], running)
        if not same(merged, running):
            edit.assign.append((component, item.attr, item.make(merged)))
            edit.fields.append(f"{where}.{item.key}")


_MISSING: Any = object()


def merge3(base: Any, new: Any, running: Any) -> Any:
    """The save's value where it changed ``base``, else the running one; tables key by key.

    In a table, a key the save added or changed is the save's, a key it removed goes, and
    a key the game added (or changed, where the save did not) stays.
    """
    if same(base, new):
        return running
    if not (isinstance(base, dict) and isinstance(new, dict) and isinstance(running, dict)):
        return new
    merged: dict[Any, Any] = {}
    for key, value in new.items():
        old = base.get(key, _MISSING)
        now = running.get(key, _MISSING)
        if old is _MISSING or now is _MISSING:
            if old is _MISSING or not same(old, value):
                merged[key] = value  # added by the save, or changed after the game dropped it
            continue
        merged[key] = merge3(old, value, now)
    for key, now in running.items():
        if key not in new and key not in base:
            merged[key] = now  # the game's own key
    return merged


def same(a: Any, b: Any) -> bool:
    """Equal by value: tables and lists item by item, arrays element by element."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.shape(a) == np.shape(b) and bool(np.array_equal(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    return bool(a == b)


def _make(world: World, entity: int, edit: _Edit) -> None:
    for component, attribute, value in edit.assign:
        setattr(component, attribute, value)  # the same object: whoever holds it sees this
    for kind in edit.remove:
        world.remove_component(entity, kind)
    for component in edit.add:
        world.add_component(entity, component)
