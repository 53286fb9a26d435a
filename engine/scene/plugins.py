"""Components from packages: the ``tarn.components`` entry-point group.

Each entry point names a dataclass; its name is the TOML table a scene writes
(``buoy = { amplitude = 0.4 }``). Loading one imports the plugin's module; one that fails
(an import error, a wrong entry point, a field with no scene form) is kept aside with the
reason, so only a scene that names its table fails, with that reason, and every other
scene loads. :func:`engine.plugins.discover_plugins` does the same for passes and systems
and is what the game uses; this module is the scene format's part, importing no renderer.
"""

from __future__ import annotations

import logging
from importlib.metadata import EntryPoint
from typing import Any

from engine.entries import BrokenEntry, load_group
from engine.scene.schema import BUILTIN, ENTITY_KEYS, ComponentSpec, Schema, component_spec

log = logging.getLogger(__name__)

COMPONENT_GROUP = "tarn.components"


def _component(ep: EntryPoint, cls: Any) -> ComponentSpec:
    # A __post_init__ is where a dataclass checks its fields against each other: the
    # loader builds such a component once, so its complaint names the entity.
    return component_spec(ep.name, cls, built_check=hasattr(cls, "__post_init__"))


def discover_components() -> tuple[dict[str, ComponentSpec], dict[str, str], list[BrokenEntry]]:
    """Every usable plugin component by table name, its plugin, and the broken entries."""
    # A built-in table's name (or an entity key) is the engine's: such an entry is set aside.
    return load_group(COMPONENT_GROUP, _component, reserved={*BUILTIN.components, *ENTITY_KEYS})


def discover_schema() -> Schema:
    """The built-in components plus the installed plugins' (each broken one logged once)."""
    found, _owners, broken = discover_components()
    for entry in broken:
        if entry.shadowed:  # the table stays the built-in (or an earlier plugin's) one
            log.warning("%s", entry.message())
        else:
            log.warning("%s; scenes that use %r will not load", entry.message(), entry.name)
    unusable = {entry.name: entry.message() for entry in broken if not entry.shadowed}
    return BUILTIN.with_components(found, unusable)
