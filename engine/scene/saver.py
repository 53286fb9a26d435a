"""Write a world back to a TOML scene file: what the loader reads, nothing it cannot.

Values go through the same schema the loader checks with, and the text is loaded back
before anything is written: a value the loader would refuse (NaN, an fov of 500 set from
Python) is an error naming the entity and field, and the file stays as it was. A scene
loaded from a file is saved by editing that file's text (:mod:`engine.scene.faithful`),
so its comments, key order and inline tables survive; one made in code is written anew.
Entities made from a prefab keep their ``prefab`` and write only the fields that differ
from it; other entities leave out fields at their default. The write is atomic and
durable: a temporary file in the same folder, fsynced, renamed over the target, the
folder fsynced; and only a regular file is ever replaced.
"""

from __future__ import annotations

import logging
import os
import re
import stat
import tomllib
from pathlib import Path
from typing import Any

import tomli_w

from engine.atomic_write import write_atomically
from engine.components import ModelPart, ModelRoot, Name, Prefab
from engine.errors import SceneError, WriteError
from engine.fields import Program
from engine.scene.document import SCENE_VERSION, ComponentValues, EntityDef, Resources, Scene
from engine.scene.errors import Problem, SceneLoadError, SceneSaveError
from engine.scene.faithful import edit_text, normalised
from engine.scene.loader import SceneLoader
from engine.scene.schema import BUILTIN, REQUIRED, Schema
from engine.world import World

log = logging.getLogger(__name__)

# One element of a multi-line array tomli_w wrote: a number, boolean, plain string or an
# array already folded onto one line.
_ITEM = r'[ ]*(?:"[^"\\\n]*"|\[[^\[\]\n]*\]|[^\[\]\n"{}=]+),\n'
_MULTILINE_ARRAY = re.compile(r"\[\n((?:" + _ITEM + r")+)[ ]*\]")
MAX_LINE = 100


def entity_defs(world: World, schema: Schema = BUILTIN) -> list[EntityDef]:
    """Every named entity of ``world`` as scene definitions, in creation order.

    Components ``schema`` does not describe (a game's runtime state) are skipped with a
    warning; an entity without a Name, or two with the same one, is an error.
    """
    defs: list[EntityDef] = []
    names: set[str] = set()
    skipped: set[str] = set()
    for entity in sorted(world.entities()):
        if _engine_part(world, entity):
            continue  # a model's node: made from the file again when the scene loads
        name: str | None = None
        prefab: str | None = None
        components: ComponentValues = {}
        for component in world.components_for_entity(entity):
            kind = type(component)
            if kind is Name:
                name = component.value
            elif kind is Prefab:
                prefab = component.name
            elif (spec := schema.spec_for(component)) is not None:
                components[spec.key] = spec.dump(component)
            else:
                skipped.add(kind.__name__)
        if not components and prefab is None and (kinds := _kinds(world, entity)) - {Name}:
            # Only run-time state (the app's overlay, reload errors): not part of the scene.
            skipped.update(k.__name__ for k in kinds - {Name})
            continue
        if name is None:
            raise SceneError(
                f"entity {entity} has no Name component; every saved entity needs a unique Name"
            )
        if name in names:
            raise SceneError(f"two entities are named {name!r}; scene names must be unique")
        names.add(name)
        ordered = dict(sorted(components.items(), key=lambda kv: schema.order(kv[0])))
        defs.append(EntityDef(name, ordered, prefab))
    if skipped:
        log.warning("not saved (not part of the scene format): %s", ", ".join(sorted(skipped)))
    return defs


def _engine_part(world: World, entity: int) -> bool:
    return any(type(c) in (ModelPart, ModelRoot) for c in world.components_for_entity(entity))


def _kinds(world: World, entity: int) -> set[type]:
    return {type(c) for c in world.components_for_entity(entity)}


def world_snapshot(world: World, schema: Schema = BUILTIN) -> dict[str, dict[str, Any]]:
    """Name -> prefab and canonical component values: two worlds are the same scene if equal."""
    return {d.name: {"prefab": d.prefab, **d.components} for d in entity_defs(world, schema)}


def collect_resources(entities: list[EntityDef], schema: Schema = BUILTIN) -> Resources:
    """Every texture, cube map, heightmap and program the entities name, in first-use order."""
    kinds = ("textures", "cubemaps", "heightmaps", "models")
    found: dict[str, dict[str, None]] = {k: {} for k in kinds}
    shaders: dict[str, None] = {}
    words = {"texture": "textures", "cubemap": "cubemaps", "heightmap": "heightmaps"}
    words["model"] = "models"
    for definition in entities:
        for key, values in definition.components.items():
            spec = schema[key]
            for field in spec.fields:
                for kind, path, _ in field.type.assets(values[field.key]):
                    if kind in words:  # sounds and fonts are never preloaded
                        found[words[kind]][path] = None
                if isinstance(field.type, Program) and values[field.key]:
                    shaders[values[field.key]] = None
    return Resources(
        textures=list(found["textures"]),
        cubemaps=list(found["cubemaps"]),
        heightmaps=list(found["heightmaps"]),
        shaders=list(shaders),
        models=list(found["models"]),
    )


def scene_from_world(
    world: World,
    like: Scene | None = None,
    name: str | None = None,
    schema: Schema | None = None,
) -> Scene:
    """A scene holding ``world``'s entities, with ``like``'s name, passes, prefabs, resources.

    ``schema`` says which components are scene data (default: ``like``'s, else the
    built-ins): a world holding a plugin's components passes the schema that knows them.
    """
    schema = schema or (like.schema if like is not None else BUILTIN)
    entities = entity_defs(world, schema)
    if like is None:
        return Scene(
            name=name or "untitled",
            entities=entities,
            resources=collect_resources(entities, schema),
            schema=schema,
        )
    return Scene(
        name=name or like.name,
        entities=entities,
        prefabs=like.prefabs,
        passes=None if like.passes is None else list(like.passes),
        systems=None if like.systems is None else list(like.systems),
        fixed_timestep=like.fixed_timestep,
        input=dict(like.input),
        resources=like.resources,
        description=like.description,
        path=like.path,
        asset_roots=list(like.asset_roots),
        source=like.source,
        schema=schema,
    )


def scene_document(scene: Scene) -> dict[str, Any]:
    """The scene as plain TOML-ready data."""
    header: dict[str, Any] = {"name": scene.name, "version": SCENE_VERSION}
    if scene.description:
        header["description"] = scene.description
    if scene.passes is not None:
        header["passes"] = list(scene.passes)
    if scene.systems is not None:
        header["systems"] = list(scene.systems)
    if scene.fixed_timestep is not None:
        header["fixed_timestep"] = scene.fixed_timestep
    doc: dict[str, Any] = {"scene": header}
    if scene.input:
        doc["input"] = dict(scene.input)
    resources = {k: v for k, v in scene.resources.as_dict().items() if v}
    if resources:
        doc["resources"] = resources
    prefabs = {name: normalised(body, scene.schema) for name, body in scene.prefabs.items()}
    if prefabs:
        doc["prefabs"] = {
            name: {
                key: _without_defaults(scene.schema, key, values) for key, values in body.items()
            }
            for name, body in prefabs.items()
        }
    entities = [_entity_table(d, prefabs, scene.schema) for d in scene.entities]
    if entities:
        doc["entities"] = entities
    return doc


def dumps_scene(scene: Scene) -> str:
    """TOML text for ``scene``: its source file's text edited where the scene changed, or
    (a scene made in code) a new document with short arrays folded onto one line."""
    document = scene_document(scene)
    fresh = _fresh_text(document)
    if scene.source is None:
        return fresh
    text = edit_text(scene.source.text, scene.source.loaded, scene, document)
    edited = _load_quietly(text, scene)
    if edited is not None and _same(edited, scene):
        return text
    if edited is None and _load_quietly(fresh, scene) is None:
        return text  # a value no writer can save: the save's check names it
    # A bug in the editing must never cost data: write the whole file anew instead.
    log.warning("editing %s in place went wrong; writing it anew", scene.path or scene.name)
    return fresh


def _fresh_text(document: dict[str, Any]) -> str:
    raw = tomli_w.dumps(document)
    text = _fold_arrays(raw)
    if tomllib.loads(text) != document:  # folding (or writing) must never change the data
        log.warning("array folding changed the document; writing it unfolded")
        return raw
    return text


def _load_quietly(text: str, scene: Scene) -> Scene | None:
    try:
        loader = SceneLoader(check_assets=False, passes=scene.passes or (), schema=scene.schema)
        return loader.loads(text)
    except SceneError:
        return None


def _same(again: Scene, scene: Scene) -> bool:
    """True if a scene loaded back holds exactly ``scene``'s data."""
    schema = scene.schema
    return (
        again.name == scene.name
        and again.description == scene.description
        and again.passes == scene.passes
        and again.resources == scene.resources
        and {n: normalised(b, schema) for n, b in again.prefabs.items()}
        == {n: normalised(b, schema) for n, b in scene.prefabs.items()}
        and [(d.name, d.prefab, normalised(d.components, schema)) for d in again.entities]
        == [(d.name, d.prefab, normalised(d.components, schema)) for d in scene.entities]
    )


def check_saveable(scene: Scene, text: str, path: Path) -> None:
    """Load ``text`` with the loader's schema; refuse to save what would not load.

    Assets are not looked up (a scene may be saved before its textures exist) and pass
    names are taken as given; every value, name and reference is checked.
    """
    try:
        loader = SceneLoader(check_assets=False, passes=scene.passes or (), schema=scene.schema)
        loader.loads(text, source=str(path))
    except SceneLoadError as exc:
        # Lines of a text never written would only mislead: name entity and field instead.
        problems = [
            Problem(p.where, p.field, p.expected, p.found, p.suggestion, detail=p.detail)
            for p in exc.problems
        ]
        raise SceneSaveError(path, problems, total=exc.total) from None


def save_scene(scene: Scene, path: str | Path) -> Path:
    """Check ``scene``, then write it to ``path`` atomically and durably.

    A watcher never sees half a file, a crash never leaves an empty one, and anything
    but a regular file at ``path`` (a folder, a symbolic link, a FIFO, a device) is
    refused with the target untouched.
    """
    path = Path(path)
    text = dumps_scene(scene)
    check_saveable(scene, text, path)
    _check_target(path)
    try:
        write_atomically(path, lambda stream: stream.write(text.encode("utf-8")))
    except WriteError as exc:
        raise SceneError(f"{path}: cannot save the scene: {exc.reason}") from None
    return path


def _check_target(path: Path) -> None:
    """Only a regular file (or nothing) may be replaced by a save."""
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return
    except OSError as exc:
        raise SceneError(f"{path}: cannot save the scene: {exc.strerror or exc}") from None
    if stat.S_ISREG(mode):
        return
    kinds = {
        stat.S_ISLNK: "a symbolic link (save to the file it points to instead)",
        stat.S_ISDIR: "a folder",
        stat.S_ISFIFO: "a FIFO (named pipe)",
        stat.S_ISCHR: "a character device",
        stat.S_ISBLK: "a block device",
        stat.S_ISSOCK: "a socket",
    }
    kind = next((words for test, words in kinds.items() if test(mode)), "not a regular file")
    raise SceneError(f"{path}: not saved: it is {kind}, and only a regular file is replaced")


def _without_defaults(schema: Schema, key: str, values: dict[str, Any]) -> dict[str, Any]:
    spec = schema[key]
    return {
        f.key: values[f.key]
        for f in spec.fields
        if f.default is REQUIRED or values[f.key] != f.default
    }


def _entity_table(
    definition: EntityDef, prefabs: dict[str, ComponentValues], schema: Schema
) -> dict[str, Any]:
    table: dict[str, Any] = {"name": definition.name}
    base: ComponentValues = {}
    if definition.prefab is not None:
        if definition.prefab not in prefabs:
            raise SceneError(
                f"entity {definition.name!r} was made from prefab {definition.prefab!r}, "
                "which the scene does not define"
            )
        table["prefab"] = definition.prefab
        base = prefabs[definition.prefab]
    for key, values in definition.components.items():
        if key in base:
            changed = {k: v for k, v in values.items() if v != base[key][k]}
            if changed:
                table[key] = _short_form(schema, key, changed)
        else:
            table[key] = _short_form(schema, key, _without_defaults(schema, key, values))
    for key in base:
        if key not in definition.components:
            table[key] = False
    return table


def _short_form(schema: Schema, key: str, values: dict[str, Any]) -> Any:
    """``{ name = "boat" }`` as ``"boat"`` for a component with a shorthand field."""
    field = schema[key].shorthand
    if field is not None and list(values) == [field]:
        return values[field]
    return values


def _fold_arrays(text: str) -> str:
    """Join tomli_w's one-element-a-line arrays when the result fits on a line."""

    def fold(match: re.Match[str]) -> str:
        items = [item.strip().rstrip(",") for item in match.group(1).splitlines()]
        joined = "[" + ", ".join(items) + "]"
        column = match.start() - current.rfind("\n", 0, match.start()) - 1
        return joined if column + len(joined) <= MAX_LINE else match.group(0)

    while True:
        current = text
        folded = _MULTILINE_ARRAY.sub(fold, text)
        if folded == text:
            return folded
        text = folded
