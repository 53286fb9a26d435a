"""The game-facing API without GL: input actions and edges, stages and per-scene systems,
commands and spawning, events, fixed steps, the follow rig and the ground lookups."""

from __future__ import annotations

from types import SimpleNamespace

import esper
import numpy as np
import pytest

from engine.clock import SceneClock
from engine.components import Camera, Follow, Mesh, Name, Terrain, Transform, Water
from engine.errors import SceneError, TarnError
from engine.follow_camera import FollowCameraSystem
from engine.gameplay.commands import Commands
from engine.gameplay.context import FrameContext
from engine.gameplay.events import Events
from engine.gameplay.ground import WorldGround
from engine.gameplay.runner import SystemRunner
from engine.gameplay.stages import band_priority, stage_of_priority
from engine.input import InputState
from engine.input_map import parse_bindings
from engine.scene.loader import SceneLoader
from engine.systems import install_systems
from engine.world import World

CELL, SCALE = 16.0, 1.0
SLOPE = np.tile(np.arange(33, dtype=np.float32), (33, 1))  # rises 1 step a column, along +x


@pytest.fixture
def world():
    w = World()
    yield w
    w.delete()


def context(world: World, state: InputState | None = None, **kw) -> FrameContext:
    return FrameContext(world, SceneClock(), state or InputState(), Commands(world), Events(), **kw)


# ---- input -----------------------------------------------------------------------------


def test_a_pressed_action_is_pressed_for_exactly_one_frame_and_held_until_released():
    state = InputState()
    state.key_down("w")
    state.begin_frame(0.016)
    assert state.was_pressed("forward") and state.is_held("forward")
    state.end_frame()
    state.key_down("w")  # auto-repeat: not pressed again
    state.begin_frame(0.016)
    assert not state.was_pressed("forward") and state.is_held("forward")
    state.end_frame()
    state.key_up("w")
    state.begin_frame(0.016)
    assert state.was_released("forward") and not state.is_held("forward")
    state.end_frame()
    state.begin_frame(0.016)
    assert not state.was_released("forward")


def test_a_tap_between_two_frames_is_both_pressed_and_released():
    state = InputState()
    state.key_down("space")
    state.key_up("space")
    state.begin_frame(0.016)
    assert state.was_pressed("up") and state.was_released("up") and not state.is_held("up")


def test_scene_bindings_rebind_actions_and_keep_the_rest():
    bindings = parse_bindings({"jump": ["j", "gamepad:a"], "forward": "i"})
    state = InputState(bindings=bindings)
    state.key_down("j")
    assert state.is_held("jump")
    state.key_down("w")
    assert not state.is_held("forward")  # forward now means i only
    state.key_down("i")
    assert state.is_held("forward")
    state.key_down("lshift")
    assert state.is_held("fast")  # untouched defaults stay


def test_an_action_stays_held_while_any_of_its_keys_is():
    state = InputState()
    state.key_down("w")
    state.key_down("up")
    state.key_up("w")
    assert state.is_held("forward")
    state.key_up("up")
    assert not state.is_held("forward")


def test_axes_from_keys_and_a_gamepad_stick_past_its_dead_zone():
    bindings = parse_bindings(
        {"turn": {"axis": ["a", "d"], "gamepad": "gamepad:leftx", "dead_zone": 0.2}}
    )
    state = InputState(bindings=bindings)
    assert state.axis("turn") == 0.0
    state.key_down("d")
    assert state.axis("turn") == 1.0
    state.key_down("a")
    assert state.axis("turn") == 0.0
    state.release_all()
    state.set_gamepad_axis("gamepad:leftx", 0.1)
    assert state.axis("turn") == 0.0  # inside the dead zone
    state.set_gamepad_axis("gamepad:leftx", -0.6)
    assert state.axis("turn") == pytest.approx(-0.5)


def test_a_wrong_key_name_says_what_it_should_be():
    with pytest.raises(TarnError, match=r"'spcae'.*did you mean 'space'"):
        parse_bindings({"jump": "spcae"})


def test_a_scene_with_a_bad_input_table_fails_to_load_naming_it():
    text = '[input]\njump = "spcae"\n[[entities]]\nname = "c"\ncamera = {}\n'
    with pytest.raises(SceneError, match="spcae"):
        SceneLoader(check_assets=False).loads(text)


def test_the_pointer_position_is_kept_and_look_motion_only_while_captured():
    state = InputState()
    state.move_mouse(5.0, 3.0, 100.0, 50.0)
    assert (state.mouse_x, state.mouse_y) == (100.0, 50.0)
    assert (state.mouse_dx, state.mouse_dy) == (0.0, 0.0)
    state.key_down("mouse:left")
    assert state.mouse_buttons == {"left"}


def test_a_pointer_camera_never_captures_the_mouse(world):
    from engine.controls import Controls

    world.create_entity(Camera(mouse="pointer"))
    captured: list[bool] = []
    app = SimpleNamespace(
        world=world,
        input=InputState(),
        overlay=SimpleNamespace(help=True),
        window=SimpleNamespace(set_exclusive_mouse=captured.append),
        notify=lambda message: None,
        quit=lambda: None,
        request_screenshot=lambda: None,
        toggle_msaa=lambda: None,
    )
    controls = Controls(app)  # type: ignore[arg-type]
    controls.key_down("w")
    controls.button_down("left", 10, 20)
    assert not app.input.captured and captured == []
    assert app.input.is_held("mouse:left") and (app.input.mouse_x, app.input.mouse_y) == (10, 20)


# ---- stages and per-scene systems ------------------------------------------------------


def test_stages_are_priority_bands_in_frame_order():
    assert (
        band_priority("input", 0) > band_priority("update", 0) > band_priority("before_render", 0)
    )
    assert stage_of_priority(band_priority("late_update", 3)) == "late_update"
    assert stage_of_priority(-100) == "before_render"  # below every band: the last stage


class Log:
    def __init__(self):
        self.calls: list[str] = []


def _system(name: str, log: Log, **attributes):
    def process(self, ctx):
        log.calls.append(name)

    return type(name, (esper.Processor,), {"process": process, **attributes})


def test_systems_run_by_stage_whatever_order_they_were_registered_in(world):
    log = Log()
    registry = {
        "late": _system("Late", log, stage="late_update", requires=()),
        "first": _system("First", log, stage="input", requires=()),
        "middle": _system("Middle", log, requires=()),
    }
    install_systems(world, registry)
    runner = SystemRunner(world, {cls: n for n, cls in registry.items()}, listed=registry)
    runner.run(context(world))
    assert log.calls == ["First", "Middle", "Late"]


def test_a_plugin_system_runs_only_in_scenes_that_list_it_or_hold_what_it_requires(world):
    log = Log()
    registry = {
        "listed_only": _system("ListedOnly", log),
        "waterish": _system("Waterish", log, requires=("water",)),
    }
    install_systems(world, registry)
    names = {cls: n for n, cls in registry.items()}
    from engine.scene.schema import BUILTIN

    SystemRunner(world, names, schema=BUILTIN).run(context(world))
    assert log.calls == []  # neither listed, and no water
    world.create_entity(Water())
    SystemRunner(world, names, schema=BUILTIN).run(context(world))
    assert log.calls == ["Waterish"]
    SystemRunner(world, names, listed=["listed_only"], schema=BUILTIN).run(context(world))
    assert log.calls == ["Waterish", "ListedOnly", "Waterish"]


def test_fixed_update_runs_the_steps_scene_time_owes(world):
    log = Log()
    registry = {"physics": _system("Physics", log, stage="fixed_update", requires=())}
    install_systems(world, registry)
    runner = SystemRunner(world, {cls: n for n, cls in registry.items()}, listed=registry)
    ctx = context(world, fixed_timestep=0.01)
    for dt in (0.025, 0.025, 0.0):  # 2.5 steps, then 2.5 more (the half steps add up)
        ctx.clock.advance(dt)
        runner.run(ctx)
    assert log.calls == ["Physics"] * 5


# ---- commands, spawning and events -----------------------------------------------------

SCENE = """
[prefabs.crate]
transform = { position = [0, 0, 0], scale = [2, 2, 2] }
mesh = { kind = "cube" }
material = { program = "lit", colour = [0.8, 0.5, 0.2, 1.0] }

[[entities]]
name = "cam"
camera = {}

[[entities]]
name = "crate-a"
prefab = "crate"
transform = { position = [5, 1, -3] }
"""


def test_a_prefab_spawned_from_code_equals_the_same_entity_in_the_scene_file(world):
    loader = SceneLoader(check_assets=False)
    scene = loader.loads(SCENE)
    expected = scene.entity("crate-a").build(scene.schema)

    def build(prefab, name, tables):
        table = {"name": name, "prefab": prefab, **tables}
        return loader.entity(scene, table).build(scene.schema)

    commands = Commands(world, build)
    spawned = commands.spawn("crate", name="crate-a", transform={"position": [5, 1, -3]})
    assert spawned.entity is None  # deferred until the stage ends
    commands.apply()
    made = world.components_for_entity(spawned.entity)
    assert [type(c) for c in made] == [type(c) for c in expected]
    for got, want in zip(made, expected, strict=True):
        assert scene.schema.spec_for(got) is None or scene.schema.spec_for(got).dump(
            got
        ) == scene.schema.spec_for(want).dump(want)


def test_a_wrong_override_is_the_scene_files_error(world):
    loader = SceneLoader(check_assets=False)
    scene = loader.loads(SCENE)
    commands = Commands(
        world, lambda p, n, t: loader.entity(scene, {"name": n, "prefab": p, **t}).build()
    )
    with pytest.raises(SceneError, match="scale"):
        commands.spawn("crate", transform={"scale": [0, 1, 1]})
    with pytest.raises(SceneError, match="prefab"):
        commands.spawn("barrel")


def test_despawn_is_deferred_and_hands_over_what_went(world):
    gone: list[int] = []

    def on_despawn(entities, delete):
        gone.extend(entities)
        delete()

    commands = Commands(world, on_despawn=on_despawn)
    entity = world.create_entity(Name("x"), Transform())
    commands.despawn(entity)
    commands.despawn(entity)  # twice is once
    assert world.entity_exists(entity)
    commands.apply()
    assert gone == [entity] and not world.entity_exists(entity)


class Hit:
    def __init__(self, n: int):
        self.n = n


def test_each_reader_reads_an_event_once_and_it_lives_until_the_next_frame_ends():
    events = Events()
    events.send(Hit(1))
    assert [e.n for e in events.read(Hit, "a")] == [1]
    assert events.read(Hit, "a") == []
    events.next_frame()
    assert [e.n for e in events.read(Hit, "b")] == [1]  # a reader that runs before the sender
    events.next_frame()
    assert events.read(Hit, "c") == []


# ---- the follow rig and the ground -----------------------------------------------------


def slope_world(world: World) -> None:
    world.create_entity(
        Terrain(),
        Mesh("heightmap", "slope.raw", {"cell_size": CELL, "height_scale": SCALE}),
        Transform(),
    )


def test_the_follow_camera_trails_its_target_and_never_goes_under_the_ground(world):
    slope_world(world)
    player = Transform(position=(200.0, 0.0, 200.0))
    world.create_entity(Name("player"), player)
    camera = Camera()
    follow = Follow(target="player", offset=(0.0, -50.0, 10.0), smoothing=0.0, clearance=2.0)
    world.create_entity(camera, follow)
    resources = SimpleNamespace(heightmap={"slope.raw": SLOPE}.__getitem__)
    system = FollowCameraSystem(world, lambda: resources)  # type: ignore[arg-type,return-value]
    system.process(SimpleNamespace(dt=1 / 60))
    ground = 200.0 / CELL * SCALE
    assert camera.position[1] == pytest.approx(ground + 2.0)  # offset asked for under it
    assert camera.position[0] == pytest.approx(200.0) and camera.position[2] == pytest.approx(210)
    assert camera.pitch < 0  # aimed down at the target (1.5 above its origin)


def test_the_follow_offset_turns_with_the_target_and_eases_towards_it(world):
    player = Transform(position=(0.0, 0.0, 0.0), rotation=(0.0, 90.0, 0.0))
    world.create_entity(Name("player"), player)
    camera = Camera()
    world.create_entity(camera, Follow(target="player", offset=(0.0, 0.0, 10.0), smoothing=0.5))
    system = FollowCameraSystem(world)
    system.process(SimpleNamespace(dt=0.1))  # the first frame snaps
    assert camera.position == pytest.approx([10.0, 0.0, 0.0], abs=1e-5)  # behind, turned
    assert camera.yaw == pytest.approx(90.0)  # looks along -x, where the player faces
    player.position = (0.0, 0.0, -100.0)
    system.process(SimpleNamespace(dt=0.5))
    assert -100.0 < camera.position[2] < 0.0  # on its way, not there


def test_ground_lookups_are_vectorised_and_nan_off_the_terrain(world):
    slope_world(world)
    water = Transform(position=(100.0, 20.0, 100.0), rotation=(-90.0, 0.0, 0.0), scale=(50, 50, 1))
    world.create_entity(water, Water())
    ground = WorldGround(world, {"slope.raw": SLOPE}.__getitem__)
    ground.refresh()
    x = np.array([0.0, 160.0, 320.0, 10_000.0])
    z = np.full(4, 100.0)
    assert np.allclose(ground.height(x, z)[:3], x[:3] / CELL * SCALE)
    assert np.isnan(ground.height(x, z)[3])
    normal = ground.normal(160.0, 100.0)
    assert normal == pytest.approx(np.array([-1.0, 16.0, 0.0]) / np.hypot(1.0, 16.0))
    assert ground.water_level(100.0, 100.0) == pytest.approx(20.0)
    assert np.isnan(ground.water_level(0.0, 0.0))
    assert ground.water_depth(100.0, 100.0) == pytest.approx(20.0 - 100.0 / CELL)
    low, high = ground.bounds()
    assert low == pytest.approx([0.0, 0.0]) and high == pytest.approx([32 * CELL, 32 * CELL])


# ---- gamepads and plugin bindings -----------------------------------------------------


class PadTarget:
    def __init__(self, state: InputState) -> None:
        self.state = state

    def key_down(self, name: str) -> None:
        self.state.key_down(name)

    def key_up(self, name: str) -> None:
        self.state.key_up(name)

    def set_axis(self, name: str, value: float) -> None:
        self.state.set_gamepad_axis(name, value)


def test_gamepad_buttons_sticks_and_dpad_reach_actions_and_axes():
    from engine.gamepads import GamepadHandlers

    bindings = parse_bindings(
        {"jump": "gamepad:a", "move": {"axis": ["s", "w"], "gamepad": "gamepad:lefty"}}
    )
    state = InputState(bindings=bindings)
    pad = GamepadHandlers(PadTarget(state))
    pad.on_button_press(None, "a")
    assert state.is_held("jump")
    pad.on_button_release(None, "a")
    assert not state.is_held("jump")
    pad.on_stick_motion(None, "leftstick", (0.0, 1.0))
    assert state.axis("move") == pytest.approx(1.0)
    pad.on_dpad_motion(None, (0.0, 1.0))
    assert state.is_held("gamepad:dpup")
    pad.on_dpad_motion(None, (-1.0, 0.0))
    assert state.is_held("gamepad:dpleft") and not state.is_held("gamepad:dpup")


def test_a_plugin_binds_its_actions_and_the_scene_overrides_them():
    from engine.input_map import plugin_bindings

    class Jumper(esper.Processor):
        bindings = {"jump": ["space"], "dash": "e"}

    base = plugin_bindings([Jumper])
    assert base.keys_for("jump") == {"space"} and base.keys_for("forward") == {"w", "up"}
    scene = parse_bindings({"jump": "j"}, base=base)
    assert scene.keys_for("jump") == {"j"} and scene.keys_for("dash") == {"e"}


def test_a_plugin_system_with_bad_bindings_is_a_broken_plugin():
    from engine.errors import PluginError
    from engine.systems import _system_class

    class Bad(esper.Processor):
        bindings = {"jump": "spacebar"}

    with pytest.raises(PluginError, match="spacebar"):
        _system_class(SimpleNamespace(value="pkg:Bad"), Bad)  # type: ignore[arg-type]


def test_a_plugin_system_that_raises_is_switched_off_named_until_the_scene_reloads(world, caplog):
    calls: list[int] = []

    class Flaky(esper.Processor):
        requires = ()

        def process(self, ctx):
            calls.append(1)
            raise ValueError("boom")

    from engine.steps import Contained

    install_systems(world, {"flaky": Flaky})
    runner = SystemRunner(world, {Flaky: "flaky"})
    contained = Contained()
    for _ in range(3):
        runner.run(context(world), contained.run)
    assert len(calls) == 1  # switched off after the first failure
    (message,) = contained.failed.values()
    assert message.startswith("system 'flaky' (module ") and "ValueError: boom" in message
    runner.reset(())
    runner.run(context(world), contained.run)
    assert len(calls) == 2  # a reloaded scene tries it again
