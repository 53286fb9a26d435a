"""Read a TOML scene file into a checked :class:`~engine.scene.document.Scene`.

Scene files are shared between people, so reading one never runs code it carries: TOML is
parsed by the standard library, every value is checked against :mod:`engine.scene.schema`,
asset paths must stay inside the scene's folder and the asset roots, and pass names are
only matched against the registered ``tarn.render_passes`` entry points (no pass is
imported here; installed plugins' component dataclasses are, to know their fields).
Every problem in a file is collected and raised together as one
:class:`~engine.scene.errors.SceneLoadError` naming the file, line, entity and field.
"""

from __future__ import annotations

import logging
import os
import re
import tomllib
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

from engine.errors import InputError, ResourceError, TarnError
from engine.fields import (
    ASSET_WORDS,
    IDENTIFIER,
    PROBE_PREFIX,
    Invalid,
    Program,
    check_asset_path,
    describe,
    suggest,
)
from engine.input_map import parse_bindings
from engine.resources.cube_faces import find_cube_faces
from engine.resources.finder import AssetFinder
from engine.resources.fonts import font_problem
from engine.resources.input_policy import (
    default_limits,
    file_type,
    limit_hint,
    over_limit,
    read_checked,
)
from engine.resources.models import load_model
from engine.scene.document import (
    SCENE_VERSION,
    ComponentValues,
    EntityDef,
    Resources,
    Scene,
    asset_roots_for,
)
from engine.scene.errors import MAX_KEPT, Problem, SceneLoadError, SceneSyntaxError
from engine.scene.schema import ENTITY_KEYS, ComponentSpec, Schema
from engine.scene.text import MAX_DEPTH, LineIndex, document_depth, long_string, too_deep

log = logging.getLogger(__name__)

PASS_GROUP = "tarn.render_passes"  # engine.render.pipeline.ENTRY_POINT_GROUP
TOP_KEYS = ("scene", "resources", "prefabs", "entities", "input")
SCENE_KEYS = ("name", "description", "version", "passes", "systems", "fixed_timestep")
MIN_FIXED_STEP, MAX_FIXED_STEP = 1.0 / 1000.0, 1.0  # seconds a fixed_update step may cover
RESOURCE_KINDS = {
    "textures": "texture",
    "cubemaps": "cubemap",
    "heightmaps": "heightmap",
    "shaders": "shader",
    "models": "model",
}
_SYNTAX_WHERE = re.compile(r"\(at line (\d+), column (\d+)\)$")


def _probe_suggestion(name: str, probes: list[str]) -> str | None:
    close = suggest(name, probes)
    return PROBE_PREFIX + close if close else None


def registered_pass_names() -> list[str]:
    """Names in the render-pass entry-point group, read from metadata without importing."""
    return sorted({ep.name for ep in entry_points(group=PASS_GROUP)})


@dataclass
class SceneLoader:
    """Loads scene files against fixed asset roots, shader roots and known pass names.

    ``passes`` None means the installed entry points; ``check_assets`` False skips the
    disk checks (for tools that only rewrite documents). ``schema`` is the component
    vocabulary (None: the built-ins and every installed plugin's, found on first use);
    ``unusable_passes`` maps a broken plugin's pass name to why it cannot be used.
    """

    asset_roots: Sequence[Path] = ()
    shader_roots: Sequence[Path] = ()
    passes: Collection[str] | None = None
    check_assets: bool = True
    schema: Schema | None = None
    unusable_passes: Mapping[str, str] = field(default_factory=dict)

    def vocabulary(self) -> Schema:
        """The component schema, discovering the installed plugins' once per loader."""
        if self.schema is None:
            from engine.scene.plugins import discover_schema

            self.schema = discover_schema()
        return self.schema

    def load(self, path: str | Path) -> Scene:
        path = Path(path)
        try:
            data = read_checked(path, "scene")  # a regular file, within the size cap
        except InputError as exc:
            problem = Problem("", "", "", "", detail=f"cannot read the scene file: {exc.reason}")
            raise SceneLoadError(path, [problem]) from None
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as exc:
            line = data[: exc.start].count(b"\n") + 1
            problem = Problem("", "", "UTF-8 text", f"byte 0x{data[exc.start]:02x}", line=line)
            raise SceneSyntaxError(path, [problem]) from None
        return self.loads(text, source=str(path), path=path)

    def loads(self, text: str, source: str = "<string>", path: Path | None = None) -> Scene:
        """Load from TOML text; ``path`` (if any) is the file whose folder paths start from."""
        return _Load(self, text, source, path).run()

    def entity(self, scene: Scene, table: Mapping[str, Any], source: str = "spawn") -> EntityDef:
        """One ``[[entities]]`` table checked against ``scene``'s prefabs, as a load checks
        it: what a game spawns from code is what the same table in the file would make."""
        load = _Load(self, "", f"{source} in {scene.path or scene.name}", scene.path)
        definition = load._entity(0, dict(table), scene.prefabs, {})
        if load.problems or definition is None:
            raise SceneLoadError(load.source, load.problems, total=load.count)
        return definition


def load_scene(
    path: str | Path,
    *,
    asset_roots: Sequence[Path] = (),
    shader_roots: Sequence[Path] = (),
    passes: Collection[str] | None = None,
    schema: Schema | None = None,
) -> Scene:
    """Load and check one scene file; raises SceneLoadError listing every problem.

    ``schema`` None: the built-in components and every installed plugin's.
    """
    return SceneLoader(asset_roots, shader_roots, passes, schema=schema).load(path)


def loads_scene(
    text: str,
    *,
    source: str = "<string>",
    path: Path | None = None,
    asset_roots: Sequence[Path] = (),
    shader_roots: Sequence[Path] = (),
    passes: Collection[str] | None = None,
    schema: Schema | None = None,
) -> Scene:
    return SceneLoader(asset_roots, shader_roots, passes, schema=schema).loads(text, source, path)


class _Load:
    """The state of one load: the text (for line numbers), problems, asset look-ups."""

    def __init__(self, loader: SceneLoader, text: str, source: str, path: Path | None) -> None:
        self.loader = loader
        self.schema = loader.vocabulary()
        self.text = text
        self.source = source
        self.path = path
        self.roots = asset_roots_for(path, loader.asset_roots)
        self.finder = AssetFinder(self.roots) if self.roots else None
        self.problems: list[Problem] = []
        self.count = 0  # every problem found; only the first MAX_KEPT are kept
        self._asset_cache: dict[tuple[str, str], str | None] = {}
        self._index = LineIndex(text)
        self._programs: set[str] | None = None
        self.limits = default_limits()  # names' and the description's lengths

    # ---- the document ----------------------------------------------------------------

    def run(self) -> Scene:
        doc = self._parse()
        for key in doc:
            if key not in TOP_KEYS:
                self.add(
                    "",
                    key,
                    "a top-level table (" + ", ".join(TOP_KEYS) + ")",
                    repr(key),
                    partial(suggest, key, TOP_KEYS),
                    line=self._key_line(0, None, key),
                )
        scene = Scene(path=self.path, asset_roots=self.roots, schema=self.schema)
        self._scene_table(doc.get("scene", {}), scene)
        scene.input = self._input(doc.get("input", {}))
        scene.resources = self._resources(doc.get("resources", {}))
        scene.prefabs = self._prefabs(doc.get("prefabs", {}))
        scene.entities = self._entities(doc.get("entities", []), scene.prefabs)
        self._hierarchy(scene.entities)
        if self.problems:
            raise SceneLoadError(self.source, self.problems, total=self.count)
        scene.remember_source(self.text)
        log.debug("loaded scene %s: %d entities", self.source, len(scene.entities))
        return scene

    def _parse(self) -> dict[str, Any]:
        """TOML text to a document, refusing nesting deeper than MAX_DEPTH and strings
        longer than any scene string may be first."""
        self._check_strings()
        line = too_deep(self.text)
        if line is None:
            try:
                doc = tomllib.loads(self.text)
            except tomllib.TOMLDecodeError as exc:
                raise self._syntax_error(exc) from None
            except RecursionError:  # the scan and the parser disagree: still our error
                doc = None
            if doc is not None and document_depth(doc) <= MAX_DEPTH:
                return doc
        problem = Problem(
            "",
            "",
            "",
            "",
            line=line,
            detail=f"tables and arrays nested more than {MAX_DEPTH} deep (a scene needs at most 5)",
        )
        raise SceneSyntaxError(self.source, [problem])

    def _check_strings(self) -> None:
        """Refuse a string longer than the description limit (the longest any scene string
        may be) before TOML parses it: a 15 MB one cost seconds and 1.9 GB."""
        found = long_string(self.text, self.limits.max_description_chars)
        if found is None:
            return
        line, length, key = found
        field = "max_name_chars" if key == "name" else "max_description_chars"
        what = f"{key}: a string" if key else "a string"
        detail = over_limit(what, length, field, self.limits, "characters")
        raise SceneSyntaxError(self.source, [Problem("", "", "", "", line=line, detail=detail)])

    def _text_problem(self, where: str, key: str, value: Any, field: str, line: int | None) -> None:
        """A name or description that is not text, or text over its limit, named so."""
        if not isinstance(value, str):
            self.add(where, key, "text", describe(value), line=line)
            return
        limit = int(getattr(self.limits, field))
        expected = f"text of at most {limit:,} characters"
        found, hint = f"{len(value):,} characters", f"{limit_hint(field)} raises the limit"
        self.add(where, key, expected, found, line=line, detail=hint)

    def _syntax_error(self, exc: tomllib.TOMLDecodeError) -> SceneSyntaxError:
        message = str(exc)
        match = _SYNTAX_WHERE.search(message)
        if match:
            line, column = int(match.group(1)), int(match.group(2))
            message = message[: match.start()].strip()
        else:  # "(at end of document)"
            lines = self._index.lines or [""]
            line, column = len(lines), len(lines[-1]) + 1
            message = message.replace("(at end of document)", "at the end of the file").strip()
        source_line = self._index.text(line).strip()
        detail = f"TOML syntax error: {message}"
        if source_line:
            detail += f" in {source_line[:60]!r}"
        problem = Problem("", "", "", "", line=line, column=column, detail=detail)
        return SceneSyntaxError(self.source, [problem])

    def _scene_table(self, table: Any, scene: Scene) -> None:
        if not isinstance(table, dict):
            self.add("scene", "", "a [scene] table", describe(table))
            return
        for key, value in table.items():
            line = self._key_line(0, None, key)
            if key not in SCENE_KEYS:
                self.add(
                    "scene",
                    key,
                    "a scene setting (" + ", ".join(SCENE_KEYS) + ")",
                    repr(key),
                    partial(suggest, key, SCENE_KEYS),
                    line=line,
                )
            elif key in ("name", "description"):
                field = "max_name_chars" if key == "name" else "max_description_chars"
                if not isinstance(value, str) or len(value) > getattr(self.limits, field):
                    self._text_problem("scene", key, value, field, line)
                else:
                    setattr(scene, key, value)
            elif key == "version":
                if value != SCENE_VERSION or isinstance(value, bool):
                    self.add(
                        "scene",
                        key,
                        f"{SCENE_VERSION} (the only scene format so far)",
                        describe(value),
                        line=line,
                    )
            elif key == "passes":
                scene.passes = self._passes(value, line)
            elif key == "systems":
                scene.systems = self._systems(value, line)
            elif key == "fixed_timestep":
                ok = isinstance(value, int | float) and not isinstance(value, bool)
                if not ok or not MIN_FIXED_STEP <= value <= MAX_FIXED_STEP:
                    self.add(
                        "scene",
                        key,
                        f"seconds a fixed step covers, {MIN_FIXED_STEP:g} to {MAX_FIXED_STEP:g}"
                        " (1/60 is 0.016667)",
                        describe(value),
                        line=line,
                    )
                else:
                    scene.fixed_timestep = float(value)

    def _systems(self, value: Any, line: int | None) -> list[str] | None:
        ok = isinstance(value, list) and all(
            isinstance(v, str) and IDENTIFIER.match(v) for v in value
        )
        if not ok:
            self.add(
                "scene",
                "systems",
                "an array of system names (their entry-point names)",
                describe(value),
                line=line,
            )
            return None
        return list(value)

    def _input(self, table: Any) -> dict[str, Any]:
        """The ``[input]`` table, checked now so a wrong key name fails at load time."""
        try:
            parse_bindings(table)
        except TarnError as exc:
            self.add(
                "input",
                "",
                "input bindings",
                "",
                line=self._key_line(0, None, "input"),
                detail=str(exc),
            )
            return {}
        return dict(table)

    def _passes(self, value: Any, line: int | None) -> list[str] | None:
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            self.add("scene", "passes", "an array of render-pass names", describe(value), line=line)
            return None
        known = registered_pass_names() if self.loader.passes is None else list(self.loader.passes)
        unusable = self.loader.unusable_passes
        seen: set[str] = set()
        for i, name in enumerate(value):
            if name in unusable:
                self.add(
                    "scene",
                    f"passes[{i}]",
                    "a render pass that loads",
                    repr(name),
                    line=line,
                    detail=unusable[name],
                )
            elif name not in known:
                self.add(
                    "scene",
                    f"passes[{i}]",
                    "a registered render pass",
                    repr(name),
                    partial(suggest, name, known),
                    line=line,
                    detail="installed: "
                    + (", ".join(sorted(known)) or "none")
                    + "; a plugin pass must be installed (pip install) to be named",
                )
            elif name in seen:
                self.add(
                    "scene",
                    f"passes[{i}]",
                    "each pass once",
                    repr(name),
                    line=line,
                    detail="named twice",
                )
            seen.add(name)
        return list(value)

    def _resources(self, table: Any) -> Resources:
        resources = Resources()
        if not isinstance(table, dict):
            self.add("resources", "", "a [resources] table", describe(table))
            return resources
        for key, value in table.items():
            line = self._key_line(0, None, key)
            kind = RESOURCE_KINDS.get(key)
            if kind is None:
                self.add(
                    "resources",
                    key,
                    "a resource list (" + ", ".join(RESOURCE_KINDS) + ")",
                    repr(key),
                    partial(suggest, key, RESOURCE_KINDS),
                    line=line,
                )
                continue
            if not isinstance(value, list):
                self.add("resources", key, f"an array of {key}", describe(value), line=line)
                continue
            names: list[str] = getattr(resources, key)
            for i, item in enumerate(value):
                where = f"{key}[{i}]"
                if kind == "shader":
                    self._check_program("resources", where, item, line)
                else:
                    try:
                        check_asset_path(item, ASSET_WORDS[kind])
                    except Invalid as exc:
                        self.add("resources", where, exc.expected, exc.found, line=line)
                        continue
                    self._check_asset("resources", where, kind, item, line)
                if isinstance(item, str):
                    names.append(item)
        return resources

    # ---- prefabs and entities --------------------------------------------------------

    def _prefabs(self, table: Any) -> dict[str, ComponentValues]:
        prefabs: dict[str, ComponentValues] = {}
        if not isinstance(table, dict):
            self.add("prefabs", "", "a [prefabs] table of named templates", describe(table))
            return prefabs
        for name, body in table.items():
            where = f"prefab {name!r}"
            line = self._prefab_line(name)
            if not IDENTIFIER.match(name):
                self.add(
                    where, "", "a prefab name (letters, digits, _ and -)", repr(name), line=line
                )
                continue
            if not isinstance(body, dict):
                self.add(where, "", "a table of components", describe(body), line=line)
                continue
            components: ComponentValues = {}
            for key, value in body.items():
                spec = self._spec(where, key, line, in_prefab=True)
                if spec is None:
                    continue
                values = self._component(where, spec, value, None, line)
                if values is not None:
                    components[key] = values
            prefabs[name] = components
        return prefabs

    def _entities(self, items: Any, prefabs: dict[str, ComponentValues]) -> list[EntityDef]:
        if not isinstance(items, list):
            self.add("entities", "", "an array of tables ([[entities]] blocks)", describe(items))
            return []
        entities: list[EntityDef] = []
        seen: dict[str, int] = {}
        for index, table in enumerate(items):
            definition = self._entity(index, table, prefabs, seen)
            if definition is not None:
                entities.append(definition)
        self._probe_references(entities, seen)
        return entities

    def _probe_references(self, entities: list[EntityDef], seen: dict[str, int]) -> None:
        """A material's ``probe:<name>`` must name an entity that carries a reflection_probe."""
        probes = [d.name for d in entities if "reflection_probe" in d.components]
        for definition in entities:
            material = definition.components.get("material")
            if material is None:
                continue
            for sampler, name in material["cubemaps"].items():
                if not name.startswith(PROBE_PREFIX):
                    continue
                target = name[len(PROBE_PREFIX) :]
                if target in probes:
                    continue
                index = seen.get(definition.name)
                self.add(
                    f"entity {definition.name!r}",
                    f"material.cubemaps.{sampler}",
                    "probe:<name of an entity with a reflection_probe table>",
                    repr(name),
                    partial(_probe_suggestion, target, probes),
                    line=self._key_line(index, definition.name, "cubemaps")
                    if index is not None
                    else None,
                    detail="entities with a probe: " + (", ".join(probes) or "none"),
                )

    def _entity(
        self, index: int, table: Any, prefabs: dict[str, ComponentValues], seen: dict[str, int]
    ) -> EntityDef | None:
        if not isinstance(table, dict):
            self.add(
                f"entity #{index + 1}",
                "",
                "a table",
                describe(table),
                line=self._entity_line(index, None),
            )
            return None
        name = table.get("name")
        if isinstance(name, str) and len(name) > self.limits.max_name_chars:
            line = self._entity_line(index, None)
            self._text_problem(f"entity #{index + 1}", "name", name, "max_name_chars", line)
            return None
        if not isinstance(name, str) or not name.strip():
            self.add(
                f"entity #{index + 1}",
                "name",
                "a unique, non-empty name",
                describe(name),
                line=self._entity_line(index, None),
            )
            return None
        where = f"entity {name!r}"
        if name in seen:
            self.add(
                where,
                "name",
                "a name no other entity has",
                repr(name),
                line=self._entity_line(index, name),
                detail=f"entity #{seen[name] + 1} already has it",
            )
            return None
        seen[name] = index

        prefab_name = table.get("prefab")
        base: ComponentValues = {}
        if prefab_name is not None:
            if not isinstance(prefab_name, str) or prefab_name not in prefabs:
                self.add(
                    where,
                    "prefab",
                    "the name of a prefab in [prefabs]",
                    describe(prefab_name),
                    partial(suggest, str(prefab_name), prefabs),
                    line=self._key_line(index, name, "prefab"),
                    detail="defined: " + (", ".join(prefabs) or "none"),
                )
                return None
            base = prefabs[prefab_name]

        components = dict(base)
        broken: set[str] = set()  # tables with problems: not also reported as missing
        for key, value in table.items():
            if key in ENTITY_KEYS:
                continue
            spec = self._spec(where, key, None, index=index, entity=name)
            if spec is None:
                continue
            if value is False and key in base:  # drop the prefab's component
                del components[key]
                continue
            values = self._component(
                where, spec, value, base.get(key), None, index=index, entity=name
            )
            if values is not None:
                components[key] = values
            else:
                broken.add(key)
        self._entity_rules(where, components, broken, index, name)
        return EntityDef(name, components, prefab_name)

    def _spec(
        self,
        where: str,
        key: str,
        line: int | None,
        *,
        in_prefab: bool = False,
        index: int | None = None,
        entity: str | None = None,
    ) -> ComponentSpec | None:
        spec = self.schema.get(key)
        if spec is not None:
            return spec
        names = self.schema.keys() if in_prefab else [*ENTITY_KEYS, *self.schema.keys()]
        if index is not None:
            line = self._key_line(index, entity, key)
        reason = self.schema.unusable.get(key)
        if reason is not None:
            self.add(
                where,
                key,
                "a component whose plugin loads",
                repr(key),
                line=line,
                detail=reason,
            )
            return None
        self.add(
            where,
            key,
            "a component (" + ", ".join(names) + ")",
            repr(key),
            partial(suggest, key, names),
            line=line,
        )
        return None

    def _component(
        self,
        where: str,
        spec: ComponentSpec,
        table: Any,
        base: dict[str, Any] | None,
        line: int | None,
        *,
        index: int | None = None,
        entity: str | None = None,
    ) -> dict[str, Any] | None:
        """Check one component table; merge it over ``base`` (a prefab's) or the defaults."""

        def where_line(key: str) -> int | None:
            return self._key_line(index, entity, key) if index is not None else line

        if spec.shorthand is not None and not isinstance(table, dict | bool):
            table = {spec.shorthand: table}  # parent = "boat"
        if not isinstance(table, dict):
            hint = " (or false, to drop the prefab's)" if base is not None else ""
            self.add(
                where,
                spec.key,
                f"a table of {spec.key} fields{hint}",
                describe(table),
                line=where_line(spec.key),
            )
            return None
        values = dict(base) if base is not None else spec.defaults()
        ok = True
        failed: set[str] = set()
        for key, raw in table.items():
            field = spec.by_key.get(key)
            if field is None:
                names = ", ".join(spec.by_key) or "no fields"
                self.add(
                    where,
                    f"{spec.key}.{key}",
                    f"a field of {spec.key} ({names})",
                    repr(key),
                    partial(suggest, key, spec.by_key),
                    line=where_line(key),
                )
                ok = False
                continue
            try:
                values[key] = parsed = field.type.parse(raw)
            except Invalid as exc:
                self._invalid(where, f"{spec.key}.{key}", exc, where_line(key))
                failed.add(key)
                continue
            for kind, path, sub in field.type.assets(parsed):
                self._check_asset(
                    where,
                    _dotted(spec.key, key, *sub),
                    kind,
                    path,
                    where_line(_last_key(sub, key)),
                )
            if isinstance(field.type, Program) and parsed:
                self._check_program(where, f"{spec.key}.{key}", parsed, where_line(key))
        missing = [k for k in spec.required() if k not in values and k not in failed]
        for key in missing:
            self.add(
                where,
                f"{spec.key}.{key}",
                f"a {key} ({spec.by_key[key].type.expected})",
                "nothing",
                line=where_line(spec.key),
            )
        if not ok or failed or missing:
            return None
        if spec.check is not None:
            try:
                spec.check(values)
            except Invalid as exc:
                self._invalid(
                    where,
                    spec.key,
                    exc,
                    where_line(str(exc.subpath[0])) if exc.subpath else where_line(spec.key),
                )
                return None
        if spec.built_check and not self._builds(where, spec, values, where_line(spec.key)):
            return None
        return values

    def _builds(
        self, where: str, spec: ComponentSpec, values: dict[str, Any], line: int | None
    ) -> bool:
        """A plugin component's own __post_init__ checks: a ValueError or TypeError it
        raises is this entity's problem, named like any other."""
        try:
            spec.make(values)
        except (ValueError, TypeError) as exc:
            self.add(
                where, spec.key, "values its component accepts", "", line=line, detail=str(exc)
            )
            return False
        except Exception as exc:  # the plugin's bug: still one problem, not a crash
            message = f"{type(exc).__name__}: {exc}"
            self.add(where, spec.key, "a component that builds", "", line=line, detail=message)
            return False
        return True

    def _entity_rules(
        self, where: str, components: ComponentValues, broken: set[str], index: int, name: str
    ) -> None:
        """Cross-component rules: a marker is drawn only with everything its pass queries."""
        for key in components:
            spec = self.schema[key]
            for needed in spec.requires:
                if needed not in components and needed not in broken:
                    self.add(
                        where,
                        needed,
                        f"a {needed} table: a {key} entity is drawn from "
                        + ", ".join((*spec.requires, key)),
                        "none",
                        line=self._entity_line(index, name),
                    )
            material = components.get("material")
            if material is None:
                continue
            for sampler in spec.samplers:
                if sampler not in material["cubemaps"]:
                    self.add(
                        where,
                        f"material.cubemaps.{sampler}",
                        f"a cube map for {sampler}: the {key} pass reflects it",
                        "none",
                        line=self._key_line(index, name, "cubemaps"),
                    )

    def _hierarchy(self, entities: list[EntityDef]) -> None:
        """Every ``parent`` names another entity of the scene, and no chain comes back."""
        names = {d.name for d in entities}
        index = {d.name: i for i, d in enumerate(entities)}
        links: dict[str, str] = {}
        for definition in entities:
            parent = definition.components.get("parent")
            if parent is None:
                continue
            target = parent["name"]
            where = f"entity {definition.name!r}"
            line = self._key_line(index[definition.name], definition.name, "parent")
            if target == definition.name:
                self.add(
                    where,
                    "parent",
                    "another entity's name",
                    repr(target),
                    line=line,
                    detail="an entity cannot be its own parent",
                )
            elif target not in names:
                self.add(
                    where,
                    "parent",
                    "the name of an entity in this scene",
                    repr(target),
                    partial(suggest, target, sorted(names)),
                    line=line,
                )
            else:
                links[definition.name] = target
        reported: set[str] = set()
        for start in links:
            path: list[str] = []
            name = start
            while name in links and name not in path and name not in reported:
                path.append(name)
                name = links[name]
            if name in path:
                cycle = path[path.index(name) :]
                reported.update(cycle)
                first = cycle[0]
                self.add(
                    f"entity {first!r}",
                    "parent",
                    "parents that end at an entity without one",
                    " -> ".join(repr(n) for n in [*cycle, first]),
                    line=self._key_line(index[first], first, "parent"),
                    detail="the parents form a cycle",
                )
            reported.update(path)

    # ---- assets, programs ------------------------------------------------------------

    def _check_asset(self, where: str, field: str, kind: str, path: str, line: int | None) -> None:
        if not self.loader.check_assets:
            return
        key = (kind, path)
        if key not in self._asset_cache:
            self._asset_cache[key] = self._asset_problem(kind, path)
        problem = self._asset_cache[key]
        if problem is not None:
            expected = "an existing " + ASSET_WORDS[kind].removeprefix("a ").removeprefix("an ")
            if kind == "model" and self._is_file(path):
                expected = "a model file Tarn can read"  # it exists: the reason is inside
            self.add(
                where,
                field,
                expected,
                repr(path),
                partial(self._near_asset, path),
                line=line,
                detail=problem,
            )

    def _is_file(self, path: str) -> bool:
        try:
            return self.finder is not None and self.finder.find(path).is_file()
        except (ResourceError, OSError, ValueError):
            return False

    def _asset_problem(self, kind: str, path: str) -> str | None:
        if self.finder is None:
            return "no asset roots were given to look in"
        try:
            if kind == "cubemap":
                find_cube_faces(self.finder, path)
            elif kind == "model":
                load_model(self.finder, path)  # the whole file: a broken one fails here
            else:
                found = self.finder.find(path)
                if not found.is_file():
                    return f"{found} is {file_type(found)}, not a regular file"
                if kind == "font":  # a broken font file fails here, not mid-game
                    return font_problem(found)
        except ResourceError as exc:
            return str(exc)
        except (OSError, ValueError) as exc:  # a name the file system cannot hold
            return f"not a usable path ({exc})"
        return None

    def _near_asset(self, path: str) -> str | None:
        """The closest existing name in the same folder, for a typo in a file name.

        None when the name exists (a cube-map folder missing a face): repeating it helps
        nobody.
        """
        parent, _, leaf = path.replace("\\", "/").rpartition("/")
        names: set[str] = set()
        for root in self.roots:
            folder = root / parent if parent else root
            try:
                if folder.resolve().is_relative_to(root):
                    names.update(os.listdir(folder))
            except (OSError, ValueError):
                continue
        close = suggest(leaf, sorted(names))
        if close == leaf.rstrip("/"):
            return None
        return f"{parent}/{close}" if close and parent else close

    def _check_program(self, where: str, field: str, name: Any, line: int | None) -> None:
        if not isinstance(name, str) or not IDENTIFIER.match(name):
            self.add(
                where,
                field,
                "a shader program name (letters, digits, _, -)",
                describe(name),
                line=line,
            )
            return
        if not self.loader.shader_roots:
            return
        if self._programs is None:
            self._programs = _program_names(self.loader.shader_roots)
        if name not in self._programs:
            roots = ", ".join(str(Path(r)) for r in self.loader.shader_roots)
            self.add(
                where,
                field,
                "a shader program (NAME.vert and NAME.frag)",
                repr(name),
                partial(suggest, name, self._programs),
                line=line,
                detail=f"searched: {roots}",
            )

    # ---- problems and where they are -------------------------------------------------

    def add(
        self,
        where: str,
        field: str,
        expected: str,
        found: str,
        suggestion: str | Callable[[], str | None] | None = None,
        *,
        line: int | None = None,
        detail: str = "",
    ) -> None:
        """Record a problem; a suggestion may be given as a function, called only if kept."""
        self.count += 1
        if len(self.problems) < MAX_KEPT:
            if callable(suggestion):
                suggestion = suggestion()
            self.problems.append(
                Problem(where, field, expected, found, suggestion, line, detail=detail)
            )

    def _invalid(self, where: str, field: str, exc: Invalid, line: int | None) -> None:
        path = _dotted(field, *exc.subpath)
        self.add(where, path, exc.expected, exc.found, exc.suggestion, line=line)

    def _entity_line(self, index: int | None, name: str | None) -> int | None:
        """Line of the ``[[entities]]`` header of entity ``index`` (or its name line)."""
        return self._index.entity_line(index, name)

    def _key_line(self, index: int | None, name: str | None, key: str) -> int | None:
        """The first line setting ``key`` inside an entity (or anywhere, for index 0/None)."""
        start = self._index.entity_line(index, name) if name is not None else None
        return self._index.key_line(key, start)

    def _prefab_line(self, name: str) -> int | None:
        return self._index.prefab_line(name)


def _last_key(subpath: Sequence[str | int], key: str) -> str:
    """The innermost table key of a subpath (list indices name no line), else ``key``."""
    return next((part for part in reversed(subpath) if isinstance(part, str)), key)


def _dotted(*parts: Any) -> str:
    out = ""
    for part in parts:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _program_names(roots: Sequence[Path]) -> set[str]:
    """Programs with both stages on disk, by name."""
    names: set[str] = set()
    for root in roots:
        try:
            files = set(os.listdir(root))
        except OSError:
            continue
        names |= {f[:-5] for f in files if f.endswith(".vert") and f[:-5] + ".frag" in files}
    return names
