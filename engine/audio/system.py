"""Play the scene's Sound components: start them, move them, stop them with their entity.

Each frame the system compares the world's sounds with those it started (esper's
component list is the same object while nothing was added or removed, so a quiet frame
costs one identity test), keeps positional sounds at their entity's transform, hears the
world from the active camera, and lets the service release finished players and reload
changed files.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import esper
import numpy as np

from engine.audio.service import Audio, SoundHandle
from engine.components import Camera, Parent, Sound, Transform
from engine.errors import TarnError
from engine.render.frame import active_camera
from engine.world import World

log = logging.getLogger(__name__)

Vec3 = tuple[float, float, float]


@dataclass(eq=False)
class _Started:
    sound: Sound
    key: tuple[Any, ...]
    handle: SoundHandle | None  # None: not started (autoplay off) or over
    volume: float
    position: Vec3 | None = None


class SoundSystem(esper.Processor):
    """Keep every Sound component's playing sound in step with its entity."""

    def __init__(self, world: World, audio: Audio) -> None:
        self.world = world
        self.audio = audio
        self._started: dict[int, _Started] = {}
        self._seen: object = None
        self._listener: tuple[Vec3, Vec3, Vec3] | None = None

    def start(self, entity: int) -> SoundHandle | None:
        """Play ``entity``'s sound now (one with ``autoplay`` off, or again after it ended)."""
        sound = self.world.try_component(entity, Sound)
        if sound is None:
            return None
        started = self._started.get(entity)
        if started is not None and started.handle is not None:
            self.audio.stop(started.handle)
        started = self._play(entity, sound)
        self._started[entity] = started
        return started.handle

    def stop(self, entity: int) -> None:
        """Stop ``entity``'s sound; it stays stopped until :meth:`start`."""
        started = self._started.get(entity)
        if started is not None and started.handle is not None:
            self.audio.stop(started.handle)
            started.handle = None

    def handle(self, entity: int) -> SoundHandle | None:
        """The playing sound of ``entity``, if any."""
        started = self._started.get(entity)
        if started is None or started.handle is None:
            return None
        return started.handle if self.audio.playing(started.handle) else None

    def process(self, *args: Any) -> None:
        sounds = self.world.component_list(Sound)
        if sounds is not self._seen:
            self._seen = sounds
            self._follow(sounds)
        for entity, started in list(self._started.items()):
            self._refresh(entity, started)
        self._hear_from_camera()
        self.audio.update()

    def close(self) -> None:
        """Stop every sound this system started (the service itself stays open)."""
        for started in self._started.values():
            if started.handle is not None:
                self.audio.stop(started.handle)
        self._started.clear()
        self._seen = None

    # ---- inside ----------------------------------------------------------------------

    def _follow(self, sounds: list[tuple[int, Sound]]) -> None:
        """Stop the sounds whose entity or component went; start the new autoplay ones."""
        current = dict(sounds)
        for entity, started in list(self._started.items()):
            if current.get(entity) is not started.sound:
                if started.handle is not None:
                    self.audio.stop(started.handle)
                del self._started[entity]
        for entity, sound in current.items():
            if entity not in self._started:
                self._started[entity] = (
                    self._play(entity, sound)
                    if sound.autoplay
                    else _Started(sound, _key(sound), None, sound.volume)
                )

    def _refresh(self, entity: int, started: _Started) -> None:
        """Follow a playing sound's entity and field changes; forget one that ended."""
        sound = started.sound
        if started.key != _key(sound):  # a new file or mode: play it afresh
            if started.handle is not None:
                self.audio.stop(started.handle)
            self._started[entity] = (
                self._play(entity, sound)
                if sound.autoplay
                else _Started(sound, _key(sound), None, sound.volume)
            )
            return
        handle = started.handle
        if handle is None:
            return
        if not self.audio.playing(handle):
            started.handle = None  # a one-shot that ended: it is not played again
            return
        if sound.volume != started.volume:
            started.volume = sound.volume
            self.audio.set_volume(handle, sound.volume)
        if sound.positional:
            position = self._position(entity)
            if position is not None and position != started.position:
                started.position = position
                self.audio.move(handle, position)

    def _play(self, entity: int, sound: Sound) -> _Started:
        position = self._position(entity) if sound.positional else None
        if sound.positional and position is None:
            self._say(
                f"entity {entity}: a positional sound needs a transform; "
                f"{sound.source!r} plays everywhere instead"
            )
        play = self.audio.stream if sound.stream else self.audio.play
        handle = play(
            sound.source,
            volume=sound.volume,
            loop=sound.loop,
            position=position,
            min_distance=sound.min_distance,
        )
        return _Started(sound, _key(sound), handle, sound.volume, position)

    def _position(self, entity: int) -> Vec3 | None:
        """Where the entity is in the world: under a parent, as the last frame drew it."""
        transform = self.world.try_component(entity, Transform)
        if transform is None:
            return None
        position: np.ndarray = transform.position
        if self.world.try_component(entity, Parent) is not None:
            store = self.world.transforms
            row = store.row_of(transform)
            if row is not None:
                position = store.world_rows[row][:, 3]
        x, y, z = (float(v) for v in position)
        return x, y, z

    def _hear_from_camera(self) -> None:
        try:
            camera = active_camera(self.world)
        except TarnError:
            return  # no camera yet: the listener stays where it was
        listener = _listener(camera)
        if listener != self._listener:
            self._listener = listener
            self.audio.set_listener(*listener)

    def _say(self, message: str) -> None:
        if message not in self.world.said:
            self.world.said.add(message)
            log.warning("%s", message)


def _key(sound: Sound) -> tuple[Any, ...]:
    """What a playing sound is made from: a change to any of it plays it afresh."""
    return (sound.source, sound.loop, sound.stream, sound.positional, sound.min_distance)


def _listener(camera: Camera) -> tuple[Vec3, Vec3, Vec3]:
    """The camera's position, forward and up: the rows of its view matrix's rotation."""
    view = camera.view()
    forward = -view[2, :3]
    up = view[1, :3]
    x, y, z = (float(v) for v in camera.position)
    return (
        (x, y, z),
        (float(forward[0]), float(forward[1]), float(forward[2])),
        (float(up[0]), float(up[1]), float(up[2])),
    )
