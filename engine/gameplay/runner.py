"""Run a world's systems for one frame: stage by stage, each system contained on its own.

The world keeps its processors in priority order and the stages are priority bands
(:mod:`engine.gameplay.stages`), so that list is the frame's order. Each system gets
the frame context; the ``fixed_update`` stage runs as many fixed steps as scene time
owes it; commands are applied after every stage; a system that raises is reported by
``contain`` and the others still run. A system that declares ``requires`` runs only
while the world holds one of those components (``requires = ()``: in every scene), and
one that declares nothing runs only when the scene lists it (``[scene] systems``); the
engine's own always run.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Collection, Iterable
from typing import Any

import esper

from engine.entries import entry_owner
from engine.errors import TarnError
from engine.gameplay.context import FrameContext
from engine.gameplay.stages import STAGES, stage_of_priority
from engine.scene.schema import Schema
from engine.world import World

SYSTEM_GROUP = "tarn.systems"  # engine.systems.SYSTEM_GROUP (that module imports this one)

log = logging.getLogger(__name__)

Contain = Callable[[str, Callable[[], None]], None]
MAX_FIXED_STEPS = 8  # a long stall runs at most this many fixed steps, then drops the rest


def _run_plain(label: str, work: Callable[[], None]) -> None:
    work()


def fail_naming(label: str, work: Callable[[], None]) -> None:
    """Run a system where nothing can play on (a still): what it raises becomes an error
    naming it."""
    try:
        work()
    except TarnError:
        raise
    except Exception as exc:
        first = str(exc).splitlines()[0] if str(exc) else ""
        raise TarnError(
            f"{label} failed: {type(exc).__name__}" + (f": {first}" if first else "")
        ) from exc


class SystemRunner:
    """The frame's update for one world.

    ``names`` maps a processor's class to its entry-point name (the scene lists systems
    by it); ``listed`` is the scene's ``[scene] systems``; ``engine_owned`` are classes
    that run whatever the scene says (the engine's own systems and controllers).
    """

    def __init__(
        self,
        world: World,
        names: dict[type, str] | None = None,
        listed: Collection[str] = (),
        engine_owned: Iterable[type] = (),
        schema: Schema | None = None,
    ) -> None:
        self.world = world
        self.schema = schema
        self.names = dict(names or {})
        self.listed = set(listed)
        self.engine_owned = set(engine_owned)
        self._accumulator = 0.0
        self._said: set[str] = set()
        self.switched_off: set[type] = set()  # plugins' systems that raised, until reset
        self._labels: dict[type, str] = {}
        self._required: dict[type, list[type]] = {}  # a system's requires, as classes

    def processors(self) -> list[esper.Processor]:
        """The world's processors, in running (priority) order."""
        return self.world.processors()

    def reset(self, listed: Collection[str]) -> None:
        """A new or reloaded scene: its list of systems, and every plugin system that was
        switched off gets another try."""
        self.listed = set(listed)
        self.switched_off.clear()

    def runs(self, processor: esper.Processor) -> bool:
        """Whether this system runs in this scene now (see the module's rules)."""
        cls = type(processor)
        if cls in self.engine_owned:
            return True
        if cls in self.switched_off:
            return False
        name = self.names.get(cls, cls.__name__)
        if name in self.listed:
            return True
        requires = getattr(cls, "requires", None)
        if requires is None:
            if cls not in self.names:
                return True  # added to the world by hand: the caller wants it
            self._say_once(
                name,
                f"system {name!r} declares no requires and the scene does not list it "
                "([scene] systems): it does not run in this scene",
            )
            return False
        classes = self._required.get(cls)
        if classes is None:  # resolved once a class: the schema does not change in play
            classes = self._required[cls] = self._classes(cls, requires)
        return not requires or any(self.world.component_list(c) for c in classes)

    def _classes(self, cls: type, requires: Iterable[Any]) -> list[type]:
        """``requires`` as component classes: scene table names go through the schema."""
        found: list[type] = []
        for item in requires:
            if isinstance(item, type):
                found.append(item)
                continue
            spec = self.schema.get(str(item)) if self.schema is not None else None
            if spec is None:
                self._say_once(
                    f"{cls.__name__}.requires.{item}",
                    f"{cls.__name__}.requires names {item!r}, which is no component here",
                )
                continue
            found.append(spec.cls)
        return found

    def run(self, ctx: FrameContext, contain: Contain = _run_plain) -> None:
        """One frame's stages over ``ctx``; commands applied after each."""
        self.world.activate()
        esper.clear_dead_entities()
        by_stage: dict[str, list[esper.Processor]] = {s: [] for s in STAGES}
        for processor in self.processors():
            if self.runs(processor):
                by_stage[stage_of_priority(int(getattr(processor, "priority", 0)))].append(
                    processor
                )
        for stage in STAGES:
            systems = by_stage[stage]
            if stage == "fixed_update":
                self._fixed(ctx, systems, contain)
            else:
                self._stage(ctx, systems, contain)
            ctx.commands.apply()
        ctx.system = None

    def _stage(self, ctx: FrameContext, systems: list[esper.Processor], contain: Contain) -> None:
        for processor in systems:
            cls = type(processor)
            if cls in self.switched_off:
                continue  # raised earlier in this frame's fixed steps
            name = self.names.get(cls, cls.__name__)
            ctx.system = name
            if cls in self.names and cls not in self.engine_owned:
                contain(self._plugin_label(cls, name), self._guarded(processor, ctx))
            else:
                contain(f"system {cls.__name__}", _bound(processor, ctx))

    def _plugin_label(self, cls: type, name: str) -> str:
        """``system 'name' (plugin P)``, looked up once a class: reading the installed
        distributions' entry points costs milliseconds, far too much for every frame."""
        label = self._labels.get(cls)
        if label is None:
            owner = entry_owner(SYSTEM_GROUP, name, cls)
            where = f"plugin {owner}" if owner else f"module {cls.__module__}"
            label = self._labels[cls] = f"system {name!r} ({where})"
        return label

    def _guarded(self, processor: Any, ctx: FrameContext) -> Callable[[], None]:
        """A plugin's system: one that raises is switched off (one log line and a banner
        line naming it and its plugin) until the scene is loaded again."""

        def run() -> None:
            try:
                processor.process(ctx)
            except Exception:
                self.switched_off.add(type(processor))
                log.info("%s is switched off until the scene loads again", type(processor).__name__)
                raise

        return run

    def _fixed(self, ctx: FrameContext, systems: list[esper.Processor], contain: Contain) -> None:
        """Fixed steps owed by this frame's scene time (none while paused)."""
        step = ctx.fixed_timestep
        if not systems or not step:
            if systems:
                ctx._step_dt = None
                self._stage(ctx, systems, contain)  # no fixed step: once, with the frame's dt
            return
        self._accumulator += ctx.clock.dt
        steps = 0
        while self._accumulator >= step - 1e-12 and steps < MAX_FIXED_STEPS:
            self._accumulator -= step
            steps += 1
            ctx._step_dt = step
            self._stage(ctx, systems, contain)
            ctx.commands.apply()
        if steps == MAX_FIXED_STEPS:
            self._accumulator = min(self._accumulator, step)
        ctx._step_dt = None

    def _say_once(self, key: str, message: str) -> None:
        if key not in self._said:
            self._said.add(key)
            log.info("%s", message)


def _bound(processor: Any, ctx: FrameContext) -> Callable[[], None]:
    def run() -> None:
        processor.process(ctx)

    return run
