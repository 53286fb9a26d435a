"""What the audio service asks of a sound library, and the backend that plays nothing.

The service (:class:`engine.audio.service.Audio`) keeps the bookkeeping: handles, which
files are loaded, hot reload, warnings. A backend only decodes files and drives players,
so the bookkeeping is tested with a fake backend and no sound hardware, and a machine
with no audio device gets :class:`SilentBackend` instead of errors.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol

from engine.errors import ResourceError

Vec3 = tuple[float, float, float]


class SoundError(ResourceError):
    """A sound file is missing, unreadable or does not decode; the message names it."""


class Backend(Protocol):
    """Decodes sound files and plays them; clips and voices are the backend's own objects.

    A *clip* is a loaded file: decoded whole for an effect (played many times at once),
    or a file opened for streaming (music: one voice, read as it plays). A *voice* is one
    playing instance: a player the backend owns until :meth:`stop`.
    """

    name: str

    def load(self, path: Path, stream: bool) -> Any:
        """Decode ``path`` (or open it for streaming); raise :class:`SoundError` if broken."""
        ...

    def start(
        self, clip: Any, volume: float, loop: bool, position: Vec3 | None, min_distance: float
    ) -> Any:
        """Play ``clip`` and return its voice; ``position`` None plays it at the listener.

        A positional voice is at full volume within ``min_distance`` of the listener and
        fades as ``min_distance / distance`` beyond (OpenAL's inverse distance model).
        """
        ...

    def move(self, voice: Any, position: Vec3) -> None: ...

    def set_volume(self, voice: Any, volume: float) -> None: ...

    def finished(self, voice: Any) -> bool:
        """True once a voice that does not loop has played to its end."""
        ...

    def stop(self, voice: Any) -> None:
        """Stop the voice and release its player (a second call does nothing)."""
        ...

    def set_listener(self, position: Vec3, forward: Vec3, up: Vec3) -> None: ...

    def update(self) -> None:
        """Once a frame: deliver the library's own events (the end of a file, a loop)."""
        ...

    def close(self) -> None:
        """Release what the backend itself holds (its players are stopped before)."""
        ...


class SilentBackend:
    """Plays nothing and never fails: the game runs the same with no audio device."""

    name = "silent"

    def load(self, path: Path, stream: bool) -> Any:
        return None  # nothing is decoded: there is nothing to hear it with

    def start(
        self, clip: Any, volume: float, loop: bool, position: Vec3 | None, min_distance: float
    ) -> Any:
        return None

    def move(self, voice: Any, position: Vec3) -> None:
        pass

    def set_volume(self, voice: Any, volume: float) -> None:
        pass

    def finished(self, voice: Any) -> bool:
        return True  # a silent one-shot is over at once; a looped one is kept by the service

    def stop(self, voice: Any) -> None:
        pass

    def set_listener(self, position: Vec3, forward: Vec3, up: Vec3) -> None:
        pass

    def update(self) -> None:
        pass

    def close(self) -> None:
        pass
