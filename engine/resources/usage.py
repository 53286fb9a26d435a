"""Which resources a world's entities use, by key: what a sweep after a scene reload keeps.

Components hold resource keys, never GL objects, so the keys a world needs can be read off
its components; :meth:`ResourceManager.sweep` releases what the keys no longer name.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, Protocol

from engine.components import Material, Mesh, ScreenImage, Skybox
from engine.world import World


class Listing(Protocol):
    """A scene's ``[resources]`` table: what it asks to have loaded up front (read only, so
    a table holding lists or tuples fits)."""

    @property
    def textures(self) -> Iterable[str]: ...
    @property
    def cubemaps(self) -> Iterable[str]: ...
    @property
    def heightmaps(self) -> Iterable[str]: ...


@dataclass(frozen=True)
class ResourceKeys:
    """Keys by kind: meshes by :meth:`Mesh.key`, textures (every repeat mode) and cube maps
    by asset path, heightmaps by their source file."""

    meshes: frozenset[str] = frozenset()
    textures: frozenset[str] = frozenset()
    cubemaps: frozenset[str] = frozenset()
    heightmaps: frozenset[str] = frozenset()

    def __or__(self, other: ResourceKeys) -> ResourceKeys:
        return ResourceKeys(
            self.meshes | other.meshes,
            self.textures | other.textures,
            self.cubemaps | other.cubemaps,
            self.heightmaps | other.heightmaps,
        )

    def __bool__(self) -> bool:
        return bool(self.meshes or self.textures or self.cubemaps or self.heightmaps)

    @classmethod
    def listed(cls, listing: Listing) -> ResourceKeys:
        """The keys a scene's ``[resources]`` table preloads."""
        return cls(
            textures=frozenset(listing.textures),
            cubemaps=frozenset(listing.cubemaps),
            heightmaps=frozenset(listing.heightmaps),
        )


def keys_of(components: Iterable[Any]) -> ResourceKeys:
    """The resource keys named by ``components`` (meshes, materials, skyboxes, HUD images)."""
    meshes: set[str] = set()
    textures: set[str] = set()
    cubemaps: set[str] = set()
    heightmaps: set[str] = set()
    for component in components:
        if isinstance(component, Mesh):
            meshes.add(component.key())
            if component.kind == "heightmap" and component.source:
                heightmaps.add(component.source)
        elif isinstance(component, Material):
            textures.update(component.textures.values())
            cubemaps.update(component.cubemaps.values())
        elif isinstance(component, Skybox):
            cubemaps.add(component.cubemap)
        elif isinstance(component, ScreenImage):
            textures.add(component.texture)
    return ResourceKeys(
        frozenset(meshes), frozenset(textures), frozenset(cubemaps), frozenset(heightmaps)
    )


def keys_in_use(world: World) -> ResourceKeys:
    """Every resource key the entities of ``world`` name."""
    found: list[Any] = [c for _, c in world.query_component(Mesh)]
    found += [c for _, c in world.query_component(Material)]
    found += [c for _, c in world.query_component(Skybox)]
    found += [c for _, c in world.query_component(ScreenImage)]
    return keys_of(found)
