"""Sound for games: effects, music and positional sound through ``pyglet.media``.

``open_audio(finder)`` gives the :class:`Audio` service (silent where nothing can play);
``SoundSystem(world, audio)`` plays the scene's ``sound`` components. Nothing here
imports pyglet until a service is opened.
"""

from __future__ import annotations

from engine.audio.backend import Backend, SilentBackend, SoundError
from engine.audio.device import open_audio
from engine.audio.service import Audio, SoundHandle
from engine.audio.system import SoundSystem

__all__ = [
    "Audio",
    "Backend",
    "SilentBackend",
    "SoundError",
    "SoundHandle",
    "SoundSystem",
    "open_audio",
]
