"""Play sounds through ``pyglet.media``, and find out whether it can play anything here.

Importing ``pyglet.media`` imports ``pyglet.gl``, which opens the display to make pyglet's
hidden "shadow" window: with no display that raises ``NoSuchDisplayException``. So the
import happens in :func:`load_media`, never at module level, and when there is no
display (and no pyglet window was opened) pyglet's ``shadow_window`` option is turned
off first: no window can open in this process anyway, and sound needs none. pyglet
picks its audio driver from ``pyglet.options.audio`` (or ``PYGLET_AUDIO``); when the only
one that works is its silent driver, there is nothing to hear and the service goes
silent without decoding anything.
"""

from __future__ import annotations

import logging
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from engine.audio.backend import SoundError, Vec3
from engine.window import display_problem

log = logging.getLogger(__name__)

WAV_SUFFIXES = (".wav", ".wave")
END_SLACK = 0.05  # seconds past a one-shot's duration after which it counts as over


def load_media() -> tuple[Any, str | None]:
    """``pyglet.media`` and None, or None and why it cannot play sound here."""
    try:
        import pyglet
    except Exception as exc:  # not installed, or broken: pyglet is the window too
        return None, f"pyglet does not import ({exc})"
    if display_problem() is not None and "pyglet.gl" not in sys.modules:
        pyglet.options.shadow_window = False  # no window can open here; sound needs none
    try:
        import pyglet.media as media

        driver = media.get_audio_driver()
    except Exception as exc:  # NoSuchDisplayException, a missing libopenal, ...
        return None, f"pyglet.media cannot load: {type(exc).__name__}: {exc}"
    if driver is None:
        return None, "pyglet found no audio driver"
    if type(driver).__name__ == "SilentDriver":
        windows_only = () if sys.platform == "win32" else ("xaudio2", "directsound")
        tried = ", ".join(d for d in pyglet.options.audio if d not in ("silent", *windows_only))
        if not tried:
            return None, "pyglet's audio drivers are set to silent only (PYGLET_AUDIO)"
        return None, f"no audio device: pyglet tried {tried} and has only its silent driver"
    return media, None


def decode(media: Any, path: Path, stream: bool) -> Any:
    """A pyglet source for ``path``: pyglet's own WAV reader, libsndfile for the rest.

    pyglet's reader takes 8- and 16-bit PCM WAV only; a WAV it refuses (24-bit, float) is
    tried with libsndfile too. Without the ``soundfile`` package, other formats go to
    whatever decoders pyglet has (FFmpeg or GStreamer, if installed).
    """
    errors: list[str] = []
    if path.suffix.lower() in WAV_SUFFIXES:
        try:
            from pyglet.media.codecs.wave import WaveDecoder

            return media.load(str(path), streaming=stream, decoder=WaveDecoder())
        except Exception as exc:  # pyglet's DecodeException, or the file vanished
            errors.append(str(exc) or type(exc).__name__)
    try:
        from engine.audio.soundfile_source import load_soundfile
    except ImportError:
        pass
    else:
        try:
            return load_soundfile(path, stream)
        except SoundError as exc:
            if not errors:
                raise
            reason = str(exc).removeprefix(f"sound {path} does not decode: ")
            raise SoundError(
                f"sound {path} does not decode: {errors[0]} (pyglet's WAV reader); {reason}"
            ) from exc
    if errors:
        raise SoundError(f"sound {path} does not decode: {errors[0]}")
    try:
        return media.load(str(path), streaming=stream)
    except Exception as exc:
        raise SoundError(
            f"sound {path} does not decode: {exc} (install the soundfile package for OGG)"
        ) from exc


@dataclass(eq=False)
class Voice:
    """One pyglet player and what the backend needs to know about it."""

    player: Any
    clip: Any
    duration: float | None
    loop: bool
    positional: bool


@dataclass(eq=False)
class PygletBackend:
    """Every voice is its own ``pyglet.media.Player``, deleted when the voice stops.

    A sound without a position is kept at the listener, so it is heard the same from
    anywhere (pyglet has no listener-relative sources).
    """

    media: Any
    name: str = "pyglet"
    _voices: set[Voice] = field(default_factory=set)
    _listener: Vec3 = (0.0, 0.0, 0.0)

    def load(self, path: Path, stream: bool) -> Any:
        return decode(self.media, path, stream)

    def start(
        self, clip: Any, volume: float, loop: bool, position: Vec3 | None, min_distance: float
    ) -> Voice:
        player = self.media.Player()
        player.queue(clip)
        player.volume = volume
        player.loop = loop
        player.position = position if position is not None else self._listener
        player.min_distance = min_distance
        player.play()
        voice = Voice(player, clip, clip.duration, loop, position is not None)
        self._voices.add(voice)
        return voice

    def move(self, voice: Voice, position: Vec3) -> None:
        voice.player.position = position

    def set_volume(self, voice: Voice, volume: float) -> None:
        voice.player.volume = volume

    def finished(self, voice: Voice) -> bool:
        player = voice.player
        if player.source is None:
            return True  # pyglet moved past the end of its queue
        if voice.loop or voice.duration is None:
            return False
        return bool(player.time >= voice.duration + END_SLACK)

    def stop(self, voice: Voice) -> None:
        if voice in self._voices:
            self._voices.discard(voice)
            voice.player.pause()
            voice.player.delete()  # the driver's player
            if isinstance(voice.clip, self.media.StreamingSource):
                voice.clip.delete()  # a streamed file is open while it plays

    def set_listener(self, position: Vec3, forward: Vec3, up: Vec3) -> None:
        listener = self.media.get_audio_driver().get_listener()
        listener.position = position
        listener.forward_orientation = forward
        listener.up_orientation = up
        self._listener = position
        for voice in self._voices:
            if not voice.positional:
                voice.player.position = position

    def update(self) -> None:
        import pyglet.app

        # Players report the end of a file as posted events, which only pyglet's own
        # event loop delivers; the engine runs its own loop. A looped voice restarts then.
        pyglet.app.platform_event_loop.dispatch_posted_events()

    def close(self) -> None:
        for voice in list(self._voices):
            self.stop(voice)
