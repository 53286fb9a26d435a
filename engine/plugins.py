"""Everything installed packages add: render passes, components and systems, found once.

A plugin (a distribution, such as ``tarn-buoys``) registers entry points in three groups:
``tarn.render_passes``, ``tarn.components`` and ``tarn.systems``; the engine's own passes
and systems are registered the same way. :func:`discover_plugins` loads every entry once,
each on its own: a plugin that fails to import, or whose entry point names the wrong
thing, is set aside whole (its passes, components and systems together: a half-loaded
plugin would draw buoys that never bob), with one warning naming the plugin and the
entry. A scene that names one of its tables or passes then fails to load with that
reason; every other scene loads and plays.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import esper

from engine.entries import BrokenEntry
from engine.render.pass_base import RenderPass
from engine.render.pipeline import find_passes
from engine.scene.loader import SceneLoader
from engine.scene.plugins import discover_components
from engine.scene.schema import BUILTIN, Schema
from engine.systems import find_systems

log = logging.getLogger(__name__)


@dataclass
class Plugins:
    """What the installed packages provide, and which plugins are unusable and why."""

    passes: dict[str, type[RenderPass]] = field(default_factory=dict)
    systems: dict[str, type[esper.Processor]] = field(default_factory=dict)
    schema: Schema = BUILTIN
    unusable_passes: dict[str, str] = field(default_factory=dict)
    broken: list[BrokenEntry] = field(default_factory=list)

    @property
    def shader_roots(self) -> list[Path]:
        """The shader folders the passes declare (``RenderPass.shader_folder``)."""
        folders = [cls.shader_folder for cls in self.passes.values() if cls.shader_folder]
        return list(dict.fromkeys(Path(f) for f in folders))

    def with_shader_roots(self, roots: Sequence[Path]) -> list[Path]:
        """``roots`` (the game's, searched first), then the passes' own folders."""
        return list(dict.fromkeys([*map(Path, roots), *self.shader_roots]))

    def loader(
        self, asset_roots: Sequence[Path] = (), shader_roots: Sequence[Path] = ()
    ) -> SceneLoader:
        """A scene loader that knows these components, passes and the passes' shaders."""
        return SceneLoader(
            asset_roots,
            self.with_shader_roots(shader_roots),
            passes=list(self.passes),
            schema=self.schema,
            unusable_passes=dict(self.unusable_passes),
        )

    @property
    def broken_plugins(self) -> list[str]:
        """Plugins set aside whole; one whose entry only lost a name clash is not."""
        return sorted({entry.plugin for entry in self.broken if not entry.shadowed})


def discover_plugins(warn: bool = True) -> Plugins:
    """Load every pass, component and system entry point, setting broken plugins aside.

    With ``warn``, each broken plugin is logged once (one line naming it, its entries and
    the reasons); the game calls this once at start-up and passes the result along.
    """
    passes, pass_owners, broken = find_passes()
    components, component_owners, broken_components = discover_components()
    systems, system_owners, broken_systems = find_systems()
    broken = [*broken, *broken_components, *broken_systems]
    # The first reason of each broken plugin; a name clash sets only its own entry aside.
    bad = {entry.plugin: entry for entry in reversed(broken) if not entry.shadowed}

    def withheld(group: str, kept: dict, owners: dict[str, str]) -> None:
        for name in [n for n in kept if owners.get(n) in bad]:
            plugin = owners[name]
            target = getattr(kept[name], "cls", kept[name])  # a component's spec: its class
            value = f"{target.__module__}:{target.__qualname__}"
            reason = f"is not used: the plugin's {bad[plugin].name!r} {bad[plugin].reason}"
            broken.append(BrokenEntry(group, name, value, plugin, reason, cause=False))
            del kept[name]

    withheld("tarn.render_passes", passes, pass_owners)
    withheld("tarn.components", components, component_owners)
    withheld("tarn.systems", systems, system_owners)
    plugins = Plugins(
        passes=passes,
        systems=systems,
        schema=BUILTIN.with_components(components, _unusable(broken, "tarn.components")),
        unusable_passes=_unusable(broken, "tarn.render_passes"),
        broken=broken,
    )
    if warn:
        for plugin in plugins.broken_plugins:
            entries = [e for e in broken if e.plugin == plugin and e.cause]
            said = "; ".join(e.message() for e in entries)
            log.warning("%s; scenes that use plugin %s will not load", said, plugin)
        for entry in broken:
            if entry.shadowed:  # one line naming both: the plugin's entry and the owner
                log.warning("%s", entry.message())
    return plugins


def _unusable(broken: list[BrokenEntry], group: str) -> dict[str, str]:
    """Names of ``group`` a scene cannot use, and why; a shadowed name is the owner's."""
    return {e.name: e.message() for e in broken if e.group == group and not e.shadowed}
