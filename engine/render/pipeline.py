"""The render pipeline: pass discovery, ordering by phase, drawing, timing, toggling."""

from __future__ import annotations

import difflib
import logging
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from importlib.metadata import EntryPoint
from itertools import groupby
from typing import Any, TypeVar

import moderngl

from engine.components import Name, ReloadErrors
from engine.entries import BrokenEntry, entry_owner, load_group
from engine.errors import PipelineError, TarnError
from engine.ordering import find_cycle, topological
from engine.render.binding import DrawCall
from engine.render.debug_views import NO_SKY
from engine.render.frame import Frame, FrameCounters
from engine.render.gpu_timer import GpuTimer, time_query
from engine.render.pass_base import Phase, RenderPass, is_overlay
from engine.render.prepared import PreparedPass
from engine.resources.manager import ResourceManager

log = logging.getLogger(__name__)
R = TypeVar("R")

ENTRY_POINT_GROUP = "tarn.render_passes"
BANNER_ENTITY = "render-pass-errors"  # the Name of the entity whose banner lines say why


def _pass_class(ep: EntryPoint, cls: Any) -> type[RenderPass]:
    if not (isinstance(cls, type) and issubclass(cls, RenderPass)):
        raise PipelineError(f"{ep.value} is not a RenderPass class")
    if cls.name != ep.name:
        raise PipelineError(f"loads a pass named {cls.name!r}; the entry point's name must match")
    return cls


def find_passes() -> tuple[dict[str, type[RenderPass]], dict[str, str], list[BrokenEntry]]:
    """Every usable pass of the ``tarn.render_passes`` group, its plugin, the broken ones."""
    return load_group(ENTRY_POINT_GROUP, _pass_class)


def discover_passes() -> dict[str, type[RenderPass]]:
    """Every pass class that loads from the ``tarn.render_passes`` entry-point group.

    A broken plugin never takes the engine down: its pass is left out with a warning
    naming the plugin and entry point, and only a pipeline that asks for it fails.
    """
    found, _owners, broken = find_passes()
    for entry in broken:
        if entry.shadowed:  # the name is the engine's pass (or an earlier plugin's)
            log.warning("%s", entry.message())
        else:
            message, name = entry.message(), entry.name
            log.warning("%s; scenes that use the pass %r will not load", message, name)
    return found


def _suggest(name: str, known: Iterable[str]) -> str:
    close = difflib.get_close_matches(name, list(known), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def resolve_order(
    names: Sequence[str] | None, registry: Mapping[str, type[RenderPass]]
) -> list[str]:
    """Validate a choice of passes and put them in drawing order.

    The order is by phase; inside a phase, by the passes' ``after``/``before`` ties, then
    by the order given (``names``) or the registry's order (``names`` None: every pass).
    Ties bind only passes that are both present. Errors name the passes involved:
    unknown names (with a suggestion), duplicates, a tie that points across phases the
    wrong way, cycles, and a given order that breaks a tie inside one phase.
    """
    chosen = list(registry) if names is None else list(names)
    seen: set[str] = set()
    for name in chosen:
        if name not in registry:
            known = ", ".join(sorted(registry))
            raise PipelineError(
                f"unknown render pass {name!r}{_suggest(name, registry)}; known passes: {known}"
            )
        if name in seen:
            raise PipelineError(f"render pass {name!r} appears twice in the pass order")
        seen.add(name)

    phase = {name: registry[name].phase for name in chosen}
    edges: dict[str, set[str]] = {n: set() for n in chosen}  # edge a -> b: a before b
    for name in chosen:
        cls = registry[name]
        ties = [(other, name) for other in cls.after] + [(name, other) for other in cls.before]
        for first, second in ties:
            if first not in edges or second not in edges:
                continue
            if phase[first] == phase[second]:
                edges[first].add(second)
            elif phase[first] > phase[second]:
                raise PipelineError(
                    f"render pass {name!r} asks for {first!r} before {second!r}, but "
                    f"{first!r} draws in the {phase[first].label} phase, after "
                    f"{second!r}'s {phase[second].label} phase"
                )
    cycle = find_cycle(edges)
    if cycle:
        raise PipelineError("render pass constraints form a cycle: " + " -> ".join(cycle))

    if names is not None:
        position = {n: i for i, n in enumerate(chosen)}
        for a, successors in edges.items():
            for b in successors:
                if position[a] > position[b]:
                    raise PipelineError(
                        f"pass order puts {b!r} before {a!r}, but {a!r} must come first "
                        f"(declared by {b!r}.after or {a!r}.before)"
                    )
    ordered = topological(chosen, edges)
    return sorted(ordered, key=lambda n: phase[n])  # stable: ties keep their order


@dataclass
class PassTiming:
    cpu_ms: float = 0.0
    gpu_ms: float = 0.0


class Pipeline:
    """Runs its passes in phase order; each can be switched off and on at run time.

    This is the one place passes are assembled (:meth:`build`), set up, prepared and
    drawn, so the app, a still, a hot-reload probe and a reloaded scene all draw alike.
    """

    def __init__(self, passes: Sequence[RenderPass]) -> None:
        names = [p.name for p in passes]
        registry = {p.name: type(p) for p in passes}
        if len(set(names)) != len(names):
            dup = next(n for n in names if names.count(n) > 1)
            raise PipelineError(f"render pass {dup!r} appears twice in the pass order")
        order = resolve_order(names, registry)
        by_name = {p.name: p for p in passes}
        self.passes = [by_name[name] for name in order]
        self.timings: dict[str, PassTiming] = {p.name: PassTiming() for p in passes}
        self.counters = FrameCounters()  # what the last frame drawn through it submitted
        # A plugin's pass that raised while drawing: switched off, and why (its banner line)
        self.failed: dict[str, str] = {}
        # False (a still): such a failure is a PipelineError naming the pass and plugin
        self.contain_failures = True
        self._by_name = by_name
        self.measure_gpu = False
        self._query_pool: list[GpuTimer] = []
        self._issued: list[tuple[str, GpuTimer]] = []
        self._ctx: moderngl.Context | None = None

    @classmethod
    def from_names(
        cls,
        names: Sequence[str] | None = None,
        registry: Mapping[str, type[RenderPass]] | None = None,
    ) -> Pipeline:
        """Build from pass names, looked up among the entry-point plugins by default."""
        registry = discover_passes() if registry is None else registry
        order = resolve_order(names, registry)
        return cls([registry[name]() for name in order])

    @classmethod
    def build(
        cls,
        names: Sequence[str] | None = None,
        registry: Mapping[str, type[RenderPass]] | None = None,
        overlays: bool = False,
    ) -> Pipeline:
        """The named scene passes (None: every registered one), plus, with ``overlays``,
        every registered overlay pass (help, stats, error banner): what a window draws."""
        registry = discover_passes() if registry is None else registry
        chosen = list(registry) if names is None else list(names)
        if names is None:
            chosen = [n for n in chosen if not is_overlay(registry[n])]
            chosen = resolve_order(None, {n: registry[n] for n in chosen})
        if overlays:
            extra = {n: c for n, c in registry.items() if is_overlay(c) and n not in chosen}
            chosen += resolve_order(None, extra)  # their own ties decide their order
        return cls.from_names(chosen, registry)

    @property
    def names(self) -> list[str]:
        return [p.name for p in self.passes]

    def get(self, name: str) -> RenderPass:
        for render_pass in self.passes:
            if render_pass.name == name:
                return render_pass
        raise PipelineError(f"no pass {name!r} in the pipeline{_suggest(name, self.names)}")

    def set_enabled(self, name: str, enabled: bool) -> None:
        self.get(name).enabled = enabled

    def only(self, names: Iterable[str]) -> None:
        """Enable exactly the named passes (validated), keeping the pipeline order."""
        wanted = set(names)
        for name in wanted:
            self.get(name)
        for render_pass in self.passes:
            render_pass.enabled = render_pass.name in wanted

    def setup(self, ctx: moderngl.Context, resources: ResourceManager) -> None:
        """Set every pass up; if one fails, release what was made and raise PipelineError.

        A plugin's pass may raise anything from its setup; nothing it or an earlier pass
        made may leak, and the caller keeps drawing with whatever it had.
        """
        self._ctx = ctx
        current: RenderPass | None = None
        try:
            for render_pass in self.passes:
                current = render_pass
                render_pass.setup(ctx, resources)
        except PipelineError:
            self.release()
            raise
        except TarnError as exc:  # a shader's file:line, a missing texture: said as it is
            self.release()
            raise PipelineError(str(exc)) from exc
        except Exception as exc:
            self.release()
            assert current is not None
            if _is_engine_pass(type(current)):
                first = str(exc).splitlines()[0] if str(exc) else ""
                raise PipelineError(
                    f"render pass {current.name!r} failed to set up: {type(exc).__name__}"
                    + (f": {first}" if first else "")
                ) from exc
            raise PipelineError(_failure(current, "failed to set up", exc)) from exc

    def render(
        self,
        frame: Frame,
        include: Callable[[RenderPass], bool] | None = None,
        phases: frozenset[Phase] | None = None,
    ) -> None:
        """Prepare every enabled pass, then draw them phase by phase.

        ``include`` picks passes and ``phases`` the phases drawn, for a frame that is not
        the player's (a hot-reload probe draws the scene passes only; a reflection draws
        the opaque and background phases); such a frame leaves timings and counters alone.
        Passes of the offscreen phase draw first, before any other pass prepares: they
        draw other views of the scene (``frame.render_view``) into their own targets.
        A prepared pass's draws go to their own phase (a lit pass's translucent batches
        join the transparent phase). The transparent phase merges the draws of every pass
        and draws them farthest first, so a glass cube over a lake blends right whichever
        pass owns each. A pass's CPU time is its prepare plus its drawing; GPU time comes
        from time queries read at the start of the next frame, so reading them never
        stalls the frame that issued them.
        """
        timed = include is None and phases is None
        if timed:
            self.collect_gpu_timings()
        active = [p for p in self.passes if p.enabled and (include is None or include(p))]
        if frame.debug_view in NO_SKY:  # a debug view reads better on a plain background
            active = [p for p in active if p.phase is not Phase.BACKGROUND]
        if phases is not None:
            active = [p for p in active if p.phase in phases or isinstance(p, PreparedPass)]
        cpu: dict[str, float] = {p.name: 0.0 for p in active}
        frame.draw_view = self._draw_view
        offscreen = [p for p in active if p.phase is Phase.OFFSCREEN]
        for render_pass in offscreen:
            self._timed(frame, render_pass.name, cpu, timed, _prepared_render(render_pass))
        if offscreen:  # other views bound their own targets and state: back to this one
            frame.target.use()
            frame.target.viewport = (0, 0, *frame.viewport)
            if frame.gl_state is not None:
                frame.gl_state.forget()
        active = [p for p in active if p.phase is not Phase.OFFSCREEN]
        prepared: dict[str, dict[Phase, list[DrawCall]]] = {}
        for render_pass in active:
            start = time.perf_counter()
            made = self._contained(frame, render_pass.name, _preparer(render_pass, phases))
            if made is not None:
                prepared[render_pass.name] = made
            cpu[render_pass.name] += time.perf_counter() - start
        active = [p for p in active if p.enabled]  # less any that just failed
        drawing = {p.phase for p in active if p.name not in prepared}
        drawing.update(phase for by_phase in prepared.values() for phase in by_phase)
        try:
            for phase in sorted(drawing):
                if phase is Phase.TRANSPARENT:
                    self._draw_sorted(frame, active, prepared, cpu, timed)
                    continue
                for render_pass in active:
                    calls = prepared.get(render_pass.name, {}).pop(phase, None)
                    if calls:
                        self._timed(frame, render_pass.name, cpu, timed, _submitter(calls))
                    elif render_pass.name not in prepared and render_pass.phase is phase:
                        self._timed(frame, render_pass.name, cpu, timed, render_pass.render)
        except BaseException:
            for by_phase in prepared.values():
                for calls in by_phase.values():
                    for call in calls:
                        call.forget()  # prepared, never drawn: their uniform caches lie
            raise
        finally:
            if frame.gl_state is not None:
                frame.gl_state.restore_default()  # code after the frame expects plain GL
        if timed:
            self._forget_recovered(frame, cpu)
            for render_pass in self.passes:
                timing = self.timings[render_pass.name]
                timing.cpu_ms = cpu.get(render_pass.name, 0.0) * 1000.0
                if render_pass.name not in cpu:
                    timing.gpu_ms = 0.0
            self.counters = frame.counters

    def _draw_view(self, view: Frame, phases: frozenset[Phase]) -> None:
        """Draw another view of the scene: the scene's passes of ``phases`` only."""
        view.target.use()
        view.target.viewport = (0, 0, *view.viewport)
        self.render(
            view,
            include=lambda p: not is_overlay(p) and p.phase is not Phase.OFFSCREEN,
            phases=phases,
        )

    def _draw_sorted(
        self,
        frame: Frame,
        active: list[RenderPass],
        prepared: dict[str, dict[Phase, list[DrawCall]]],
        cpu: dict[str, float],
        timed: bool,
    ) -> None:
        """The transparent phase: every pass's prepared draws merged, farthest first, in
        runs per pass; then passes of the phase that draw themselves, in order."""
        calls: list[tuple[float, int, str, DrawCall]] = []
        for render_pass in active:
            for call in prepared.get(render_pass.name, {}).pop(Phase.TRANSPARENT, []):
                calls.append((call.depth, len(calls), render_pass.name, call))
        calls.sort(key=lambda item: (-item[0], item[1]))
        done = 0
        try:
            for name, run in groupby(calls, key=lambda item: item[2]):
                batch = [item[3] for item in run]
                self._timed(frame, name, cpu, timed, _submitter(batch))
                done += len(batch)
        except BaseException:
            for _, _, _, call in calls[done:]:
                call.forget()
            raise
        for render_pass in active:
            if render_pass.name not in prepared and render_pass.phase is Phase.TRANSPARENT:
                self._timed(frame, render_pass.name, cpu, timed, render_pass.render)

    def _timed(
        self,
        frame: Frame,
        name: str,
        cpu: dict[str, float],
        timed: bool,
        draw: Callable[[Frame], None],
    ) -> None:
        start = time.perf_counter()
        if timed and self.measure_gpu:
            index = len(self._issued)
            if index == len(self._query_pool):
                self._query_pool.append(time_query(frame.ctx))
            query = self._query_pool[index]
            self._issued.append((name, query))
            with query:
                self._contained(frame, name, draw)
        else:
            self._contained(frame, name, draw)
        cpu[name] = cpu.get(name, 0.0) + time.perf_counter() - start

    def _contained(self, frame: Frame, name: str, work: Callable[[Frame], R]) -> R | None:
        """Run a pass's ``work``; a plugin's pass that raises is switched off, not the frame.

        The engine's own passes raise as before (their errors are the engine's to handle);
        a pass from anywhere else is code the engine cannot vouch for, so its failure is a
        log line and a banner line naming it and its plugin, and the rest of the frame is
        drawn. A pass switched off earlier in this frame does no more of it.
        """
        render_pass = self._by_name.get(name)
        if render_pass is None or _is_engine_pass(type(render_pass)):
            return work(frame)
        if not render_pass.enabled:
            return None
        try:
            return work(frame)
        except Exception as exc:
            if not self.contain_failures:
                raise PipelineError(_failure(render_pass, "failed", exc)) from exc
            self._switch_off(frame, render_pass, exc)
            return None

    def _switch_off(self, frame: Frame, render_pass: RenderPass, exc: Exception) -> None:
        render_pass.enabled = False  # its number key tries it again
        message = _failure(render_pass, "failed and is switched off", exc)
        self.failed[render_pass.name] = message
        log.error("%s", message)
        log.debug("render pass %r", render_pass.name, exc_info=exc)
        # It may have bound its own target or state: back to this frame's for the rest.
        frame.target.use()
        frame.target.viewport = (0, 0, *frame.viewport)
        if frame.gl_state is not None:
            frame.gl_state.forget()
        _show_failures(frame, self.failed)

    def _forget_recovered(self, frame: Frame, cpu: Mapping[str, float]) -> None:
        """A failed pass switched on again (its number key) that drew cleanly works again."""
        recovered = [n for n in self.failed if n in cpu and self._by_name[n].enabled]
        for name in recovered:
            del self.failed[name]
            log.info("render pass %r works again", name)
        if recovered:
            _show_failures(frame, self.failed)

    def collect_gpu_timings(self) -> None:
        """Read the time queries issued by the last frame into :attr:`timings`."""
        if not self._issued:
            return
        totals: dict[str, float] = {}
        for name, query in self._issued:
            totals[name] = totals.get(name, 0.0) + query.elapsed / 1e6
        for name, ms in totals.items():
            self.timings[name].gpu_ms = ms
        self._issued.clear()

    def release(self) -> None:
        for render_pass in self.passes:
            render_pass.release()
        self._issued.clear()
        for query in self._query_pool:
            query.release()
        self._query_pool.clear()


def _is_engine_pass(cls: type[RenderPass]) -> bool:
    return cls.__module__ == "engine" or cls.__module__.startswith("engine.")


def _origin(cls: type[RenderPass]) -> str:
    """Where a pass comes from, for a person: its plugin, else its module."""
    plugin = entry_owner(ENTRY_POINT_GROUP, cls.name, cls)
    return f"plugin {plugin}" if plugin else f"module {cls.__module__}"


def _failure(render_pass: RenderPass, what: str, exc: BaseException) -> str:
    """``render pass 'x' (plugin P) <what>: KindOfError: its first line``."""
    first = str(exc).splitlines()[0] if str(exc) else ""
    origin = _origin(type(render_pass))
    return f"render pass {render_pass.name!r} ({origin}) {what}: {type(exc).__name__}" + (
        f": {first}" if first else ""
    )


def _show_failures(frame: Frame, failed: Mapping[str, str]) -> None:
    """Put the switched-off passes on the window's red banner (an entity of their own)."""
    banner = next(
        (e for _, (n, e) in frame.world.query(Name, ReloadErrors) if n.value == BANNER_ENTITY),
        None,
    )
    if banner is None:
        if not failed:
            return
        banner = ReloadErrors()
        frame.world.create_entity(Name(BANNER_ENTITY), banner)
    banner.messages = list(failed.values())
    banner.revision += 1


def _preparer(
    render_pass: RenderPass, phases: frozenset[Phase] | None
) -> Callable[[Frame], dict[Phase, list[DrawCall]] | None]:
    """A pass's prepare, and a prepared pass's draws sorted by the phase each joins."""

    def prepare(frame: Frame) -> dict[Phase, list[DrawCall]] | None:
        render_pass.prepare(frame)
        if not isinstance(render_pass, PreparedPass):
            return None
        by_phase: dict[Phase, list[DrawCall]] = {}
        for call in render_pass.take_prepared(frame):
            phase = call.phase or render_pass.phase
            if phases is None or phase in phases:
                by_phase.setdefault(phase, []).append(call)
            else:
                call.forget()  # not this view's business
        return by_phase

    return prepare


def _submitter(calls: list[DrawCall]) -> Callable[[Frame], None]:
    def submit(frame: Frame) -> None:
        for done, call in enumerate(calls):
            try:
                call.submit(frame)
            except BaseException:
                for rest in calls[done + 1 :]:
                    rest.forget()
                raise

    return submit


def _prepared_render(render_pass: RenderPass) -> Callable[[Frame], None]:
    def draw(frame: Frame) -> None:
        render_pass.prepare(frame)
        render_pass.render(frame)

    return draw
