"""A pyglet audio source read through ``soundfile`` (libsndfile): OGG Vorbis, FLAC, Opus.

pyglet decodes WAV by itself; everything else it hands to FFmpeg or GStreamer shared
libraries, which a player's machine may not have (this one has neither). The
``soundfile`` wheels bundle libsndfile with Ogg, Vorbis, Opus and FLAC, so OGG plays
wherever the package installs, with no system library to ask for. Imported only once
``pyglet.media`` has loaded (:mod:`engine.audio.pyglet_backend`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import soundfile
from pyglet.media.codecs.base import AudioData, AudioFormat, StaticSource, StreamingSource

from engine.audio.backend import SoundError

SAMPLE_BYTES = 2  # pyglet's drivers take 8- or 16-bit samples: 16-bit keeps the quality


class SoundFileSource(StreamingSource):
    """Stream a file through libsndfile as 16-bit samples; more than 2 channels become 1."""

    def __init__(self, path: Path) -> None:
        try:
            self._file: Any = soundfile.SoundFile(str(path))
        except (RuntimeError, soundfile.LibsndfileError, OSError) as exc:
            raise SoundError(f"sound {path} does not decode: {exc}") from exc
        channels = self._file.channels
        self._mixdown = channels > 2  # pyglet plays mono or stereo only
        self._channels = 1 if self._mixdown else channels
        self._rate = int(self._file.samplerate)
        frames = int(self._file.frames)
        if frames <= 0 or self._rate <= 0:
            self._file.close()
            raise SoundError(f"sound {path} holds no samples")
        # pyglet's Source declares both as None at class level: a source sets them.
        self.audio_format = AudioFormat(  # type: ignore[assignment]
            channels=self._channels, sample_size=SAMPLE_BYTES * 8, sample_rate=self._rate
        )
        self._length = frames / self._rate
        self._duration = self._length  # type: ignore[assignment]
        self._frames = frames

    def get_audio_data(self, num_bytes: int, compensation_time: float = 0.0) -> AudioData | None:
        wanted = max(1, int(num_bytes) // (SAMPLE_BYTES * self._channels))
        if self._file.closed:
            return None
        samples = self._file.read(wanted, dtype="int16", always_2d=True)
        if len(samples) == 0:
            return None
        if self._mixdown:
            samples = samples.mean(axis=1, dtype=np.float32).astype(np.int16)
        data = np.ascontiguousarray(samples).tobytes()
        position = self._file.tell() / self._rate
        return AudioData(data, len(data), position, len(samples) / self._rate, [])

    def seek(self, timestamp: float) -> None:
        if not self._file.closed:
            frame = int(max(0.0, min(timestamp, self._length)) * self._rate)
            self._file.seek(min(frame, self._frames))

    def is_precise(self) -> bool:
        return True

    def delete(self) -> None:
        """Close the file: a streamed source holds it open while it plays."""
        self._file.close()


def load_soundfile(path: Path, stream: bool) -> StreamingSource | StaticSource:
    """A streaming source over ``path``, or (``stream`` False) the file decoded whole."""
    source = SoundFileSource(path)
    if stream:
        return source
    try:
        return StaticSource(source)  # reads it all now; the file is closed below
    except (RuntimeError, soundfile.LibsndfileError) as exc:  # damaged past the header
        raise SoundError(f"sound {path} does not decode: {exc}") from exc
    finally:
        source.delete()
