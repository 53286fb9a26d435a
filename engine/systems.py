"""Logic systems (esper processors): the engine's, and those plugins and games add.

Systems come from the ``tarn.systems`` entry-point group, the engine's own included
(``water_flow``): each entry is an ``esper.Processor`` subclass built with no arguments,
whose ``process(ctx)`` receives the :class:`~engine.gameplay.context.FrameContext` (which
also reads as the scene clock: ``ctx.time``, ``ctx.dt``). A system says its ``stage``
(:mod:`engine.gameplay.stages`; default ``update``), which systems of its stage it runs
``after`` or ``before`` (by entry-point name; only ties between installed systems count)
and a ``priority`` (higher first) for the rest; and ``requires``, the components (scene
table names or classes) a scene must hold for it to run: a system that declares none runs
only in scenes that list it under ``[scene] systems``. ``play`` runs them every frame,
``render`` once with the clock at ``--time``: a system that computes from ``ctx.time``
shows in a still exactly what a playing game shows at that time.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from importlib.metadata import EntryPoint
from typing import TYPE_CHECKING, Any

import esper

from engine import math3d
from engine.clock import SceneClock
from engine.components import Material, Water
from engine.entries import BrokenEntry, load_group
from engine.errors import PluginError, TarnError
from engine.gameplay.stages import STAGES, band_priority, stage_of_class
from engine.input_map import plugin_bindings
from engine.ordering import find_cycle, topological
from engine.world import World

if TYPE_CHECKING:
    from engine.resources.manager import ResourceManager

log = logging.getLogger(__name__)

SYSTEM_GROUP = "tarn.systems"
PLUGIN_FIRST = 10  # places in a stage before the installed systems: the engine's own
LAST = 9_000  # the place in a stage of the engine systems that close it

if TYPE_CHECKING:
    from engine.resources.manager import ResourceManager
    from engine.world import World


class WaterFlowSystem(esper.Processor):
    """Set each water material's texture matrix from the scene time, so it flows.

    A pure function of time (not an accumulator), so a still rendered at ``--time T``
    is the same frame a playing game shows at T.
    """

    requires = (Water,)

    def process(self, clock: SceneClock) -> None:
        for _, (water, material) in esper.get_components(Water, Material):
            material.texture_matrix = math3d.texture_matrix(
                water.repeat, water.flow_degrees_per_second * clock.time
            )


def _system_class(ep: EntryPoint, cls: Any) -> type[esper.Processor]:
    if not (isinstance(cls, type) and issubclass(cls, esper.Processor)):
        raise PluginError(f"{ep.value} is not an esper.Processor subclass")
    for attribute in ("after", "before"):
        names = getattr(cls, attribute, ())
        if isinstance(names, str) or not all(isinstance(n, str) for n in names):
            raise PluginError(f"{cls.__name__}.{attribute} must be a tuple of system names")
    if not isinstance(getattr(cls, "priority", 0), int):
        raise PluginError(f"{cls.__name__}.priority must be a whole number")
    stage_of_class(cls)
    try:
        plugin_bindings([cls])
    except TarnError as exc:
        raise PluginError(str(exc)) from None
    requires = getattr(cls, "requires", ())
    if isinstance(requires, str) or not all(isinstance(r, str | type) for r in requires):
        raise PluginError(f"{cls.__name__}.requires must be a tuple of component names")
    return cls


def find_systems() -> tuple[dict[str, type[esper.Processor]], dict[str, str], list[BrokenEntry]]:
    """Every usable system of the ``tarn.systems`` group, its plugin, and the broken ones."""
    return load_group(SYSTEM_GROUP, _system_class)


def discover_systems() -> dict[str, type[esper.Processor]]:
    """Every system class that loads (a broken one is left out with one warning)."""
    found, _owners, broken = find_systems()
    for entry in broken:
        log.warning("%s; it does not run", entry.message())
    return found


def order_systems(registry: Mapping[str, type[esper.Processor]]) -> list[str]:
    """System names in running order: by stage, then ``after``/``before`` ties within a
    stage, then priority, then name.

    A cycle of ties is an error naming the systems in it.
    """
    by_stage: dict[str, dict[str, type[esper.Processor]]] = {s: {} for s in STAGES}
    for name, cls in registry.items():
        by_stage[stage_of_class(cls)][name] = cls
    return [name for stage in STAGES for name in _order_stage(by_stage[stage])]


def _order_stage(registry: Mapping[str, type[esper.Processor]]) -> list[str]:
    names = sorted(registry, key=lambda n: (-int(getattr(registry[n], "priority", 0)), n))
    edges: dict[str, set[str]] = {n: set() for n in names}
    for name in names:
        cls = registry[name]
        for other in getattr(cls, "after", ()):
            if other in edges:
                edges[other].add(name)
        for other in getattr(cls, "before", ()):
            if other in edges:
                edges[name].add(other)
    cycle = find_cycle(edges)
    if cycle:
        raise TarnError("system ordering (after/before) forms a cycle: " + " -> ".join(cycle))
    return topological(names, edges)


def install_systems(
    world: World, registry: Mapping[str, type[esper.Processor]]
) -> list[tuple[str, esper.Processor]]:
    """Add one of each system to ``world`` in running order, skipping kinds it has.

    Each goes into its stage's band of esper priorities (esper runs higher first), after
    the engine's own systems of that stage. A system whose constructor fails is left out
    with a warning.
    """
    world.activate()
    installed: list[tuple[str, esper.Processor]] = []
    for name, processor, priority in _made(registry):
        if esper.get_processor(type(processor)) is not None:
            continue
        world.add_processor(processor, priority=priority)
        installed.append((name, processor))
    return installed


def _made(
    registry: Mapping[str, type[esper.Processor]],
) -> list[tuple[str, esper.Processor, int]]:
    """One of each system, made, with the esper priority of its place in its stage."""
    made: list[tuple[str, esper.Processor, int]] = []
    position = dict.fromkeys(STAGES, PLUGIN_FIRST)
    for name in order_systems(registry):
        cls = registry[name]
        stage = stage_of_class(cls)
        try:
            processor = cls()
        except Exception as exc:
            log.warning("system %r (%s) could not be made: %s; it does not run", name, cls, exc)
            continue
        made.append((name, processor, band_priority(stage, position[stage])))
        position[stage] += 1
    return made


def run_systems_once(
    world: World, systems: list[tuple[str, esper.Processor]], clock: SceneClock | Any
) -> None:
    """Run each system once (a still); one that raises is an error naming it."""
    world.activate()
    for name, processor in systems:
        try:
            processor.process(clock)
        except Exception as exc:
            first = str(exc).splitlines()[0] if str(exc) else ""
            raise TarnError(
                f"system {name!r} ({type(processor).__module__}.{type(processor).__name__}) "
                f"failed: {type(exc).__name__}" + (f": {first}" if first else "")
            ) from exc


def engine_systems(
    world: World, resources: Callable[[], ResourceManager]
) -> list[tuple[esper.Processor, int]]:
    """The engine's systems that need the world or its resources, with esper priorities.

    Models are turned into parts first (input stage), then things move (sway and model
    animation in the update), the follow camera trails what moved (late update), and the
    hierarchy is resolved last, after anything any system spawned, moved or deleted.
    (Entry-point systems are built with no arguments; these are not.)
    """
    from engine.animation import AnimationSystem
    from engine.follow_camera import FollowCameraSystem
    from engine.hierarchy import HierarchySystem
    from engine.model_cameras import ModelCameraSystem
    from engine.model_system import ModelSystem, SwaySystem
    from engine.morphing import MorphSystem
    from engine.physics.rigid import RigidBodySystem
    from engine.physics.systems import CharacterSystem, CollisionSystem
    from engine.skinning import SkinSystem

    models = ModelSystem(world, resources)
    return [
        (models, band_priority("input", 1)),
        # Physics closes the fixed step, after the game's fixed systems said where to go.
        (CharacterSystem(world, resources), band_priority("fixed_update", LAST)),
        (RigidBodySystem(world, resources), band_priority("fixed_update", LAST + 1)),
        (CollisionSystem(world, resources), band_priority("fixed_update", LAST + 2)),
        (SwaySystem(world), band_priority("update", 0)),
        (AnimationSystem(world, resources, models), band_priority("update", 0)),
        (SkinSystem(world, resources, models), band_priority("late_update", 0)),
        (MorphSystem(world, resources), band_priority("late_update", 0)),
        (FollowCameraSystem(world, resources), band_priority("late_update", LAST)),
        (HierarchySystem(world), band_priority("before_render", LAST)),
        (ModelCameraSystem(world), band_priority("before_render", LAST + 1)),
    ]


def engine_system_classes() -> tuple[type, ...]:
    """The classes of :func:`engine_systems` and the camera controller: always run."""
    from engine.animation import AnimationSystem
    from engine.camera_controller import FlyCameraController
    from engine.follow_camera import FollowCameraSystem
    from engine.hierarchy import HierarchySystem
    from engine.model_cameras import ModelCameraSystem
    from engine.model_system import ModelSystem, SwaySystem
    from engine.morphing import MorphSystem
    from engine.physics.rigid import RigidBodySystem
    from engine.physics.systems import CharacterSystem, CollisionSystem
    from engine.skinning import SkinSystem

    return (
        FlyCameraController,
        ModelSystem,
        CharacterSystem,
        RigidBodySystem,
        CollisionSystem,
        SwaySystem,
        AnimationSystem,
        SkinSystem,
        MorphSystem,
        FollowCameraSystem,
        HierarchySystem,
        ModelCameraSystem,
    )


def scene_systems(
    world: World,
    resources: Callable[[], ResourceManager],
    registry: Mapping[str, type[esper.Processor]] | None = None,
) -> list[tuple[esper.Processor, int]]:
    """Every system a played or rendered scene runs, made, with its esper priority.

    The engine's own (:func:`engine_systems`) at their priorities, and one of each
    installed ``tarn.systems`` entry (the water's flow, plugins'; ``registry`` None:
    discovered now) in its declared order, between the sway and the hierarchy. A system
    whose constructor fails is left out with a warning.
    """
    registry = discover_systems() if registry is None else registry
    made = engine_systems(world, resources)
    made += [(processor, priority) for _name, processor, priority in _made(registry)]
    return made


def install_scene_systems(
    world: World,
    resources: Callable[[], ResourceManager],
    registry: Mapping[str, type[esper.Processor]] | None = None,
) -> list[tuple[str, esper.Processor]]:
    """Add :func:`scene_systems` to ``world`` (kinds it has stay); in running order."""
    world.activate()
    installed: list[tuple[str, esper.Processor, int]] = []
    for processor, priority in scene_systems(world, resources, registry):
        if esper.get_processor(type(processor)) is None:
            world.add_processor(processor, priority)
            installed.append((type(processor).__name__, processor, priority))
    installed.sort(key=lambda item: -item[2])  # esper's running order: highest first
    return [(name, processor) for name, processor, _ in installed]
