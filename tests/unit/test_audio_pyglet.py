"""The pyglet backend for real: WAV and OGG decode, players start, loop, end and are released.

These run on pyglet's silent driver (it keeps time like a sound card and plays nothing),
chosen before ``pyglet.media`` first loads in this process, with pyglet's shadow window
off, so no display or GL is needed. They skip only when ``pyglet.media`` cannot load at
all, and say why. Detection itself (no display, silent driver only) runs in a fresh
process, as a game would start.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
import wave
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import soundfile

from engine.audio import Audio, SoundError
from engine.audio.pyglet_backend import PygletBackend, decode
from engine.resources.finder import AssetFinder
from engine.resources.watcher import PollingWatcher
from tests.conftest import ASSETS, REPO

RATE = 8000


def sine(seconds: float, frequency: float = 440.0, channels: int = 1) -> np.ndarray:
    t = np.arange(int(seconds * RATE)) / RATE
    mono = np.sin(2 * math.pi * frequency * t) * 0.4
    return np.repeat(mono[:, None], channels, axis=1)


def write_wav(path: Path, samples: np.ndarray) -> np.ndarray:
    """Write 16-bit PCM with the standard library; returns the samples written."""
    path.parent.mkdir(parents=True, exist_ok=True)
    pcm = np.round(samples * 32767).astype("<i2")
    with wave.open(str(path), "wb") as out:
        out.setnchannels(samples.shape[1])
        out.setsampwidth(2)
        out.setframerate(RATE)
        out.writeframes(pcm.tobytes())
    return pcm


@pytest.fixture(scope="module")
def media() -> Iterator[Any]:
    try:
        import pyglet
    except Exception as exc:
        pytest.skip(f"pyglet does not import here: {exc}")
    saved = (pyglet.options.shadow_window, tuple(pyglet.options.audio))
    pyglet.options.shadow_window = False  # no display, no GL: sound needs neither
    pyglet.options.audio = ("silent",)  # never sound a test through real speakers
    try:
        import pyglet.media as loaded

        driver = loaded.get_audio_driver()
    except Exception as exc:
        pytest.skip(f"pyglet.media cannot load at all here: {type(exc).__name__}: {exc}")
    finally:
        pyglet.options.shadow_window, audio = saved[0], saved[1]
        pyglet.options.audio = audio
    if type(driver).__name__ != "SilentDriver":
        pytest.skip(f"pyglet.media was loaded earlier with {type(driver).__name__}")
    yield loaded


@pytest.fixture
def root(tmp_path: Path) -> Path:
    folder = tmp_path / "assets"
    write_wav(folder / "sounds" / "blip.wav", sine(0.05))
    write_wav(folder / "sounds" / "hum.wav", sine(0.3, 110.0))
    soundfile.write(str(folder / "sounds" / "tune.ogg"), sine(0.5, 330.0), RATE, format="OGG")
    return folder


@pytest.fixture
def audio(root: Path, media: Any) -> Iterator[Audio]:
    service = Audio(
        AssetFinder([root]), PygletBackend(media), watcher=PollingWatcher(debounce=0, max_wait=0)
    )
    yield service
    service.close()
    assert service.stats() == {"players": 0, "sounds": 0}


def wait_for(condition: Any, audio: Audio, seconds: float = 2.0) -> bool:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        audio.update()
        if condition():
            return True
        time.sleep(0.02)
    return False


# ---- decoding ----------------------------------------------------------------------


def test_wav_decodes_through_pyglet_to_the_samples_written(tmp_path: Path, media: Any):
    pcm = write_wav(tmp_path / "stereo.wav", sine(0.25, channels=2))
    source = decode(media, tmp_path / "stereo.wav", stream=False)
    assert source.audio_format.channels == 2 and source.audio_format.sample_rate == RATE
    assert source.duration == pytest.approx(0.25)
    assert source._data == pcm.tobytes()  # the decoded bytes, nothing else


def test_ogg_decodes_whole_and_streamed(tmp_path: Path, media: Any):
    samples = sine(0.5, 330.0)
    path = tmp_path / "tune.ogg"
    soundfile.write(str(path), samples, RATE, format="OGG", subtype="VORBIS")
    whole = decode(media, path, stream=False)
    assert whole.duration == pytest.approx(0.5)
    decoded = np.frombuffer(whole._data, dtype="<i2") / 32767.0
    assert len(decoded) == len(samples)
    assert np.sqrt(np.mean((decoded - samples[:, 0]) ** 2)) < 0.02  # lossy, but the tone

    streamed = decode(media, path, stream=True)
    chunks = []
    while (packet := streamed.get_audio_data(1000)) is not None:
        chunks.append(packet.length)
    assert sum(chunks) == len(samples) * 2 and len(chunks) > 3  # read piece by piece
    streamed.seek(0.25)
    assert streamed.get_audio_data(RATE * 2).length == len(samples)  # the second half
    streamed.delete()


def test_more_than_two_channels_are_mixed_to_one(tmp_path: Path, media: Any):
    path = tmp_path / "surround.ogg"
    soundfile.write(str(path), sine(0.2, channels=6), RATE, format="OGG")
    source = decode(media, path, stream=False)
    assert source.audio_format.channels == 1  # pyglet plays mono or stereo only


@pytest.mark.parametrize(
    ("name", "data"),
    [("broken.ogg", b"OggS" + b"\x00" * 60), ("broken.wav", b"RIFF\x10\x00\x00\x00WAVEjunk")],
)
def test_a_corrupt_file_is_an_error_naming_it(tmp_path: Path, media: Any, name: str, data: bytes):
    path = tmp_path / name
    path.write_bytes(data)
    with pytest.raises(SoundError) as caught:
        decode(media, path, stream=False)
    assert str(path) in str(caught.value) and "does not decode" in str(caught.value)


def test_the_projects_own_sounds_decode(media: Any):
    blip = decode(media, ASSETS / "sounds/pickup.wav", stream=False)
    music = decode(media, ASSETS / "sounds/music.ogg", stream=True)
    assert 0.1 < blip.duration < 0.3 and music.duration == pytest.approx(4.0)
    music.delete()


# ---- playing ------------------------------------------------------------------------


def test_a_one_shot_ends_and_its_player_is_released(audio: Audio):
    handle = audio.play("sounds/blip.wav", volume=0.5, position=(1, 2, 3))
    backend = audio.backend
    assert isinstance(backend, PygletBackend)
    (voice,) = backend._voices
    assert voice.player.playing and voice.player.volume == 0.5
    assert tuple(voice.player.position) == (1.0, 2.0, 3.0)
    assert wait_for(lambda: not audio.playing(handle), audio)
    assert backend._voices == set()
    assert voice.player._audio_player is None  # pyglet's driver player: deleted


def test_a_loop_starts_again_until_stopped(audio: Audio):
    handle = audio.play("sounds/blip.wav", loop=True)
    (voice,) = audio.backend._voices
    played: list[float] = []
    assert wait_for(lambda: played.append(voice.player.time) or played[-1] < max(played), audio)
    assert audio.playing(handle)  # came round again, still going
    audio.stop(handle)
    assert not audio.playing(handle) and voice.player._audio_player is None


def test_streamed_music_closes_its_file_when_stopped(audio: Audio):
    handle = audio.stream("sounds/tune.ogg", loop=True)
    (voice,) = audio.backend._voices
    assert voice.player.playing
    audio.stop(handle)
    assert voice.clip._file.closed


def test_the_listener_moves_and_sounds_without_a_position_stay_with_it(audio: Audio):
    music = audio.play("sounds/hum.wav", loop=True)
    bell = audio.play("sounds/hum.wav", loop=True, position=(50, 0, 0))
    audio.set_listener((5, 6, 7), (1, 0, 0), (0, 1, 0))  # the silent driver's listener
    assert audio.backend._listener == (5.0, 6.0, 7.0)  # keeps no state
    voices = {v.positional: v for v in audio.backend._voices}
    assert tuple(voices[False].player.position) == (5.0, 6.0, 7.0)  # heard alike anywhere
    assert tuple(voices[True].player.position) == (50.0, 0.0, 0.0)
    audio.stop(music)
    audio.stop(bell)


def test_closing_releases_every_player(audio: Audio):
    audio.play("sounds/hum.wav", loop=True)
    audio.stream("sounds/tune.ogg", loop=True)
    voices = list(audio.backend._voices)
    audio.close()
    assert all(v.player._audio_player is None for v in voices)
    assert voices[0].clip is not None


# ---- detection, in a fresh process ----------------------------------------------------

DETECT = """
import json, logging, sys
records = []
class Keep(logging.Handler):
    def emit(self, record):
        records.append(record.getMessage())
logging.getLogger().addHandler(Keep())
logging.getLogger().setLevel(logging.INFO)
from engine.audio import open_audio
from engine.resources.finder import AssetFinder
audio = open_audio(AssetFinder([sys.argv[1]]))
audio.play("sounds/pickup.wav")
audio.stream("sounds/music.ogg", loop=True)
audio.set_listener((0, 0, 0), (0, 0, -1), (0, 1, 0))
audio.update()
audio.close()
import pyglet.gl
print(json.dumps({"silent": audio.silent, "records": records,
                  "shadow": pyglet.gl._shadow_window is not None}))
"""


def detect(**env: str) -> dict[str, Any]:
    clean = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    result = subprocess.run(
        [sys.executable, "-c", DETECT, str(ASSETS)],
        cwd=REPO,
        env={**clean, **env},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.strip().splitlines()[-1])


def test_no_display_and_only_the_silent_driver_is_silent_said_once():
    found = detect(PYGLET_AUDIO="silent")
    assert found["silent"] and not found["shadow"]  # no window was opened for it
    assert found["records"] == [
        "sound is silent: pyglet's audio drivers are set to silent only (PYGLET_AUDIO)"
    ]


def test_no_audio_device_names_the_drivers_tried():
    found = detect(PYGLET_AUDIO="openal,pulse,silent")
    if not found["silent"]:
        pytest.skip("this machine has an audio device: OpenAL or PulseAudio answered")
    (line,) = found["records"]
    assert line.startswith("sound is silent: no audio device: pyglet tried openal, pulse")
