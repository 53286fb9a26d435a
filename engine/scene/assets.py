"""Every asset a scene names, and loading them all before the scene is used.

The loader checks that each asset a scene names exists; whether it *loads* (decodes within
the input limits, has six matching faces, is a square heightmap, parses as a model,
compiles as a program) is only known by loading it. A scene reload loads them all up front
with :func:`load_named_assets`, inside its contained step, so an asset that exists but does
not load refuses the save instead of failing inside a frame. What a scene names is read off
the schema's asset marks (:class:`~engine.fields.Asset`, ``AssetMap``, ``OptionalAsset``,
``Program``), so a plugin component's assets are found like the built-ins'.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import PurePosixPath
from typing import Any

from engine.errors import InputError, SceneError, TarnError
from engine.fields import Program
from engine.resources.manager import ResourceManager
from engine.resources.usage import ResourceKeys
from engine.scene.document import Scene

log = logging.getLogger(__name__)

PROGRAM = "program"


@dataclass(frozen=True)
class NamedAsset:
    """One asset a scene names: its kind and path, and the first place that names it."""

    kind: str  # texture, cubemap, heightmap, model or program
    path: str
    where: str  # "entity 'ground': material.textures.u_diffuse", "[resources] textures"


def named_assets(scene: Scene) -> list[NamedAsset]:
    """Each asset ``scene`` names, once, in first-use order: entities, then ``[resources]``."""
    found: dict[tuple[str, str], NamedAsset] = {}

    def name(kind: str, path: str, where: str) -> None:
        found.setdefault((kind, path), NamedAsset(kind, path, where))

    for definition in scene.entities:
        for key, values in definition.components.items():
            for item in scene.schema[key].fields:
                value = values[item.key]
                place = f"entity {definition.name!r}: {key}.{item.key}"
                for kind, path, sub in item.type.assets(value):
                    name(kind, path, place + "".join(_part(p) for p in sub))
                if isinstance(item.type, Program) and value:
                    name(PROGRAM, value, place)
    listed = scene.resources
    for kind, paths in (
        ("texture", listed.textures),
        ("cubemap", listed.cubemaps),
        ("heightmap", listed.heightmaps),
        (PROGRAM, listed.shaders),
        ("model", listed.models),
    ):
        plural = "shaders" if kind == PROGRAM else f"{kind}s"
        for path in paths:
            name(kind, path, f"[resources] {plural}")
    return list(found.values())


def _part(part: str | int) -> str:
    return f"[{part}]" if isinstance(part, int) else f".{part}"


def _model(resources: ResourceManager, path: str) -> None:
    """A model file and the textures its materials name (its parts load them lazily)."""
    for material in resources.model(path).materials:
        for texture in material.textures.values():
            resources.texture(texture)


LOADERS: dict[str, Callable[[ResourceManager, str], Any]] = {
    "texture": ResourceManager.texture,
    "cubemap": ResourceManager.cubemap,
    "heightmap": ResourceManager.heightmap,
    "model": _model,
    PROGRAM: ResourceManager.program,
}


def load_named_assets(scene: Scene, resources: ResourceManager) -> int:
    """Load every asset ``scene`` names (cached ones cost a look-up); returns how many.

    The first that fails raises a :class:`SceneError` naming the scene file, the entity
    and field that names the asset, and why it does not load: one line for the log and
    the banner. Not only the engine's errors: a decoder's bomb error, a ``MemoryError`` or
    a ``RecursionError`` is named the same way. An asset kind with no loader (a plugin's
    own) is left to whoever uses it.
    """
    count = 0
    for asset in named_assets(scene):
        load = LOADERS.get(asset.kind)
        if load is None:
            continue
        try:
            load(resources, asset.path)
        except Exception as exc:
            if not isinstance(exc, TarnError):  # not said on purpose: the trace, with -v
                log.debug("loading %s %r", asset.kind, asset.path, exc_info=exc)
            where = scene.path or scene.name
            raise SceneError(
                f"{where}: {asset.where}: {asset.kind} {asset.path!r} does not load: "
                f"{_reason(exc, asset.path)}"
            ) from exc
        count += 1
    return count


def _reason(exc: Exception, path: str) -> str:
    """What is wrong, short enough for a banner line (the asset roots' paths left out)."""
    if isinstance(exc, InputError):
        if exc.path.name == PurePosixPath(path).name:
            return exc.reason
        return f"{exc.path.name}: {exc.reason}"  # a face of a sky, a model's image
    if isinstance(exc, TarnError):
        return str(exc)
    first = str(exc).splitlines()[0] if str(exc) else ""
    return type(exc).__name__ + (f": {first}" if first else "")


def named_keys(scene: Scene) -> ResourceKeys:
    """The textures, cube maps and heightmaps ``scene`` names, as a sweep counts them."""
    by_kind: dict[str, set[str]] = {"texture": set(), "cubemap": set(), "heightmap": set()}
    for asset in named_assets(scene):
        if asset.kind in by_kind:
            by_kind[asset.kind].add(asset.path)
    return ResourceKeys(
        textures=frozenset(by_kind["texture"]),
        cubemaps=frozenset(by_kind["cubemap"]),
        heightmaps=frozenset(by_kind["heightmap"]),
    )
