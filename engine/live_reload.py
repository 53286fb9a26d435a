"""Live reload between frames: shader and asset hot reload, and scene hot reload.

Both are steps the app runs between two frames (``app.add_between_frames(step)``), with
the context current; the app contains whatever they raise (:mod:`engine.steps`). Each
keeps its errors in a :class:`~engine.components.ReloadErrors` component of its own, which
the red banner draws, and logs each outcome once (the reloaders do). The logic they drive
lives below the application: :class:`~engine.resources.hot_reload.HotReloader` and
:class:`~engine.scene.reload.SceneReloader`, neither of which knows the app.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Protocol

import moderngl

from engine.app import build_app_pipeline, setup_or_release
from engine.clock import SceneClock
from engine.components import Name, ReloadErrors
from engine.plugins import Plugins
from engine.render.frame import build_frame
from engine.render.pass_base import Phase, RenderPass, is_overlay
from engine.render.pipeline import Pipeline
from engine.render.target import OffscreenTarget
from engine.resources.hot_reload import PROGRAM, HotReloader
from engine.resources.manager import ResourceManager
from engine.resources.usage import ResourceKeys, keys_in_use
from engine.resources.watcher import DEFAULT_DEBOUNCE
from engine.scene.assets import load_named_assets, named_keys
from engine.scene.document import Scene
from engine.scene.loader import SceneLoader
from engine.scene.reload import SceneReloader
from engine.scene.runtime import pass_order, require_camera, warn_undrawn
from engine.world import World

PROBE_SIZE = (64, 36)


class Host(Protocol):
    """What a between-frames step uses of the app (tests stand in for it)."""

    world: World

    @property
    def clock(self) -> SceneClock: ...

    @property
    def ctx(self) -> moderngl.Context: ...

    @property
    def resources(self) -> ResourceManager: ...

    @property
    def pipeline(self) -> Pipeline: ...

    def notify(self, message: str) -> None: ...

    def replace_pipeline(self, pipeline: Pipeline, set_up: bool = False) -> None: ...


class HotReloadStep:
    """Poll a :class:`HotReloader` between frames and publish its errors for the banner.

    Add it with ``app.add_between_frames(HotReloadStep())``; it binds to the app's resource
    manager on its first call, when the window and context exist. After a program swap it
    draws one small probe frame offscreen, so a program that compiles but breaks drawing
    is swapped back before the frame the player sees. The errors go into a
    :class:`ReloadErrors` component on an entity of its own, which the banner pass reads.
    """

    def __init__(self, debounce: float = DEFAULT_DEBOUNCE) -> None:
        self.debounce = debounce
        self.reloader: HotReloader | None = None
        self._entity: int | None = None
        self._shown: tuple[str, ...] = ()
        self._roots: list[str] = []

    def __call__(self, app: Host) -> None:
        if self.reloader is None:
            self._bind(app)
        assert self.reloader is not None
        reloads = self.reloader.poll()
        if not reloads:
            return
        if any(r.ok and r.resource.startswith(f"{PROGRAM}:") for r in reloads):
            self._probe(app)
        # The reloader has logged each outcome once; the step only updates the banner.
        self._publish(app)

    def close(self) -> None:
        if self.reloader is not None:
            self.reloader.close()

    def _bind(self, app: Host) -> None:
        resources = app.resources
        self.reloader = HotReloader(resources, debounce=self.debounce)
        roots: Iterable[Path] = [*resources.shader_roots, *resources.assets.roots]
        self._roots = sorted((str(r) + os.sep for r in roots), key=len, reverse=True)
        self._entity = app.world.create_entity(Name("hot-reload-errors"), ReloadErrors())
        folders = ", ".join(str(root) for root in resources.shader_roots)
        app.notify(f"hot reload on: watching the shaders in {folders} and the assets loaded")

    def _probe(self, app: Host) -> None:
        """Draw the scene once, small and offscreen, with whatever was just swapped in."""
        assert self.reloader is not None
        target = OffscreenTarget(app.ctx, PROBE_SIZE)
        try:

            def draw() -> None:
                framebuffer = target.framebuffer
                framebuffer.use()
                framebuffer.viewport = (0, 0, *PROBE_SIZE)
                framebuffer.depth_mask = True
                framebuffer.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
                frame = build_frame(
                    app.world, app.ctx, app.resources, framebuffer, PROBE_SIZE, app.clock.time
                )
                # The scene passes only: overlays would rebuild their glyph atlas at the
                # probe's tiny size, and offscreen passes (reflections, probes) would remake
                # their targets at it and step the probes' schedules; without them the
                # water falls back to its cube map for this frame, as it does whenever a
                # reflection is missing. A filtered frame leaves the F3 timings alone.
                app.pipeline.render(frame, include=_checked_by_the_probe)

            self.reloader.run_frame(draw)
        finally:
            target.release()

    def _publish(self, app: Host) -> None:
        assert self.reloader is not None and self._entity is not None
        errors = self.reloader.errors
        shown = tuple(self._short(errors[key].message) for key in sorted(errors))
        if shown == self._shown:
            return
        self._shown = shown
        component = app.world.component(self._entity, ReloadErrors)
        component.messages = list(dict.fromkeys(shown))  # one mistake, several programs
        component.revision += 1

    def _short(self, message: str) -> str:
        """Paths relative to the shader and asset roots: what fits on a banner line."""
        for root in self._roots:
            message = message.replace(root, "")
        return message


class SceneReloadStep:
    """The app's between-frames step for scene hot reload.

    Add it with ``app.add_between_frames(SceneReloadStep(scene, loader))`` after the app
    was made for ``scene``'s world. A new scene's resources are loaded and its pipeline
    built before anything changes, so a missing or broken asset keeps the old scene too.
    Every asset the new scene names is loaded then, not only those under ``[resources]``.
    ``plugins`` gives the passes a new pass order may name (None: the app's). After a
    good reload, entities the new pass order leaves undrawn are warned about, once each.
    """

    def __init__(
        self,
        scene: Scene,
        loader: SceneLoader,
        debounce: float = DEFAULT_DEBOUNCE,
        plugins: Plugins | None = None,
        said: set[str] | None = None,
    ) -> None:
        self.scene = scene
        self.loader = loader
        self.debounce = debounce
        self.plugins = plugins
        self.said: set[str] = set() if said is None else said  # undrawn warnings given
        self.reloader: SceneReloader | None = None
        self._entity: int | None = None
        self._pipeline: Pipeline | None = None
        self._sweep_among = ResourceKeys()  # what a reload may release: see _release_unused

    def __call__(self, app: Host) -> None:
        if self.reloader is None:
            self.reloader = SceneReloader(self.scene, self.loader, app.world, self.debounce)
            self._entity = app.world.create_entity(Name("scene-reload-errors"), ReloadErrors())
            app.notify(f"scene hot reload on: watching {self.scene.path}")
        result = self.reloader.poll(check=lambda new: self._prepare(app, new))
        if result is None:
            return
        error = result.error
        # The reloader has logged the outcome (once); here it goes on the banner.
        if result.ok:
            pipeline, self._pipeline = self._pipeline, None
            if result.passes_changed and pipeline is not None:
                app.replace_pipeline(pipeline, set_up=True)
            elif pipeline is not None:
                pipeline.release()
            set_scene = getattr(app, "set_scene", None)  # bindings, systems, fixed step
            if set_scene is not None:
                set_scene(self.reloader.scene)
            self._warn_undrawn(app)
        elif self._pipeline is not None:  # prepared for a scene that was then refused
            self._pipeline.release()
            self._pipeline = None
        self._release_unused(app)
        self._publish(app, error)

    def follow(self, scene: Scene) -> None:
        """Watch ``scene``'s file from now on (the game switched to it)."""
        self.scene = scene
        if self.reloader is not None:
            self.reloader = SceneReloader(scene, self.loader, self.reloader.world, self.debounce)

    def _plugins(self, app: Host) -> Plugins | None:
        return self.plugins or getattr(app, "plugins", None)

    def _prepare(self, app: Host, new: Scene) -> None:
        """Everything that can fail, before the world changes: resources, pipeline."""
        require_camera(new)  # a save without a camera would leave nothing to draw from
        assert self.reloader is not None
        # What the running scene uses and what the new one will load: after the reload,
        # whichever of these the world no longer names is released.
        old = self.reloader.scene
        self._sweep_among = keys_in_use(app.world) | ResourceKeys.listed(old.resources)
        self._sweep_among |= named_keys(new)
        # Every asset the new scene names, not only its [resources]: one that exists but
        # does not load (over the decode budget, truncated, mismatched sky faces, a bad
        # heightmap or model) refuses the save here, instead of failing inside a frame.
        load_named_assets(new, app.resources)
        self._pipeline = None
        if new.passes != self.reloader.scene.passes:
            # The app's order: scene passes, then overlays.
            pipeline = build_app_pipeline(new.passes, self._plugins(app))
            # Set up now, before the world changes: a broken shader or a plugin pass whose
            # setup fails rejects the whole save, and the next save tries again.
            setup_or_release(pipeline, app.ctx, app.resources)
            self._pipeline = pipeline

    def _release_unused(self, app: Host) -> None:
        """Release the meshes, textures and cube maps the old (or a refused) scene loaded
        and the running one does not use; resources a pass made for itself stay."""
        assert self.reloader is not None
        among, self._sweep_among = self._sweep_among, ResourceKeys()
        if among:
            keep = keys_in_use(app.world) | ResourceKeys.listed(self.reloader.scene.resources)
            app.resources.sweep(keep, among=among)

    def _warn_undrawn(self, app: Host) -> None:
        plugins = self._plugins(app)
        if plugins is None or self.reloader is None:
            return
        scene = self.reloader.scene
        order: Sequence[str] = pass_order(scene, plugins.passes)
        warn_undrawn(scene, order, plugins.passes, self.said)

    def _publish(self, app: Host, error: str | None) -> None:
        if self._entity is None:
            return
        component = app.world.component(self._entity, ReloadErrors)
        messages = [] if error is None else error.splitlines()
        if component.messages != messages:
            component.messages = messages
            component.revision += 1


def _checked_by_the_probe(render_pass: RenderPass) -> bool:
    """The passes the after-swap probe frame draws: the scene's own, on screen."""
    return not is_overlay(render_pass) and render_pass.phase is not Phase.OFFSCREEN
