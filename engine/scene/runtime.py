"""What a running game does with a loaded scene: its pipeline, its resources up front,
and a warning for every entity its pass order would silently leave undrawn."""

from __future__ import annotations

import logging
from collections.abc import Collection, Mapping, Sequence

from engine.components import PassMarker, PassSettings
from engine.errors import PipelineError, SceneError
from engine.render.pass_base import RenderPass, is_overlay
from engine.render.pipeline import Pipeline, discover_passes, resolve_order
from engine.resources.manager import ResourceManager
from engine.scene.document import Scene

log = logging.getLogger(__name__)


def pass_order(scene: Scene, registry: Mapping[str, type[RenderPass]] | None = None) -> list[str]:
    """The scene's pass order, checked against the passes' own after/before constraints."""
    registry = discover_passes() if registry is None else registry
    try:
        return resolve_order(scene.passes, registry)
    except PipelineError as exc:
        where = scene.path or scene.name
        raise SceneError(f"{where}: scene.passes: {exc}") from None


def build_pipeline(
    scene: Scene, registry: Mapping[str, type[RenderPass]] | None = None, overlays: bool = False
) -> Pipeline:
    """A pipeline running the scene's passes (plugins included), in drawing order; with
    ``overlays`` the window's overlay passes too."""
    registry = discover_passes() if registry is None else registry
    return Pipeline.build(pass_order(scene, registry), registry, overlays=overlays)


MAX_NAMED = 8  # entities a warning names before it counts the rest


def undrawn_warnings(
    scene: Scene, order: Collection[str], registry: Mapping[str, type[RenderPass]]
) -> list[str]:
    """One line per installed pass that would draw some of the scene's entities but is
    not in ``order``, naming those entities (the pass order silently drops them else).

    A pass would draw an entity that has every component in its ``query`` (and, for a
    mesh pass, its ``marker``, or no marker at all for the lit pass). A ``pass_settings``
    entity is named when the pass it configures is left out.
    """
    missing: dict[str, list[str]] = {}
    scene_passes = {n: c for n, c in registry.items() if not is_overlay(c)}
    for definition in scene.entities:
        kinds = {scene.schema[key].cls for key in definition.components}
        drawers = [n for n, cls in scene_passes.items() if _draws(cls, kinds)]
        if drawers and not any(n in order for n in drawers):
            missing.setdefault(" or ".join(repr(n) for n in drawers), []).append(definition.name)
        model = definition.components.get("model")
        if isinstance(model, dict) and model.get("shading") == "pbr" and "pbr" not in order:
            # its parts get their marker when the file loads; the scene file says it now
            missing.setdefault(repr("pbr"), []).append(definition.name)
        settings = definition.components.get("pass_settings")
        if settings is not None and settings["pass"] not in order:
            missing.setdefault(repr(settings["pass"]), []).append(definition.name)
    lines = []
    where = scene.path or scene.name
    listed = ", ".join(order)
    for passes, names in missing.items():
        shown = ", ".join(repr(n) for n in names[:MAX_NAMED])
        if len(names) > MAX_NAMED:
            shown += f" and {len(names) - MAX_NAMED} more"
        noun = "entity" if len(names) == 1 else f"{len(names)} entities"
        lines.append(
            f"{where}: {noun} ({shown}) will not be drawn: the pass {passes} that draws "
            f"them is not in the scene's passes ({listed}); add it to [scene] passes"
        )
    return lines


def _draws(cls: type[RenderPass], kinds: set[type]) -> bool:
    """Would a pass of class ``cls`` draw an entity made of component types ``kinds``?"""
    query = set(getattr(cls, "query", ()))
    if not query or PassSettings in query or not query <= kinds:
        return False
    if not hasattr(cls, "marker"):
        return True
    marker = cls.marker
    markers = {k for k in kinds if issubclass(k, PassMarker)}
    return marker in markers if marker is not None else not markers


def warn_undrawn(
    scene: Scene,
    order: Sequence[str],
    registry: Mapping[str, type[RenderPass]],
    said: set[str] | None = None,
) -> list[str]:
    """Log :func:`undrawn_warnings` once each: ``said`` remembers what was said already
    (a scene reload keeps it, so a save that changes nothing says nothing again)."""
    said = set() if said is None else said
    lines = [line for line in undrawn_warnings(scene, order, registry) if line not in said]
    for line in lines:
        log.warning("%s", line)
    said.update(lines)
    return lines


def require_camera(scene: Scene, camera_given: bool = False) -> None:
    """A scene to play or render must show something: entities, and an active camera.

    ``camera_given``: the caller supplies the view itself (command-line camera options),
    so a scene without a camera is fine. The error names the file.
    """
    where = scene.path or scene.name
    if not scene.entities:
        raise SceneError(
            f"{where}: the scene has no entities, so there is nothing to show "
            "(add [[entities]] blocks: a camera, a sky, ...)"
        )
    if camera_given:
        return
    if not any(d.components.get("camera", {}).get("active", False) for d in scene.entities):
        raise SceneError(
            f"{where}: no entity has an active camera, so there is no view to draw from "
            '(add one: [[entities]] name = "camera" camera = { position = [0.0, 10.0, 0.0] })'
        )


def preload(scene: Scene, resources: ResourceManager) -> None:
    """Load the scene's listed resources now, so the first frame does not stall on them."""
    listed = scene.resources
    for name in listed.textures:
        resources.texture(name)
    for name in listed.cubemaps:
        resources.cubemap(name)
    for name in listed.heightmaps:
        resources.heightmap(name)
    for name in listed.shaders:
        resources.program(name)
    for name in listed.models:
        resources.model(name)
    log.debug(
        "preloaded %d textures, %d cube maps, %d heightmaps, %d programs, %d models for %s",
        len(listed.textures),
        len(listed.cubemaps),
        len(listed.heightmaps),
        len(listed.shaders),
        len(listed.models),
        scene.name,
    )
