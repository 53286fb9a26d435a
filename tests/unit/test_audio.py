"""The audio service and the sound system, with no sound hardware: a fake backend records
what would be played, the silent backend plays nothing and says why once."""

from __future__ import annotations

import logging
import math
import wave
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import soundfile

from engine.audio import Audio, SilentBackend, SoundError, SoundSystem, open_audio
from engine.audio import device as audio_device
from engine.components import Camera, Name, Parent, Sound, Transform
from engine.resources.finder import AssetFinder
from engine.resources.watcher import PollingWatcher
from engine.scene import loads_scene, save_scene, scene_from_world, world_snapshot
from engine.scene.errors import SceneLoadError
from engine.world import World
from tests.conftest import ASSETS, SHADERS
from tools.make_assets import SOUND_FILES, SOUND_RATE, generate_sounds, make_music_loop

RATE = 8000


def write_wav(path: Path, seconds: float, frequency: float = 440.0) -> Path:
    """A mono 16-bit sine: a few hundred bytes, made by the standard library."""
    path.parent.mkdir(parents=True, exist_ok=True)
    t = np.arange(int(seconds * RATE)) / RATE
    pcm = (np.sin(2 * math.pi * frequency * t) * 12000).astype("<i2")
    with wave.open(str(path), "wb") as out:
        out.setnchannels(1)
        out.setsampwidth(2)
        out.setframerate(RATE)
        out.writeframes(pcm.tobytes())
    return path


@dataclass(eq=False)
class FakeVoice:
    clip: Any
    volume: float
    loop: bool
    position: tuple[float, float, float] | None
    min_distance: float
    done: bool = False
    stopped: bool = False


class FakeBackend:
    """Decodes WAV with the standard library and keeps every voice it started."""

    name = "fake"

    def __init__(self) -> None:
        self.loads: list[tuple[str, bool]] = []
        self.voices: list[FakeVoice] = []
        self.listener: tuple[Any, ...] | None = None
        self.closed = False

    def load(self, path: Path, stream: bool) -> Any:
        self.loads.append((path.name, stream))
        try:
            with wave.open(str(path)) as file:
                return (path.name, file.getnframes())
        except (wave.Error, EOFError) as exc:
            raise SoundError(f"sound {path} does not decode: {exc}") from exc

    def start(self, clip: Any, volume: float, loop: bool, position: Any, min_distance: float):
        voice = FakeVoice(clip, volume, loop, position, min_distance)
        self.voices.append(voice)
        return voice

    def move(self, voice: FakeVoice, position: Any) -> None:
        voice.position = position

    def set_volume(self, voice: FakeVoice, volume: float) -> None:
        voice.volume = volume

    def finished(self, voice: FakeVoice) -> bool:
        return voice.done

    def stop(self, voice: FakeVoice) -> None:
        voice.stopped = True

    def set_listener(self, position: Any, forward: Any, up: Any) -> None:
        self.listener = (position, forward, up)

    def update(self) -> None:
        pass

    def close(self) -> None:
        self.closed = True

    def live(self) -> list[FakeVoice]:
        return [v for v in self.voices if not v.stopped]


@pytest.fixture
def root(tmp_path: Path) -> Path:
    folder = tmp_path / "assets"
    write_wav(folder / "sounds" / "blip.wav", 0.05)
    write_wav(folder / "sounds" / "hum.wav", 0.2, 110.0)
    return folder


@pytest.fixture
def backend() -> FakeBackend:
    return FakeBackend()


@pytest.fixture
def audio(root: Path, backend: FakeBackend) -> Iterator[Audio]:
    service = Audio(AssetFinder([root]), backend, watcher=PollingWatcher(debounce=0, max_wait=0))
    yield service
    service.close()


def audio_records(caplog: pytest.LogCaptureFixture) -> list[logging.LogRecord]:
    return [r for r in caplog.records if r.name.startswith("engine.audio")]


# ---- silence -----------------------------------------------------------------------


def test_no_audio_device_is_silent_and_said_once(
    root: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
):
    reason = "no audio device: pyglet tried openal, pulse and has only its silent driver"
    monkeypatch.setattr(audio_device, "load_media", lambda: (None, reason))
    caplog.set_level(logging.DEBUG, logger="engine.audio")
    audio = open_audio(AssetFinder([root]))
    assert audio.silent and audio.reason == reason
    handle = audio.play("sounds/blip.wav", position=(1, 2, 3))
    music = audio.stream("sounds/hum.wav", loop=True)
    audio.set_listener((0, 0, 0), (0, 0, -1), (0, 1, 0))
    audio.update()
    assert not audio.playing(handle)  # a silent one-shot is over at once
    assert audio.playing(music)  # a loop is kept until stopped, as with sound
    audio.stop(music)
    audio.close()
    records = audio_records(caplog)
    assert [(r.levelname, r.getMessage()) for r in records] == [
        ("INFO", f"sound is silent: {reason}")
    ]


def test_sound_turned_off_never_imports_pyglet_media(
    root: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
):
    def refuse() -> tuple[Any, str | None]:
        raise AssertionError("load_media must not be called when sound is off")

    monkeypatch.setattr(audio_device, "load_media", refuse)
    caplog.set_level(logging.INFO, logger="engine.audio")
    with open_audio(AssetFinder([root]), enabled=False) as audio:
        assert isinstance(audio.backend, SilentBackend)
        audio.play("sounds/blip.wav")
    assert [r.getMessage() for r in audio_records(caplog)] == [
        "sound is silent: sound is turned off"
    ]


# ---- playing, stopping, looping ------------------------------------------------------


def test_an_effect_decodes_once_and_each_play_has_its_own_player(
    audio: Audio, backend: FakeBackend
):
    first = audio.play("sounds/blip.wav", volume=0.5)
    second = audio.play("sounds/blip.wav", position=(1, 2, 3), min_distance=20)
    assert first != second and audio.playing(first) and audio.playing(second)
    assert backend.loads == [("blip.wav", False)]
    one, two = backend.voices
    assert (one.volume, one.loop, one.position) == (0.5, False, None)
    assert (two.position, two.min_distance) == ((1.0, 2.0, 3.0), 20.0)
    assert audio.stats() == {"players": 2, "sounds": 1}


def test_a_one_shot_that_ended_releases_its_player_and_a_loop_plays_on(
    audio: Audio, backend: FakeBackend
):
    shot = audio.play("sounds/blip.wav")
    loop = audio.play("sounds/hum.wav", loop=True)
    for voice in backend.voices:
        voice.done = True  # both reached the end of their file
    audio.update()
    assert not audio.playing(shot) and backend.voices[0].stopped
    assert audio.playing(loop) and not backend.voices[1].stopped
    audio.stop(loop)
    audio.stop(loop)  # twice is no matter
    assert not audio.playing(loop) and backend.live() == []
    assert audio.stats()["players"] == 0


def test_music_streams_a_fresh_read_each_time(audio: Audio, backend: FakeBackend):
    first = audio.stream("sounds/hum.wav", loop=True)
    second = audio.stream("sounds/hum.wav")
    assert first.stream and audio.playing(first) and audio.playing(second)
    assert backend.loads == [("hum.wav", True), ("hum.wav", True)]
    assert audio.stats()["sounds"] == 0  # nothing decoded whole


def test_close_releases_every_player_and_later_plays_are_silent(audio: Audio, backend: FakeBackend):
    audio.play("sounds/blip.wav", loop=True)
    audio.stream("sounds/hum.wav")
    audio.close()
    assert backend.live() == [] and backend.closed
    assert audio.stats() == {"players": 0, "sounds": 0}
    assert audio.silent
    assert not audio.playing(audio.play("sounds/blip.wav", loop=True))
    assert not audio.playing(audio.stream("sounds/hum.wav", loop=True))
    assert audio.stats() == {"players": 0, "sounds": 0}
    audio.release()  # twice is no matter


def test_listener_and_moves_reach_the_backend(audio: Audio, backend: FakeBackend):
    handle = audio.play("sounds/hum.wav", loop=True, position=(0, 0, 0))
    audio.move(handle, np.array([4.0, 5.0, 6.0], dtype=np.float32))
    audio.set_volume(handle, 0.25)
    audio.set_listener([1, 2, 3], (0, 0, -1), (0, 1, 0))
    assert backend.voices[0].position == (4.0, 5.0, 6.0)
    assert backend.voices[0].volume == 0.25
    assert backend.listener == ((1.0, 2.0, 3.0), (0.0, 0.0, -1.0), (0.0, 1.0, 0.0))


# ---- missing and broken files ---------------------------------------------------------


def test_a_missing_file_names_it_and_the_folders_searched_once(
    audio: Audio, root: Path, caplog: pytest.LogCaptureFixture
):
    caplog.set_level(logging.WARNING, logger="engine.audio")
    for _ in range(3):  # played every frame: said once
        handle = audio.play("sounds/nope.wav")
        assert not audio.playing(handle)
    (record,) = audio_records(caplog)
    message = record.getMessage()
    assert "'sounds/nope.wav'" in message and "not found" in message
    assert str(root) in message  # the folders searched


def test_a_path_outside_the_asset_roots_is_refused(audio: Audio, caplog: pytest.LogCaptureFixture):
    caplog.set_level(logging.WARNING, logger="engine.audio")
    assert not audio.playing(audio.stream("../secret.wav"))
    (record,) = audio_records(caplog)
    assert "'../secret.wav'" in record.getMessage() and "climb out" in record.getMessage()


def test_a_corrupt_file_names_it_and_is_not_decoded_again(
    audio: Audio, root: Path, backend: FakeBackend, caplog: pytest.LogCaptureFixture
):
    broken = root / "sounds" / "broken.wav"
    broken.write_bytes(b"RIFF\x00\x00\x00\x00not a wave at all")
    caplog.set_level(logging.WARNING, logger="engine.audio")
    for _ in range(3):
        assert not audio.playing(audio.play("sounds/broken.wav"))
    (record,) = audio_records(caplog)
    assert str(broken) in record.getMessage() and "does not decode" in record.getMessage()
    assert backend.loads == [("broken.wav", False)]
    write_wav(broken, 0.1)  # fixed: the next play decodes it
    assert audio.playing(audio.play("sounds/broken.wav"))


def test_an_effect_too_large_to_decode_says_to_stream_it(
    audio: Audio, root: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
):
    from engine.audio import service

    monkeypatch.setattr(service, "MAX_EFFECT_BYTES", 100)
    caplog.set_level(logging.WARNING, logger="engine.audio")
    assert not audio.playing(audio.play("sounds/hum.wav"))
    assert "stream it instead" in audio_records(caplog)[0].getMessage()
    assert audio.playing(audio.stream("sounds/hum.wav"))


# ---- hot reload ---------------------------------------------------------------------


def test_a_changed_file_is_used_by_the_next_play_and_a_broken_one_keeps_the_old(
    audio: Audio, root: Path, backend: FakeBackend, caplog: pytest.LogCaptureFixture
):
    path = root / "sounds" / "blip.wav"
    audio.play("sounds/blip.wav")
    assert backend.voices[-1].clip == ("blip.wav", 400)
    write_wav(path, 0.08)
    audio.update()
    audio.play("sounds/blip.wav")
    assert backend.voices[-1].clip == ("blip.wav", 640)  # the new file

    caplog.set_level(logging.WARNING, logger="engine.audio")
    path.write_bytes(b"RIFF garbage, saved half-way")
    for _ in range(3):
        audio.update()
    audio.play("sounds/blip.wav")
    assert backend.voices[-1].clip == ("blip.wav", 640)  # the last good one
    (record,) = audio_records(caplog)
    assert str(path) in record.getMessage() and "keeping the sound loaded before" in (
        record.getMessage()
    )


# ---- the sound component and system ---------------------------------------------------


@pytest.fixture
def system(world: World, audio: Audio) -> Iterator[SoundSystem]:
    made = SoundSystem(world, audio)
    yield made
    made.close()


def test_autoplay_sounds_start_when_their_entity_appears(
    world: World, system: SoundSystem, backend: FakeBackend
):
    music = world.create_entity(Sound("sounds/hum.wav", loop=True, stream=True, volume=0.3))
    quiet = world.create_entity(Sound("sounds/blip.wav", autoplay=False))
    system.process()
    (voice,) = backend.voices
    assert voice.loop and voice.volume == 0.3 and voice.position is None
    assert backend.loads == [("hum.wav", True)]
    assert system.handle(music) is not None and system.handle(quiet) is None
    system.process()
    assert len(backend.voices) == 1  # not started twice
    handle = system.start(quiet)
    assert handle is not None and system.handle(quiet) == handle


def test_a_one_shot_that_ended_is_not_played_again(
    world: World, system: SoundSystem, backend: FakeBackend
):
    entity = world.create_entity(Sound("sounds/blip.wav"))
    system.process()
    backend.voices[0].done = True
    system.process()
    system.process()
    assert len(backend.voices) == 1 and backend.voices[0].stopped
    assert system.handle(entity) is None


def test_a_positional_sound_follows_its_entity(
    world: World, system: SoundSystem, backend: FakeBackend
):
    transform = Transform(position=(10.0, 0.0, -5.0))
    world.create_entity(transform, Sound("sounds/hum.wav", loop=True, positional=True))
    system.process()
    (voice,) = backend.voices
    assert voice.position == (10.0, 0.0, -5.0)
    transform.position[0] += 2.5
    system.process()
    assert voice.position == (12.5, 0.0, -5.0)
    transform.position = (1.0, 2.0, 3.0)
    system.process()
    assert voice.position == (1.0, 2.0, 3.0)


def test_a_positional_sound_under_a_parent_is_where_the_last_frame_put_it(
    world: World, system: SoundSystem, backend: FakeBackend
):
    boat = world.create_entity(Name("boat"), Transform(position=(100.0, 0.0, 0.0)))
    bell = Transform(position=(0.0, 5.0, 0.0))
    child = world.create_entity(bell, Parent("boat"), Sound("sounds/hum.wav", positional=True))
    store = world.transforms
    store.set_parent(bell, world.component(boat, Transform))
    store.sync()  # what the renderer does once a frame
    system.process()
    assert backend.voices[0].position == (100.0, 5.0, 0.0)
    assert system.handle(child) is not None


def test_the_listener_follows_the_active_camera(
    world: World, system: SoundSystem, backend: FakeBackend
):
    camera = Camera(position=(1.0, 2.0, 3.0), yaw=90.0)  # turned left: looking down -X
    world.create_entity(Camera(position=(9.0, 9.0, 9.0), active=False))
    world.create_entity(camera)
    system.process()
    assert backend.listener is not None
    position, forward, up = backend.listener
    assert position == (1.0, 2.0, 3.0)
    assert np.allclose(forward, (-1.0, 0.0, 0.0), atol=1e-6)
    assert np.allclose(up, (0.0, 1.0, 0.0), atol=1e-6)
    camera.position = (4.0, 0.0, 0.0)
    camera.pitch = 90.0  # looking straight up: up is then +Z
    system.process()
    position, forward, up = backend.listener
    assert position == (4.0, 0.0, 0.0)
    assert np.allclose(forward, (0.0, 1.0, 0.0), atol=1e-6)
    assert np.allclose(up, (1.0, 0.0, 0.0), atol=1e-6)


def test_a_despawned_entity_stops_its_sound_and_releases_the_player(
    world: World, system: SoundSystem, audio: Audio, backend: FakeBackend
):
    gone = world.create_entity(Transform(), Sound("sounds/hum.wav", loop=True, positional=True))
    stripped = world.create_entity(Sound("sounds/hum.wav", loop=True))
    kept = world.create_entity(Sound("sounds/hum.wav", loop=True))
    system.process()
    assert audio.stats()["players"] == 3
    world.delete_entity(gone)
    world.remove_component(stripped, Sound)
    system.process()
    assert [v.stopped for v in backend.voices] == [True, True, False]
    assert audio.stats()["players"] == 1 and system.handle(kept) is not None


def test_changing_the_file_plays_the_new_one_and_volume_follows(
    world: World, system: SoundSystem, backend: FakeBackend
):
    sound = Sound("sounds/hum.wav", loop=True)
    world.create_entity(sound)
    system.process()
    sound.volume = 0.5
    system.process()
    assert backend.voices[0].volume == 0.5
    sound.source = "sounds/blip.wav"
    system.process()
    first, second = backend.voices
    assert first.stopped and second.clip[0] == "blip.wav" and not second.stopped


def test_a_missing_sound_in_a_system_is_one_warning(
    world: World, system: SoundSystem, caplog: pytest.LogCaptureFixture
):
    caplog.set_level(logging.WARNING, logger="engine.audio")
    for _ in range(3):
        world.create_entity(Sound("sounds/typo.wav"))
        system.process()
    (record,) = audio_records(caplog)
    assert "'sounds/typo.wav'" in record.getMessage()


# ---- the scene format ----------------------------------------------------------------

SCENE = """
[scene]
name = "sound"
version = 1

[[entities]]
name = "camera"
camera = {}

[[entities]]
name = "music"
sound = { source = "sounds/hum.wav", loop = true, stream = true, volume = 0.4 }

[[entities]]
name = "fountain"
transform = { position = [10.0, 0.0, 0.0] }
sound = { source = "sounds/blip.wav", loop = true, positional = true, min_distance = 25.0 }
"""


def test_a_scene_names_sounds_and_they_play(root: Path, tmp_path: Path, audio: Audio):
    scene = loads_scene(SCENE, asset_roots=[root], shader_roots=[SHADERS])
    world = World()
    try:
        ids = scene.instantiate(world)
        music = world.component(ids["music"], Sound)
        assert (music.loop, music.stream, music.volume, music.autoplay) == (True, True, 0.4, True)
        system = SoundSystem(world, audio)
        system.process()
        assert audio.stats()["players"] == 2
        saved = tmp_path / "saved.toml"
        save_scene(scene_from_world(world, like=scene), saved)
        again = loads_scene(saved.read_text(), asset_roots=[root], shader_roots=[SHADERS])
        other = World()
        try:
            again.instantiate(other)
            assert world_snapshot(other) == world_snapshot(world)
        finally:
            other.delete()
        system.close()
        assert audio.stats()["players"] == 0
    finally:
        world.delete()


def test_a_scene_naming_a_missing_sound_fails_to_load_naming_it(root: Path):
    text = SCENE.replace("sounds/blip.wav", "sounds/blipp.wav")
    with pytest.raises(SceneLoadError) as caught:
        loads_scene(text, asset_roots=[root], shader_roots=[SHADERS])
    message = str(caught.value)
    assert "sound.source" in message and "sounds/blipp.wav" in message
    assert "expected an existing sound file" in message and "did you mean" in message


def test_a_volume_out_of_range_is_a_scene_error(root: Path):
    text = SCENE.replace("volume = 0.4", "volume = -1.0")
    with pytest.raises(SceneLoadError, match="sound.volume"):
        loads_scene(text, asset_roots=[root], shader_roots=[SHADERS])


# ---- the project's own sounds ---------------------------------------------------------


def test_the_committed_sounds_are_what_make_assets_makes(tmp_path: Path):
    written = generate_sounds(tmp_path, progress=None)
    assert [p.relative_to(tmp_path).as_posix() for p in written] == [r for r, _ in SOUND_FILES]
    blip = "sounds/pickup.wav"
    assert (tmp_path / blip).read_bytes() == (ASSETS / blip).read_bytes()
    decoded, rate = soundfile.read(str(ASSETS / "sounds/music.ogg"))
    made = make_music_loop()
    assert rate == SOUND_RATE and len(decoded) == len(made)  # 4 s exactly: it loops in time
    error = float(np.sqrt(np.mean((decoded - made) ** 2)))
    assert error < 0.05 * float(np.sqrt(np.mean(made**2))) * 4  # lossy, but the same music
    assert max(p.stat().st_size for p in written) < 32 * 1024  # small files, never large ones


def test_the_music_loop_joins_without_a_click():
    made = make_music_loop()
    step = abs(made[0] - made[-1])
    typical = float(np.median(np.abs(np.diff(made))))
    assert step < 20 * typical + 1e-3


def test_a_positional_sound_with_no_transform_plays_everywhere_and_says_so_once(
    world: World, system: SoundSystem, backend: FakeBackend, caplog: pytest.LogCaptureFixture
):
    caplog.set_level(logging.WARNING, logger="engine.audio")
    entity = world.create_entity(Sound("sounds/hum.wav", loop=True, positional=True))
    system.process()
    system.process()
    assert backend.voices[0].position is None and system.handle(entity) is not None
    (record,) = audio_records(caplog)
    assert "needs a transform" in record.getMessage() and "sounds/hum.wav" in record.getMessage()
