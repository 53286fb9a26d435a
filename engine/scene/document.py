"""A loaded scene: checked entity definitions, prefabs, resources and the pass order.

A :class:`Scene` is data only (no GL, no world): :meth:`Scene.instantiate` turns it into
entities, :func:`engine.scene.saver.scene_from_world` turns a world back into one. Values are
canonical (plain floats, lists and dicts) and never mutated once loaded, so definitions
may share them; building a component always copies.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from engine.components import Name, Prefab
from engine.errors import SceneError
from engine.input_map import InputMap, parse_bindings
from engine.resources.finder import AssetFinder
from engine.scene.schema import BUILTIN, Schema
from engine.world import World

ComponentValues = dict[str, dict[str, Any]]  # table key -> field -> canonical value

SCENE_VERSION = 1


@dataclass
class Resources:
    """What a scene loads before its first frame, so a broken asset fails at load time."""

    textures: list[str] = field(default_factory=list)
    cubemaps: list[str] = field(default_factory=list)
    heightmaps: list[str] = field(default_factory=list)
    shaders: list[str] = field(default_factory=list)
    models: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, list[str]]:
        return {
            "textures": list(self.textures),
            "cubemaps": list(self.cubemaps),
            "heightmaps": list(self.heightmaps),
            "shaders": list(self.shaders),
            "models": list(self.models),
        }


@dataclass
class EntityDef:
    """One entity of a scene: its name, the prefab it came from, its component values.

    ``components`` is complete: the prefab's tables merged with the entity's overrides,
    defaults filled in, minus any prefab component the entity set to ``false``.
    """

    name: str
    components: ComponentValues
    prefab: str | None = None

    def build(self, schema: Schema = BUILTIN) -> list[Any]:
        """Fresh component objects, the Name (and Prefab) first."""
        built: list[Any] = [Name(self.name)]
        if self.prefab is not None:
            built.append(Prefab(self.prefab))
        built += [schema[key].make(values) for key, values in self.components.items()]
        return built


@dataclass(frozen=True)
class SceneSource:
    """The text a scene was loaded from and the scene as it was then.

    Saving compares the scene being saved with ``loaded`` and edits ``text`` only where
    they differ, so comments, key order and inline tables survive a save.
    """

    text: str
    loaded: Scene


@dataclass
class Scene:
    """A scene document: checked, complete, ready to instantiate or save.

    ``source`` is set by the loader (and carried over by ``scene_from_world(like=...)``):
    what a save edits in place instead of writing the file anew. ``schema`` is the
    component vocabulary it was read with (built-ins plus installed plugins' components).
    """

    name: str = "untitled"
    entities: list[EntityDef] = field(default_factory=list)
    prefabs: dict[str, ComponentValues] = field(default_factory=dict)
    passes: list[str] | None = None  # None: every registered pass, in constraint order
    systems: list[str] | None = None  # systems that run though they declare no requires
    fixed_timestep: float | None = None  # seconds a fixed_update step covers
    input: dict[str, Any] = field(default_factory=dict)  # the [input] table, as written
    resources: Resources = field(default_factory=Resources)
    description: str = ""
    path: Path | None = None
    asset_roots: list[Path] = field(default_factory=list)
    source: SceneSource | None = field(default=None, repr=False, compare=False)
    schema: Schema = field(default=BUILTIN, repr=False, compare=False)

    def entity(self, name: str) -> EntityDef:
        for definition in self.entities:
            if definition.name == name:
                return definition
        raise SceneError(f"scene {self.name!r} has no entity named {name!r}")

    def names(self) -> list[str]:
        return [d.name for d in self.entities]

    def instantiate(self, world: World) -> dict[str, int]:
        """Create every entity in ``world``; returns entity ids by name."""
        return {d.name: world.create_entity(*d.build(self.schema)) for d in self.entities}

    def remember_source(self, text: str) -> None:
        """Keep ``text`` and a copy of this scene as loaded from it (for faithful saves)."""
        snapshot = Scene(
            name=self.name,
            entities=list(self.entities),
            prefabs=dict(self.prefabs),
            passes=None if self.passes is None else list(self.passes),
            systems=None if self.systems is None else list(self.systems),
            fixed_timestep=self.fixed_timestep,
            input=dict(self.input),
            resources=Resources(**self.resources.as_dict()),
            description=self.description,
            path=self.path,
            schema=self.schema,
        )
        self.source = SceneSource(text, snapshot)

    def bindings(self, base: InputMap | None = None) -> InputMap:
        """The scene's input bindings: its ``[input]`` table over ``base`` (the defaults,
        with what installed systems bind)."""
        return parse_bindings(self.input, f"{self.path or self.name} [input]", base)

    def finder(self) -> AssetFinder:
        """An asset finder over this scene's folder and its asset roots (for rendering)."""
        if not self.asset_roots:
            raise SceneError(f"scene {self.name!r} has no asset roots to find its files in")
        return AssetFinder(self.asset_roots)


def asset_roots_for(path: Path | None, roots: Sequence[Path]) -> list[Path]:
    """The scene's own folder first (paths relative to the file), then the asset roots."""
    found: list[Path] = []
    if path is not None:
        found.append(Path(path).resolve().parent)
    for root in roots:
        resolved = Path(root).resolve()
        if resolved not in found:
            found.append(resolved)
    return found
