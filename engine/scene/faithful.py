"""Save a scene by editing the text it was loaded from: only what changed changes.

tomlkit parses TOML into a document that keeps every comment, blank line, key order and
inline table. The scene being saved is compared with the scene as it was loaded, both
in canonical form, and only values that differ are assigned in the document: a moved
camera rewrites its ``position``, nothing else. New entities are appended in the style of
the hand-written levels (short component tables inline, long ones as sub-tables);
removed ones are deleted with their tables.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from typing import Any

import tomlkit
from tomlkit.items import AoT, Array, InlineTable, Table
from tomlkit.toml_document import TOMLDocument

from engine.scene.document import ComponentValues, Scene
from engine.scene.schema import BUILTIN, Schema

MAX_LINE = 100
_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")
_TABLES = (Table, InlineTable)


def normalised(body: ComponentValues, schema: Schema = BUILTIN) -> ComponentValues:
    """Values as a built component dumps them (float32-rounded), so comparisons are exact."""
    return {key: schema[key].dump(schema[key].make(v)) for key, v in body.items()}


def edit_text(text: str, loaded: Scene, scene: Scene, plain: dict[str, Any]) -> str:
    """``text`` (what ``loaded`` was read from) edited so that it describes ``scene``.

    ``plain`` is the scene as the writer from scratch would write it (its entity and
    prefab tables hold only what differs from the prefab or the defaults): new parts
    are taken from there.
    """
    document = tomlkit.parse(text)
    _header(document, loaded, scene)
    _resources(document, loaded, scene)
    _prefabs(document, loaded, scene, plain.get("prefabs", {}))
    _entities(document, loaded, scene, plain.get("entities", []))
    return tomlkit.dumps(document)


# ---- the header, resources and prefabs ------------------------------------------------


def _table(document: TOMLDocument, key: str) -> Any:
    if key not in document:
        document[key] = tomlkit.table()
    return document[key]


def _header(document: TOMLDocument, loaded: Scene, scene: Scene) -> None:
    changes = {
        "name": (loaded.name, scene.name),
        "description": (loaded.description, scene.description),
        "passes": (loaded.passes, scene.passes),
        "systems": (loaded.systems, scene.systems),
        "fixed_timestep": (loaded.fixed_timestep, scene.fixed_timestep),
    }
    for key, (before, after) in changes.items():
        if before == after:
            continue
        table = _table(document, "scene")
        if after in (None, ""):
            table.pop(key, None)
        else:
            _assign(table, key, after)


def _resources(document: TOMLDocument, loaded: Scene, scene: Scene) -> None:
    before, after = loaded.resources.as_dict(), scene.resources.as_dict()
    for kind, names in after.items():
        if names == before[kind]:
            continue
        table = _table(document, "resources")
        if names:
            _assign(table, kind, names)
        else:
            table.pop(kind, None)


def _prefabs(
    document: TOMLDocument, loaded: Scene, scene: Scene, plain: dict[str, dict[str, Any]]
) -> None:
    schema = scene.schema
    old = {name: normalised(body, schema) for name, body in loaded.prefabs.items()}
    new = {name: normalised(body, schema) for name, body in scene.prefabs.items()}
    if old == new:
        return
    table = _table(document, "prefabs")
    for name in [n for n in old if n not in new]:
        table.pop(name, None)
    for name, body in new.items():
        if name not in old or name not in table:
            table[name] = _parse_value(_inline(plain.get(name, {})))
        elif body != old[name]:
            _patch_components(table[name], old[name], body, {}, plain.get(name, {}), schema)


# ---- entities ---------------------------------------------------------------------------


def _entities(
    document: TOMLDocument, loaded: Scene, scene: Scene, plain: list[dict[str, Any]]
) -> None:
    old = {d.name: d for d in loaded.entities}
    new = {d.name: d for d in scene.entities}
    tables = {table["name"]: table for table in plain}
    schema = scene.schema
    prefabs = {name: normalised(body, schema) for name, body in scene.prefabs.items()}
    items = document.get("entities")
    if items is None:
        items = document["entities"] = tomlkit.aot()
    at = {_name(item): i for i, item in enumerate(items)}
    for index in sorted((at[n] for n in old if n not in new and n in at), reverse=True):
        del items[index]
    at = {_name(item): i for i, item in enumerate(items)}
    for name, definition in new.items():
        before = old.get(name)
        if before is not None and name in at:
            item = items[at[name]]
            if definition.prefab != before.prefab:
                items[at[name]] = _new_entity(items, tables[name])
                continue
            was = normalised(before.components, schema)
            if was != definition.components:
                base = prefabs.get(definition.prefab, {}) if definition.prefab else {}
                _patch_components(item, was, definition.components, base, tables[name], schema)
        else:
            items.append(_new_entity(items, tables[name]))


def _name(item: Any) -> Any:
    return item.get("name") if isinstance(item, _TABLES) or isinstance(item, dict) else None


def _patch_components(
    item: Any,
    old: ComponentValues,
    new: ComponentValues,
    base: ComponentValues,
    plain: dict[str, Any],
    schema: Schema = BUILTIN,
) -> None:
    """Make the components ``item`` describes go from ``old`` to ``new``, field by field.

    ``base`` is the prefab's components (what the entity's tables override); ``plain``
    the entity's tables as the writer from scratch has them, used for new components.
    """
    for key in _union(new, old):
        before, after = old.get(key), new.get(key)
        if before == after:
            continue
        if after is None:  # removed: a prefab's is switched off, the entity's own deleted
            if key in base:
                item[key] = False
            else:
                item.pop(key, None)
            continue
        current = item.get(key)
        if before is not None and isinstance(current, _TABLES):
            changes = {
                f.key: after[f.key] for f in schema[key].fields if before.get(f.key) != after[f.key]
            }
            _assign(item, key, {**_unwrap(current), **changes})
            continue
        table = plain.get(key)
        if table is None:  # the same as the prefab's: nothing to override
            item.pop(key, None)
        else:
            item[key] = _parse_value(_inline(table)) if table is not False else False


def _union(first: Iterable[str], second: Iterable[str]) -> list[str]:
    return list(dict.fromkeys([*first, *second]))


def _assign(parent: Any, key: str, value: Any) -> None:
    """``parent[key] = value``, touching as little text as possible.

    A table is edited key by key (its comments and order stay); an inline table that
    gains or loses a key is written again as one line, each unchanged value as it was.
    """
    existing = parent[key] if key in parent else None
    if not (isinstance(value, dict) and isinstance(existing, _TABLES)):
        parent[key] = _parse_value(_toml(value))
        return
    changed = {k: v for k, v in value.items() if k not in existing or _unwrap(existing[k]) != v}
    removed = [k for k in existing if k not in value]
    if isinstance(existing, InlineTable) and (removed or any(k not in existing for k in changed)):
        parts = [
            f"{_key(k)} = {_toml(value[k]) if k in changed else existing[k].as_string().strip()}"
            for k in existing
            if k not in removed
        ]
        parts += [f"{_key(k)} = {_toml(v)}" for k, v in changed.items() if k not in existing]
        parent[key] = _parse_value("{ " + ", ".join(parts) + " }" if parts else "{}")
        return
    for inner in removed:
        del existing[inner]
    for inner, item in changed.items():
        _assign(existing, inner, item)


def _unwrap(item: Any) -> Any:
    return item.unwrap() if hasattr(item, "unwrap") else item


# ---- new text in the levels' style ------------------------------------------------------


def _new_entity(items: Any, table: dict[str, Any]) -> Any:
    """An entity table as a person writes one: inline components, long ones as tables."""
    if isinstance(items, Array):  # entities = [ { ... }, ... ]
        return _parse_value(_inline(table))
    simple: list[str] = []
    nested: list[str] = []
    for key, value in table.items():
        line = f"{_key(key)} = {_toml(value)}"
        if isinstance(value, dict) and len(line) > MAX_LINE:
            body = "\n".join(f"{_key(k)} = {_toml(v)}" for k, v in value.items())
            nested.append(f"\n[entities.{_key(key)}]\n{body}")
        else:
            simple.append(line)
    text = "[[entities]]\n" + "\n".join(simple) + "\n" + "\n".join(nested) + "\n"
    entity = tomlkit.parse(text)["entities"][0]
    if isinstance(items, AoT) and len(items):
        entity.trivia.indent = "\n"  # a blank line before [[entities]], like its neighbours
    return entity


def _parse_value(text: str) -> Any:
    return tomlkit.parse(f"x = {text}\n")["x"]


def _inline(table: dict[str, Any]) -> str:
    return _toml(table)


def _key(key: str) -> str:
    return key if _BARE_KEY.match(key) else tomlkit.item(key).as_string()


def _toml(value: Any) -> str:
    """One value as TOML text: ``{ a = 1.0 }`` with spaces, as in the levels."""
    if isinstance(value, dict):
        if not value:
            return "{}"
        return "{ " + ", ".join(f"{_key(k)} = {_toml(v)}" for k, v in value.items()) + " }"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return tomlkit.item(value).as_string()
