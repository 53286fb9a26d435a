"""SceneReloader: a saved scene file updates the running world; a broken one is kept out."""

from __future__ import annotations

import logging
import os
import textwrap
from pathlib import Path

import pytest

from engine.components import Camera, Light, Name
from engine.errors import SceneError, TarnError
from engine.scene import Scene, SceneLoader, loads_scene
from engine.scene.reload import SceneReloader
from engine.world import World
from tests.conftest import ASSETS, SHADERS

LEVEL = """
[scene]
name = "tiny"
passes = ["skybox", "terrain"]

[[entities]]
name = "camera"
camera = { position = [0.0, 100.0, 500.0], fov = 45.0 }

[[entities]]
name = "sky"
skybox = { cubemap = "cubemaps/sky" }

[[entities]]
name = "lamp"
light = { position = [1.0, 2.0, 3.0], radius = 300.0 }
"""


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def level(tmp_path: Path) -> Path:
    path = tmp_path / "level.toml"
    path.write_text(textwrap.dedent(LEVEL))
    return path


def save(path: Path, text: str) -> None:
    """Write like an editor does, with a visibly newer modification time."""
    stat = path.stat()
    path.write_text(textwrap.dedent(text))
    os.utime(path, ns=(stat.st_atime_ns, stat.st_mtime_ns + 1_000_000_000))


def start(level: Path, world: World, clock: Clock) -> SceneReloader:
    loader = SceneLoader([ASSETS], [SHADERS], ["skybox", "terrain", "water"])
    scene = loader.load(level)
    scene.instantiate(world)
    return SceneReloader(scene, loader, world, debounce=0.05, clock=clock)


def names(world: World) -> dict[str, int]:
    return {n.value: e for e, n in world.query_component(Name)}


def settle(reloader: SceneReloader, clock: Clock):
    """Poll as the frames would: once to notice, once after the quiet period."""
    assert reloader.poll() is None
    clock.now += 0.1
    return reloader.poll()


def test_nothing_happens_until_the_file_changes(level: Path, world: World):
    clock = Clock()
    reloader = start(level, world, clock)
    clock.now += 10.0
    assert reloader.poll() is None


def test_a_saved_edit_updates_the_world_in_place(level: Path, world: World):
    clock = Clock()
    reloader = start(level, world, clock)
    before = names(world)
    camera = world.component(before["camera"], Camera)
    camera.position[:] = (5.0, 6.0, 7.0)  # the player flew somewhere
    lamp = world.component(before["lamp"], Light)
    save(
        level,
        LEVEL.replace("radius = 300.0", "radius = 900.0").replace("fov = 45.0", "fov = 60.0")
        + '\n[[entities]]\nname = "lamp-2"\nlight = { radius = 10.0 }\n',
    )
    result = settle(reloader, clock)
    assert result is not None and result.ok and not result.passes_changed
    assert result.changes.added == ["lamp-2"]
    assert sorted(result.changes.updated) == ["camera", "lamp"]
    assert world.component(before["lamp"], Light) is lamp and lamp.radius == 900.0
    assert list(camera.position) == [5.0, 6.0, 7.0] and camera.fov == 60.0
    assert reloader.scene.entity("lamp").components["light"]["radius"] == 900.0


def test_a_broken_save_keeps_the_running_scene_and_says_why_once(
    level: Path, world: World, caplog: pytest.LogCaptureFixture
):
    clock = Clock()
    reloader = start(level, world, clock)
    lamp = world.component(names(world)["lamp"], Light)
    broken = LEVEL.replace("radius = 300.0", "radius = 300.0 ]")
    with caplog.at_level(logging.ERROR, logger="engine.scene.reload"):
        save(level, broken)
        result = settle(reloader, clock)
        assert result is not None and not result.ok
        assert f"{level}:16:" in result.error and "TOML syntax error" in result.error
        save(level, broken + "\n# same mistake, saved again\n")
        assert not settle(reloader, clock).ok
    assert caplog.text.count("TOML syntax error") == 1  # reported once, not every save
    assert lamp.radius == 300.0 and set(names(world)) == {"camera", "sky", "lamp"}

    save(level, LEVEL.replace("radius = 300.0", "radius = 5.0"))
    fixed = settle(reloader, clock)
    assert fixed.ok and reloader.error is None and lamp.radius == 5.0


def test_a_schema_error_or_a_missing_asset_is_rejected_too(level: Path, world: World):
    clock = Clock()
    reloader = start(level, world, clock)
    save(level, LEVEL.replace("cubemaps/sky", "cubemaps/skyy"))
    result = settle(reloader, clock)
    assert not result.ok and "entity 'sky': skybox.cubemap" in result.error
    assert "cubemaps/skyy" in result.error
    sky = reloader.scene.entity("sky").components["skybox"]["cubemap"]
    assert sky == "cubemaps/sky"


def test_a_failing_check_rejects_the_new_scene(level: Path, world: World):
    clock = Clock()
    reloader = start(level, world, clock)
    save(level, LEVEL.replace("radius = 300.0", "radius = 1.0"))

    def refuse(scene: Scene) -> None:
        raise TarnError("shader reflective.frag:3: broken")

    assert reloader.poll(check=refuse) is None
    clock.now += 0.1
    result = reloader.poll(check=refuse)
    assert not result.ok and "reflective.frag:3" in result.error
    assert world.component(names(world)["lamp"], Light).radius == 300.0


def test_a_new_pass_order_is_reported(level: Path, world: World):
    clock = Clock()
    reloader = start(level, world, clock)
    save(level, LEVEL.replace('["skybox", "terrain"]', '["skybox", "terrain", "water"]'))
    result = settle(reloader, clock)
    assert result.ok and result.passes_changed and not result.changes
    assert reloader.scene.passes == ["skybox", "terrain", "water"]


def test_entities_the_scene_did_not_make_survive_a_reload(level: Path, world: World):
    clock = Clock()
    reloader = start(level, world, clock)
    world.create_entity(Name("overlay"), Light(radius=1.0))  # not the scene's
    save(level, LEVEL.replace('name = "lamp"', 'name = "lamp-renamed"'))
    result = settle(reloader, clock)
    assert result.changes.removed == ["lamp"] and result.changes.added == ["lamp-renamed"]
    assert "overlay" in names(world)


def test_only_a_scene_from_a_file_can_be_watched(world: World):
    scene = loads_scene("[scene]\nname = 'x'\n", asset_roots=[ASSETS])
    with pytest.raises(SceneError, match="not loaded from a file"):
        SceneReloader(scene, SceneLoader([ASSETS]), world)
