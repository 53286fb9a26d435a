"""The audio service: every player and decoded sound a game makes, owned in one place.

Sounds are named like any asset (``sounds/pickup.wav``) and found through the game's
:class:`~engine.resources.finder.AssetFinder`. Effects are decoded once and shared by
every play; music is streamed, a fresh read of the file each time. A sound that cannot
play (missing, corrupt, a device error) is a warning naming the file, said once, and
silence: a game never stops for a sound. Files that change on disk are decoded again
(hot reload); a broken new version keeps the old sound, with one warning.
"""

from __future__ import annotations

import itertools
import logging
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

from engine.audio.backend import Backend, SilentBackend, SoundError, Vec3
from engine.errors import ResourceError
from engine.resources.finder import AssetFinder
from engine.resources.watcher import PollingWatcher, Signature, signature

log = logging.getLogger(__name__)

# An effect is decoded whole into memory; a file larger than this is refused with a hint
# to stream it (a 32 MiB file is several minutes of CD-quality audio).
MAX_EFFECT_BYTES = 32 * 1024 * 1024
DEFAULT_MIN_DISTANCE = 1.0


@dataclass(frozen=True)
class SoundHandle:
    """One play of a sound; :meth:`Audio.stop` takes it. Never names a later play."""

    id: int
    source: str
    loop: bool = False
    stream: bool = False


@dataclass(eq=False)
class _Clip:
    path: Path
    clip: Any


@dataclass(eq=False)
class _Playing:
    handle: SoundHandle
    voice: Any


class Audio:
    """Plays effects and music through a backend, and releases every player it made.

    :func:`engine.audio.open_audio` picks the backend; tests pass their own. ``reason``
    says why the backend is silent, when it is. ``watcher`` notices changed files
    (``PollingWatcher(debounce=0)`` in tests, so a change is seen on the next update).
    """

    def __init__(
        self,
        finder: AssetFinder,
        backend: Backend | None = None,
        reason: str | None = None,
        watcher: PollingWatcher | None = None,
    ) -> None:
        self.finder = finder
        self.backend: Backend = backend if backend is not None else SilentBackend()
        self.reason = reason
        self._watcher = watcher if watcher is not None else PollingWatcher()
        self._clips: dict[str, _Clip] = {}
        self._failed: dict[str, tuple[Path, Signature]] = {}  # broken until the file changes
        self._playing: dict[int, _Playing] = {}
        self._ids = itertools.count(1)
        self._said: set[str] = set()
        self._closed = False

    @property
    def silent(self) -> bool:
        """True when nothing can be heard: sounds are bookkept, never decoded."""
        return isinstance(self.backend, SilentBackend)

    # ---- playing ---------------------------------------------------------------------

    def play(
        self,
        source: str,
        volume: float = 1.0,
        loop: bool = False,
        position: Sequence[float] | None = None,
        min_distance: float = DEFAULT_MIN_DISTANCE,
    ) -> SoundHandle:
        """Play an effect (decoded once, shared by every play); ``position`` is world xyz."""
        handle = SoundHandle(next(self._ids), source, loop, stream=False)
        if self._closed:
            return handle
        clip = self._effect(source)
        if clip is not None:
            self._start(handle, clip.clip, volume, position, min_distance)
        return handle

    def stream(
        self,
        source: str,
        volume: float = 1.0,
        loop: bool = False,
        position: Sequence[float] | None = None,
        min_distance: float = DEFAULT_MIN_DISTANCE,
    ) -> SoundHandle:
        """Play music: the file is read as it plays, never decoded whole."""
        handle = SoundHandle(next(self._ids), source, loop, stream=True)
        if self._closed:
            return handle
        path = self._find(source)
        if path is None:
            return handle
        try:
            clip = self.backend.load(path, stream=True)
        except SoundError as exc:
            self._say(f"{exc}; playing nothing for it")
            return handle
        self._start(handle, clip, volume, position, min_distance)
        return handle

    def stop(self, handle: SoundHandle) -> None:
        """Stop a sound and release its player; a finished or stopped one is no matter."""
        playing = self._playing.pop(handle.id, None)
        if playing is not None:
            self._stop_voice(playing)

    def playing(self, handle: SoundHandle) -> bool:
        """True while the sound plays (a loop until it is stopped)."""
        return handle.id in self._playing

    def handles(self) -> Iterator[SoundHandle]:
        """Every sound playing now."""
        return iter([p.handle for p in self._playing.values()])

    def move(self, handle: SoundHandle, position: Sequence[float]) -> None:
        """Put a positional sound at ``position`` (world xyz)."""
        playing = self._playing.get(handle.id)
        if playing is not None:
            self.backend.move(playing.voice, _vec3(position))

    def set_volume(self, handle: SoundHandle, volume: float) -> None:
        playing = self._playing.get(handle.id)
        if playing is not None:
            self.backend.set_volume(playing.voice, max(0.0, float(volume)))

    def set_listener(
        self,
        position: Sequence[float],
        forward: Sequence[float] = (0.0, 0.0, -1.0),
        up: Sequence[float] = (0.0, 1.0, 0.0),
    ) -> None:
        """Hear the world from ``position``, facing ``forward``, with ``up`` overhead."""
        self.backend.set_listener(_vec3(position), _vec3(forward), _vec3(up))

    def update(self) -> None:
        """Once a frame: release the players of finished sounds, reload changed files."""
        if self._closed:
            return
        self.backend.update()
        for key, playing in list(self._playing.items()):
            if not playing.handle.loop and self.backend.finished(playing.voice):
                del self._playing[key]
                self._stop_voice(playing)
        if self._clips:
            for path in self._watcher.poll():
                self._reload(path)

    # ---- owning ----------------------------------------------------------------------

    def stats(self) -> dict[str, int]:
        """Players alive and effects held decoded: both 0 after :meth:`close`."""
        return {"players": len(self._playing), "sounds": len(self._clips)}

    def close(self) -> None:
        """Stop every sound, release every player and decoded sound; later plays are silent."""
        for playing in list(self._playing.values()):
            self._stop_voice(playing)
        self._playing.clear()
        self._clips.clear()
        self._failed.clear()
        self._watcher.watch([])
        if not self._closed:
            self._closed = True
            self.backend.close()
            self.backend = SilentBackend()
            self.reason = "the audio service was closed"

    release = close

    def __enter__(self) -> Audio:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()

    # ---- inside ----------------------------------------------------------------------

    def _start(
        self,
        handle: SoundHandle,
        clip: Any,
        volume: float,
        position: Sequence[float] | None,
        min_distance: float,
    ) -> None:
        where = None if position is None else _vec3(position)
        try:
            voice = self.backend.start(
                clip, max(0.0, float(volume)), handle.loop, where, max(1e-3, float(min_distance))
            )
        except Exception as exc:  # a device error: the driver's own exception types
            self._say(f"sound {handle.source!r} cannot start: {type(exc).__name__}: {exc}")
            return
        self._playing[handle.id] = _Playing(handle, voice)

    def _stop_voice(self, playing: _Playing) -> None:
        try:
            self.backend.stop(playing.voice)
        except Exception as exc:  # a device gone away must not keep the rest from closing
            self._say(f"sound {playing.handle.source!r} did not stop cleanly: {exc}")

    def _find(self, source: str) -> Path | None:
        """The file ``source`` names, or None after a warning saying why not."""
        try:
            path = self.finder.find(source)
        except ResourceError as exc:
            self._say(f"sound {source!r} cannot play: {exc}")
            return None
        if not path.is_file():
            self._say(f"sound {source!r} cannot play: {path} is not a file")
            return None
        return path

    def _effect(self, source: str) -> _Clip | None:
        """The decoded effect for ``source``: cached, or decoded now (None if it cannot be)."""
        clip = self._clips.get(source)
        if clip is not None:
            return clip
        path = self._find(source)
        if path is None:
            return None
        failed = self._failed.get(source)
        version = signature(path)
        if failed is not None and failed == (path, version):
            return None  # still the file that failed: not decoded again, not said again
        try:
            clip = _Clip(path, self._decode(path))
        except SoundError as exc:
            self._failed[source] = (path, version)
            self._say(f"{exc}; playing nothing for it")
            return None
        self._failed.pop(source, None)
        self._clips[source] = clip
        self._watcher.watch({c.path for c in self._clips.values()})
        return clip

    def _decode(self, path: Path) -> Any:
        size = path.stat().st_size
        if size > MAX_EFFECT_BYTES:
            raise SoundError(
                f"sound {path} is {size / 2**20:.0f} MiB, too large to decode whole "
                f"(the limit is {MAX_EFFECT_BYTES // 2**20} MiB): stream it instead"
            )
        return self.backend.load(path, stream=False)

    def _reload(self, path: Path) -> None:
        """Decode a changed file again; a broken new version keeps the old sound."""
        for source, clip in list(self._clips.items()):
            if clip.path != path:
                continue
            version = signature(path)
            try:
                if version is None:
                    raise SoundError(f"sound {path} was removed")
                self._clips[source] = _Clip(path, self._decode(path))
            except (SoundError, OSError) as exc:
                self._say(f"{exc}; keeping the sound loaded before", once_per=(source, version))
                continue
            log.info("reloaded sound %s", source)

    def _say(self, message: str, once_per: object = None) -> None:
        """Warn once for each distinct problem: a sound played every frame must not flood."""
        key = repr(once_per) if once_per is not None else message
        if key not in self._said:
            self._said.add(key)
            log.warning("%s", message)


def _vec3(values: Sequence[float]) -> Vec3:
    x, y, z = (float(v) for v in values)
    return x, y, z
