"""Hot reload: watch what a ResourceManager loaded from disk and swap in new versions.

Programs, textures, cube maps, models and heightmaps: a heightmap that changes releases
the terrains cut from it, which the terrain pass cuts again from the new heights.

Everything happens in :meth:`HotReloader.poll`, which the frame loop calls between frames on
the thread that owns the GL context: stat the watched files (see :mod:`watcher`), and once
a change has settled, recompile the programs that depend on it (through ``#include`` too)
or re-upload the textures, and swap them into the manager. Passes look resources up by
name every frame, so the next frame draws with the new version and nothing else changes.

Models are the exception to "everything in poll": a model file is parsed on a worker thread
(a big one took seconds), and a later poll swaps the result in, on the GL thread, so the
frames go on meanwhile and a pending signal is handled between them.

A program that fails to compile or link leaves the last good one in place; the error,
mapped to ``file:line`` in the file the person edited, is logged once and kept in
:attr:`HotReloader.errors` until a later change fixes it.
"""

from __future__ import annotations

import logging
import os
import threading
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import TypeVar

import moderngl

from engine.errors import ResourceError, ShaderError
from engine.resources import glsl
from engine.resources.manager import SHADER_STAGES, ResourceManager
from engine.resources.models import ModelData
from engine.resources.watcher import DEFAULT_DEBOUNCE, DEFAULT_MAX_WAIT, PollingWatcher

log = logging.getLogger(__name__)

T = TypeVar("T")

PROGRAM = "program"
TEXTURE = "texture"
CUBEMAP = "cubemap"
MODEL = "model"
HEIGHTMAP = "heightmap"
# Idle sweeps 25 times a second: a change is seen before its 50 ms quiet period is over,
# and then swept every frame, so sweeping more often would not make a reload sooner.
DEFAULT_INTERVAL = 0.04


def resource_key(kind: str, name: str) -> str:
    """The key of a resource in :attr:`HotReloader.errors`: ``"program:skybox"``."""
    return f"{kind}:{name}"


@dataclass(frozen=True)
class ReloadError:
    """Why a resource could not be reloaded; the last good version is still in use."""

    resource: str
    message: str
    locations: tuple[tuple[str, int], ...] = ()


@dataclass(frozen=True)
class Reload:
    """One reload attempt: which resource, whether it worked, how long it took."""

    resource: str
    ok: bool
    seconds: float
    error: ReloadError | None = None


@dataclass
class _Watched:
    """The files whose change reloads a resource, and folders that retry it while broken.

    ``files`` are statted every sweep; ``slow_files`` (textures, shader stages that do not
    exist) and ``retry_dirs`` every few sweeps, which saves most of the idle cost.
    """

    kind: str
    name: str
    files: frozenset[Path]
    slow_files: frozenset[Path] = frozenset()
    retry_dirs: frozenset[Path] = frozenset()

    @property
    def all_files(self) -> frozenset[Path]:
        return self.files | self.slow_files


@dataclass
class _Trial:
    """A program swapped in but not yet drawn with; the old one is kept to swap back."""

    name: str
    old_program: moderngl.Program
    old_files: list[Path]
    edited: list[Path]


@dataclass
class _Parse:
    """A model file being read on a worker thread; ``done`` is set with the result."""

    key: str
    name: str
    started: float
    done: threading.Event = field(default_factory=threading.Event)
    data: ModelData | None = None
    error: BaseException | None = None
    again: bool = False  # the file changed again meanwhile: read it once more


@dataclass
class _Index:
    by_path: dict[Path, list[str]] = field(default_factory=dict)
    by_dir: dict[Path, list[str]] = field(default_factory=dict)


class HotReloader:
    """Watch every program, texture, cube map, model and heightmap ``resources`` has
    loaded; reload on change.

    ``debounce`` is the quiet period a change must settle for (editors write a save in
    several steps); ``interval`` caps how often :meth:`poll` stats the files while nothing
    is changing. ``trust_mtime`` lets a file's own modification time count towards the quiet
    period (see :mod:`engine.resources.watcher`); tests on a simulated clock turn it off.
    """

    def __init__(
        self,
        resources: ResourceManager,
        debounce: float = DEFAULT_DEBOUNCE,
        interval: float = DEFAULT_INTERVAL,
        max_wait: float = DEFAULT_MAX_WAIT,
        clock: Callable[[], float] = time.monotonic,
        trust_mtime: bool = True,
    ) -> None:
        self.resources = resources
        self.interval = interval
        self._clock = clock
        self._watcher = PollingWatcher(
            debounce=debounce,
            max_wait=max(debounce, max_wait),
            clock=clock,
            trust_mtime=trust_mtime,
        )
        self._watched: dict[str, _Watched] = {}
        self._errors: dict[str, ReloadError] = {}
        self._trials: list[_Trial] = []
        self._parsing: dict[str, _Parse] = {}
        self._index = _Index()
        self._seen: tuple[list[str], list[tuple[str, bool]], list[str], list[str], list[str]]
        self._seen = ([], [], [], [], [])
        self._last_sweep = float("-inf")
        self._closed = False
        self._sync()

    # ---- what the frame loop calls ----------------------------------------------------

    @property
    def errors(self) -> Mapping[str, ReloadError]:
        """Resources whose latest change failed, by :func:`resource_key`; read-only view."""
        return MappingProxyType(self._errors)

    @property
    def pending(self) -> bool:
        """True while a change waits out the debounce, or a model is still being read."""
        return self._watcher.pending or bool(self._parsing)

    def watched_files(self) -> frozenset[Path]:
        return self._watcher.paths

    @property
    def sweeps(self) -> int:
        """How many times the files were statted (at most one per ``interval``)."""
        return self._watcher.sweeps

    def poll(self, now: float | None = None) -> list[Reload]:
        """Between frames: reload whatever changed on disk; never raises for a bad file."""
        if self._closed:
            return []
        self._finish_trials()  # a frame has been drawn since the last poll
        now = self._clock() if now is None else now
        parsed = self._collect_parses()
        # While a change waits out its quiet period, sweep every frame: it settles sooner.
        if now - self._last_sweep < self.interval and not self._watcher.pending:
            return parsed
        self._last_sweep = now
        self._sync()
        changed = self._watcher.poll(now)
        if not changed:
            return parsed
        before = dict(self._errors)
        tried = [self._reload(key, changed) for key in self._affected(changed)]
        reloads = [reload for reload in tried if reload is not None]
        self._rebuild_index()
        self._log(reloads, before, set(changed))
        return parsed + reloads

    def run_frame(self, draw: Callable[[], T]) -> T:
        """Call ``draw``; if it raises right after a program swap, swap back and redraw.

        A program can compile and still break a frame (a uniform whose type changed no
        longer takes the value the pass sets); the frame is then drawn again with the last
        good programs, so none is lost. Errors unrelated to a swap propagate.
        """
        try:
            result = draw()
        except Exception as exc:
            if not self._trials:
                raise
            self._revert_trials(exc)
            return draw()
        self._finish_trials()
        return result

    def close(self) -> None:
        """Stop watching and release the programs kept for swapping back; safe twice.

        A model still being read is abandoned: its thread is a daemon, so neither this nor
        the process's exit waits for it.
        """
        self._parsing.clear()
        self._finish_trials()
        self._watcher.watch(())
        self._watched.clear()
        self._closed = True

    # ---- keeping the watched set in step with the manager ------------------------------

    def _sync(self) -> None:
        """Watch resources the manager loaded since the last sweep; forget released ones."""
        res = self.resources
        seen = (
            res.program_names(),
            res.texture_keys(),
            res.cubemap_names(),
            res.model_names(),
            res.heightmap_names(),
        )
        if seen == self._seen:
            return
        self._seen = seen
        programs, textures, cubemaps, models, heightmaps = seen
        wanted: set[str] = set()
        for name in programs:
            key = resource_key(PROGRAM, name)
            wanted.add(key)
            if key not in self._watched:
                self._watched[key] = self._program_watch(name, res.program_files(name))
        for name, repeat in textures:
            key = resource_key(TEXTURE, name)
            wanted.add(key)
            if key not in self._watched:
                files = frozenset(res.texture_files(name, repeat))
                self._watched[key] = _Watched(TEXTURE, name, frozenset(), files)
        for name in cubemaps:
            key = resource_key(CUBEMAP, name)
            wanted.add(key)
            if key not in self._watched:
                files = frozenset(res.cubemap_files(name))
                self._watched[key] = _Watched(CUBEMAP, name, frozenset(), files)
        for name in models:
            key = resource_key(MODEL, name)
            wanted.add(key)
            if key not in self._watched:
                # The model file, its buffers and MTL libraries; embedded images go with it.
                files = frozenset(res.model_files(name))
                self._watched[key] = _Watched(MODEL, name, frozenset(), files)
        for name in heightmaps:
            key = resource_key(HEIGHTMAP, name)
            wanted.add(key)
            if key not in self._watched:
                files = frozenset(res.heightmap_files(name))
                self._watched[key] = _Watched(HEIGHTMAP, name, frozenset(), files)
        for key in list(self._watched):
            if key not in wanted:
                del self._watched[key]
                self._errors.pop(key, None)
        self._rebuild_index()

    def _program_watch(self, name: str, sources: Iterable[Path]) -> _Watched:
        """The files a program was built from, plus every path a stage could come from.

        Watching the stage paths that do not exist yet lets a new ``name.geom``, or a copy
        in an earlier shader root that shadows the current one, reload the program too.
        """
        files = frozenset(sources)
        stages = {
            root / f"{name}{suffix}"
            for root in self.resources.shader_roots
            for _, suffix in SHADER_STAGES
        }
        return _Watched(PROGRAM, name, files, frozenset(stages - files))

    def _broken_program_sources(self, name: str, exc: ShaderError) -> frozenset[Path]:
        """What to watch after a failed build: today's include graph as far as it resolves."""
        files = {Path(f) for f, _ in exc.locations if f}
        roots = self.resources.shader_roots
        for _, suffix in SHADER_STAGES:
            path = self.resources.shader_path(f"{name}{suffix}")
            if path is None:
                continue
            try:
                files.update(glsl.preprocess(path, roots).files)
            except ShaderError as include_error:  # a missing include or a cycle
                files.update(include_error.files)
                files.update(Path(f) for f, _ in include_error.locations if f)
        return frozenset(files)

    def _rebuild_index(self) -> None:
        index = _Index()
        fast: set[Path] = set()
        for key, watched in self._watched.items():
            fast |= watched.files
            for path in watched.all_files:
                index.by_path.setdefault(path, []).append(key)
            for folder in watched.retry_dirs:
                index.by_dir.setdefault(folder, []).append(key)
        self._index = index
        self._watcher.watch(fast, slow=[*index.by_path, *index.by_dir])

    def _affected(self, changed: list[Path]) -> list[str]:
        """Resources to reload, in the manager's order; folders only retry broken ones."""
        keys: dict[str, None] = {}
        for path in changed:
            for key in self._index.by_path.get(path, ()):
                keys[key] = None
            for key in self._index.by_dir.get(path, ()):
                if key in self._errors:
                    keys[key] = None
        return list(keys)

    # ---- reloading -------------------------------------------------------------------

    def _reload(self, key: str, changed: list[Path]) -> Reload | None:
        """Reload ``key`` now, or (a model) start reading it: None until that is done."""
        watched = self._watched[key]
        if watched.kind == MODEL:
            self._start_parse(key, watched.name)
            return None
        return self._attempt(key, lambda: self._reload_now(watched, changed))

    def _reload_now(self, watched: _Watched, changed: list[Path]) -> None:
        if watched.kind == PROGRAM:
            self._reload_program(watched, [p for p in changed if p in watched.all_files])
        elif watched.kind == TEXTURE:
            self._reload_texture(watched)
        elif watched.kind == HEIGHTMAP:
            self._reload_heightmap(watched)
        else:
            self._reload_cubemap(watched)

    def _attempt(self, key: str, work: Callable[[], object], start: float | None = None) -> Reload:
        """Run ``work`` (a reload or a swap); any failure becomes this resource's error."""
        start = time.perf_counter() if start is None else start
        watched = self._watched[key]
        try:
            work()
        except ShaderError as exc:
            sources = self._broken_program_sources(watched.name, exc)
            return self._failed(key, str(exc), exc.locations, sources, start)
        except ResourceError as exc:
            return self._failed(key, str(exc), [], frozenset(), start)
        except Exception as exc:  # a reload must never take the frame loop down
            log.exception("reloading %s failed unexpectedly", key)
            message = f"{key}: reload failed: {type(exc).__name__}: {exc}"
            return self._failed(key, message, [], frozenset(), start)
        self._errors.pop(key, None)
        return Reload(key, True, time.perf_counter() - start)

    # ---- models: read on a worker thread, swapped in between frames --------------------

    def _start_parse(self, key: str, name: str) -> None:
        """Read model ``name`` on a worker thread; a change while it runs reads it again."""
        running = self._parsing.get(key)
        if running is not None:
            running.again = True
            return
        job = _Parse(key, name, time.perf_counter())
        self._parsing[key] = job
        thread = threading.Thread(
            target=self._read_model, args=(job,), name=f"tarn reload {name}", daemon=True
        )
        thread.start()

    def _read_model(self, job: _Parse) -> None:
        """The worker: CPU work only (no GL, no cache change); the GL thread reports."""
        try:
            job.data = self.resources.read_model(job.name)
        except BaseException as exc:  # MemoryError too: handed to the GL thread
            job.error = exc
        finally:
            job.done.set()

    def _collect_parses(self) -> list[Reload]:
        """Swap in (on this, the GL thread) every model the worker threads have read."""
        done = [job for job in self._parsing.values() if job.done.is_set()]
        if not done:
            return []
        before = dict(self._errors)
        reloads: list[Reload] = []
        for job in done:
            del self._parsing[job.key]
            watched = self._watched.get(job.key)
            if watched is None or job.name not in self.resources.model_names():
                continue  # released while it was read
            if job.again:
                self._start_parse(job.key, job.name)
                continue
            swap = self._swapper(watched, job)
            reloads.append(self._attempt(job.key, swap, job.started))
        self._rebuild_index()
        edited = {
            path
            for job in done
            if job.key in self._watched
            for path in self._watched[job.key].all_files
        }  # each was read for an edit
        self._log(reloads, before, edited)
        return reloads

    def _swapper(self, watched: _Watched, job: _Parse) -> Callable[[], None]:
        def swap() -> None:
            if job.error is not None:
                raise job.error
            assert job.data is not None
            self.resources.replace_model(watched.name, job.data)
            watched.slow_files = frozenset(self.resources.model_files(watched.name))
            watched.retry_dirs = frozenset()

        return swap

    def _reload_program(self, watched: _Watched, edited: list[Path]) -> None:
        name = watched.name
        program, files = self.resources.compile_program(name)
        old_files = self.resources.program_files(name)
        old = self.resources.replace_program(name, program, files, release_old=False)
        if old is not None:
            self._trials.append(_Trial(name, old, old_files, edited or files[:1]))
        self._watched[resource_key(PROGRAM, name)] = self._program_watch(name, files)

    def _reload_texture(self, watched: _Watched) -> None:
        files: set[Path] = set()
        for name, repeat in self.resources.texture_keys():
            if name == watched.name:
                self.resources.reload_texture(name, repeat)
                files.update(self.resources.texture_files(name, repeat))
        watched.slow_files = frozenset(files)
        watched.retry_dirs = frozenset()

    def _reload_heightmap(self, watched: _Watched) -> None:
        self.resources.reload_heightmap(watched.name)
        watched.slow_files = frozenset(self.resources.heightmap_files(watched.name))
        watched.retry_dirs = frozenset()

    def _reload_cubemap(self, watched: _Watched) -> None:
        self.resources.reload_cubemap(watched.name)
        watched.slow_files = frozenset(self.resources.cubemap_files(watched.name))
        watched.retry_dirs = frozenset()

    def _failed(
        self,
        key: str,
        message: str,
        locations: Iterable[tuple[str, int]],
        sources: frozenset[Path],
        start: float,
    ) -> Reload:
        watched = self._watched[key]
        # Keep watching what worked before as well as what the broken version names, and
        # the folders, so that creating a missing file retries the build.
        if watched.kind == PROGRAM:
            watched.files = watched.files | sources
            watched.slow_files = watched.slow_files - sources
        folders = {p.parent for p in watched.all_files}
        if watched.kind == PROGRAM:  # a missing include may appear in any shader folder
            folders.update(_folders_under(self.resources.shader_roots))
        watched.retry_dirs = frozenset(folders)
        error = ReloadError(key, message, tuple(locations))
        self._errors[key] = error
        return Reload(key, False, time.perf_counter() - start, error)

    # ---- swapping back a program that broke the frame ----------------------------------

    def _finish_trials(self) -> None:
        for trial in self._trials:
            trial.old_program.release()
        self._trials.clear()

    def _revert_trials(self, exc: Exception) -> None:
        trials, self._trials = self._trials, []
        for trial in reversed(trials):
            self.resources.replace_program(trial.name, trial.old_program, trial.old_files)
            key = resource_key(PROGRAM, trial.name)
            where = ", ".join(str(p) for p in trial.edited) or trial.name
            message = (
                f"{where}: program {trial.name} compiled, but drawing with it failed: "
                f"{type(exc).__name__}: {exc}"
            )
            self._errors[key] = ReloadError(key, message)
            log.error("%s (swapped back to the last good program)", message)
        self._rebuild_index()

    # ---- reporting -------------------------------------------------------------------

    def _log(
        self, reloads: list[Reload], before: Mapping[str, ReloadError], changed: set[Path]
    ) -> None:
        """One log record per distinct error per change, not one per frame or program.

        A retry that only a folder change set off (an editor's swap file appearing) and
        that fails the same way as before stays quiet: the person changed nothing.
        """
        failures: dict[str, list[str]] = {}
        for reload in reloads:
            if reload.ok:
                fixed = " (error cleared)" if reload.resource in before else ""
                log.info(
                    "reloaded %s in %.1f ms%s", reload.resource, reload.seconds * 1000.0, fixed
                )
                continue
            if reload.error is None:
                continue
            previous = before.get(reload.resource)
            edited = changed & self._watched[reload.resource].all_files
            if previous is not None and previous.message == reload.error.message and not edited:
                continue
            failures.setdefault(reload.error.message, []).append(reload.resource)
        for message, keys in failures.items():
            log.error("%s (kept the last good %s)", message, ", ".join(keys))


def _folders_under(roots: Iterable[Path], limit: int = 64) -> list[Path]:
    """The roots and the folders below them (at most ``limit``: a bound on the stat cost)."""
    found: list[Path] = []
    for root in roots:
        for folder, subfolders, _ in os.walk(root):
            subfolders[:] = sorted(d for d in subfolders if not d.startswith("."))
            found.append(Path(folder))
            if len(found) >= limit:
                return found
    return found
