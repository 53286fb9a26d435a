"""Switch the running game to another scene file between frames: ``ctx.load_scene(path)``.

Everything that can fail happens before the world changes: the file is loaded and
checked, every asset it names is loaded, its pipeline (if its passes differ) is set up.
Only then are the old scene's entities (and whatever the game spawned) replaced by the
new scene's, and what only the old one used is released. A file that fails keeps the
running scene: one log line and a banner line name the file and the problem.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import TYPE_CHECKING, Any

from engine.components import ReloadErrors
from engine.resources.usage import ResourceKeys, keys_in_use
from engine.scene import Scene
from engine.scene.assets import load_named_assets, named_keys
from engine.scene.runtime import require_camera

if TYPE_CHECKING:
    from engine.app import App

log = logging.getLogger(__name__)


class SceneSwitch:
    """The between-frames step that carries out the last ``load_scene`` asked for."""

    def __init__(self) -> None:
        self.pending: Path | None = None

    def request(self, path: Path) -> None:
        self.pending = Path(path)

    def __call__(self, app: App) -> None:
        if self.pending is None:
            return
        path, self.pending = self.pending, None

        def work() -> None:
            switch_scene(app, path)

        app.contain(f"loading scene {path}", work)


def switch_scene(app: App, path: Path) -> Scene:
    """Load ``path`` and make it the running scene (see the module); returns it."""
    if app.loader is None:
        raise RuntimeError("this game has no scene loader: it cannot switch scenes")
    new = app.loader.load(path)
    require_camera(new)
    old = app.scene
    among = keys_in_use(app.world) | named_keys(new)
    if old is not None:
        among |= ResourceKeys.listed(old.resources)
    load_named_assets(new, app.resources)
    pipeline = None
    if old is None or new.passes != old.passes:
        from engine.app import build_app_pipeline, setup_or_release

        pipeline = build_app_pipeline(new.passes, app.plugins)
        setup_or_release(pipeline, app.ctx, app.resources)
    # Nothing below fails for a checked scene: the world changes all at once.
    for entity in _scene_entities(app):
        app.world.delete_entity(entity)
    new.instantiate(app.world)
    if pipeline is not None:
        app.replace_pipeline(pipeline, set_up=True)
    app.set_scene(new)
    app.scene_switched(new)
    app.resources.sweep(keys_in_use(app.world) | ResourceKeys.listed(new.resources), among=among)
    app.notify(f"switched to scene {new.name!r} ({path})")
    return new


def _scene_entities(app: App) -> list[int]:
    """Every entity but the app's own (overlay state, error banners)."""
    own = set(app.own_entities())
    return [
        entity
        for entity in app.world.entities()
        if entity not in own and not _is_banner(app.world.components_for_entity(entity))
    ]


def _is_banner(components: tuple[Any, ...]) -> bool:
    return any(isinstance(c, ReloadErrors) for c in components)
