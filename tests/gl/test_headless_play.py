"""Games tested headless: the window's own frame loop over EGL, driven by an input script.

The same script gives the same frames; a script's key moves the fly camera exactly as far
as the fixed step says; a system spawns from a prefab and despawns, and what nothing uses
any more is released.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import esper
import numpy as np
import pytest
from PIL import Image

from engine.app import App, AppOptions
from engine.components import Camera
from engine.gameplay import Clicked
from engine.input_script import InputScript, ScreenshotsAt, ScriptPlayer
from engine.plugins import discover_plugins
from engine.world import World
from game import paths
from game.play import PlayOptions, run_play
from game.still import DEFAULT_SCENE

SCRIPT = """
fps = 30
[[events]]
at = 0.0
key = "w"
[[events]]
at = 0.4
key = "w"
state = "up"
[[events]]
at = 0.5
key = "d"
state = "tap"
"""

SCENE = """
[scene]
name = "spawner"
passes = ["skybox", "lit"]

[prefabs.ball]
transform = { scale = [5.0, 5.0, 5.0] }
mesh = { kind = "sphere" }
material = { program = "lit", textures = { u_diffuse = "textures/crate.png" } }

[[entities]]
name = "camera"
camera = { position = [0.0, 0.0, 60.0], controller = "none" }

[[entities]]
name = "sky"
skybox = { cubemap = "cubemaps/sky" }
"""


def test_an_input_script_gives_the_same_frames_twice(tmp_path: Path):
    script = tmp_path / "walk.toml"
    script.write_text(SCRIPT, encoding="utf-8")
    shots = []
    for run in range(2):
        shot = tmp_path / f"run{run}.png"
        status = run_play(
            PlayOptions(
                size=(160, 90),
                frames=24,
                headless=True,
                input_script=script,
                screenshots_at=[(24, shot)],
                hot_reload=False,
            )
        )
        assert status == 0
        shots.append(np.asarray(Image.open(shot)))
    assert np.array_equal(shots[0], shots[1])
    start = np.asarray(Image.open(tmp_path / "run0.png"))
    assert start.std() > 5  # a picture, not a blank


def scripted_app(tmp_path: Path, text: str, frames: int, scene_text: str | None = None) -> App:
    plugins = discover_plugins()
    loader = plugins.loader([paths.ASSETS], [paths.SHADERS])
    if scene_text is None:
        scene = loader.load(DEFAULT_SCENE)
    else:
        (tmp_path / "scene.toml").write_text(scene_text, encoding="utf-8")
        scene = loader.load(tmp_path / "scene.toml")
    world = World()
    scene.instantiate(world)
    script = InputScript.parse(tomllib.loads(text))
    app = App(
        world,
        scene.finder(),
        [paths.SHADERS],
        AppOptions(
            size=(96, 54), headless=True, max_frames=frames, fixed_dt=script.dt, show_help=False
        ),
        plugins=plugins,
        scene=scene,
        loader=loader,
    )
    app.add_between_frames(ScriptPlayer(script, lambda: app.controls))
    return app


def test_a_held_key_moves_the_fly_camera_by_speed_times_the_fixed_steps(tmp_path: Path):
    app = scripted_app(tmp_path, SCRIPT, frames=20)
    camera = next(c for _, c in app.world.query_component(Camera) if c.active)
    z0 = float(camera.position[2])
    try:
        assert app.run() == 0
    finally:
        app.world.delete()
    # W from 0.0 to 0.4 s: pressed for the frames covering (0, 0.4], 12 steps of 1/30 s.
    assert z0 - float(camera.position[2]) == pytest.approx(400.0 * 12 / 30, abs=1e-2)


class SpawnThenDespawn(esper.Processor):
    """Spawns a ball on frame 2, despawns it on frame 5."""

    requires = ()

    def __init__(self) -> None:
        super().__init__()
        self.spawned = None
        self.stats: list[int] = []

    def process(self, ctx) -> None:
        if ctx.frame == 2:
            self.spawned = ctx.spawn("ball", name="ball-1", transform={"position": [0, 0, 0]})
        if ctx.frame == 5 and self.spawned is not None:
            ctx.despawn(self.spawned.entity)


def test_a_system_spawns_a_prefab_and_its_despawn_releases_what_nothing_else_uses(tmp_path):
    app = scripted_app(tmp_path, "fps = 30", frames=8, scene_text=SCENE)
    system = SpawnThenDespawn()
    textures: list[int] = []
    app.world.add_processor(system, priority=25_000)  # the update stage's band
    app.add_between_frames(lambda a: textures.append(a.resources.stats()["textures"]["count"]))
    app.add_between_frames(ScreenshotsAt([(4, tmp_path / "ball.png")]))
    try:
        assert app.run() == 0
        assert app.world.entity_named("ball-1") is None
    finally:
        app.world.delete()
    assert system.spawned is not None and system.spawned.entity is not None
    assert max(textures) > textures[-1]  # the crate texture came with the ball and went
    picture = np.asarray(Image.open(tmp_path / "ball.png")).astype(int)
    centre = picture[20:34, 40:56]
    assert centre.std() > 3 or abs(centre.mean() - picture[:8].mean()) > 10  # the ball shows


class ClickLog(esper.Processor):
    requires = ()

    def __init__(self) -> None:
        super().__init__()
        self.clicks: list = []

    def process(self, ctx) -> None:
        self.clicks += ctx.read(Clicked)


def test_a_click_is_an_event_naming_what_is_under_the_pointer(tmp_path: Path):
    script = """
fps = 30
[[events]]
at = 0.1
mouse = [48, 10]
[[events]]
at = 0.1
click = "left"
[[events]]
at = 0.2
mouse = [48, 53]
[[events]]
at = 0.2
click = "right"
"""
    app = scripted_app(tmp_path, script, frames=10)
    camera = next(c for _, c in app.world.query_component(Camera) if c.active)
    camera.controller, camera.mouse, camera.pitch = "none", "pointer", -20.0
    log = ClickLog()
    app.world.add_processor(log, priority=25_000)
    try:
        assert app.run() == 0
    finally:
        app.world.delete()
    assert [c.button for c in log.clicks] == ["left", "right"]
    low, high = log.clicks
    assert low.hit is not None and low.hit.kind == "terrain"  # low in the view
    assert high.hit is None  # the sky, at the top edge


OTHER = SCENE.replace('name = "spawner"', 'name = "other"').replace(
    'name = "sky"', 'name = "sky-2"'
)


class Switcher(esper.Processor):
    """Asks for a scene switch on frame 2 (to ``target``)."""

    requires = ()

    def __init__(self, target: Path) -> None:
        super().__init__()
        self.target = target

    def process(self, ctx) -> None:
        if ctx.frame == 2:
            ctx.load_scene(self.target)


def test_a_system_switches_scenes_and_a_broken_one_keeps_the_game(tmp_path: Path, caplog):
    good = tmp_path / "other.toml"
    good.write_text(OTHER, encoding="utf-8")
    app = scripted_app(tmp_path, "fps = 30", frames=6, scene_text=SCENE)
    app.world.add_processor(Switcher(good), priority=25_000)
    try:
        assert app.run() == 0
        assert app.world.entity_named("sky-2") is not None
        assert app.world.entity_named("sky") is None
        assert app.scene is not None and app.scene.name == "other"
    finally:
        app.world.delete()
    broken = tmp_path / "broken.toml"
    broken.write_text(SCENE.replace("sphere", "spear"), encoding="utf-8")
    app = scripted_app(tmp_path, "fps = 30", frames=6, scene_text=SCENE)
    app.world.add_processor(Switcher(broken), priority=25_000)
    try:
        assert app.run() == 0  # played on
        assert app.world.entity_named("sky") is not None
        errors = [r.getMessage() for r in caplog.records if r.levelname == "ERROR"]
        assert len(errors) == 1 and "broken.toml:6" in errors[0] and "'spear'" in errors[0]
        assert "Traceback" not in caplog.text
    finally:
        app.world.delete()


BROKEN_PREFAB = SCENE.replace(
    "[prefabs.ball]",
    '[prefabs.bad]\nmesh = { kind = "cube" }\nmaterial = { program = "lit", '
    'textures = { u_diffuse = "cut.png" } }\ntransform = {}\n\n[prefabs.ball]',
)


class SpawnBad(esper.Processor):
    requires = ()

    def process(self, ctx) -> None:
        if ctx.frame == 1:
            ctx.spawn("bad", name="bad-1")


def test_a_spawned_prefab_whose_texture_does_not_load_is_the_systems_error(tmp_path, caplog):
    (tmp_path / "cut.png").write_bytes(b"\\x89PNG\\r\\n\\x1a\\n" + b"\\0" * 20)  # truncated
    app = scripted_app(tmp_path, "fps = 30", frames=5, scene_text=BROKEN_PREFAB)
    app.world.add_processor(SpawnBad(), priority=25_000)
    try:
        assert app.run() == 0  # played every frame
        assert app.frames == 5 and app.world.entity_named("bad-1") is None
    finally:
        app.world.delete()
    errors = [r.getMessage() for r in caplog.records if r.levelname == "ERROR"]
    assert len(errors) == 1 and "cut.png" in errors[0] and "bad-1" in errors[0], errors
