"""Plugins from a temporary site: components, systems and passes; isolation; warnings once.

Each test writes a small plugin package and a ``.dist-info`` declaring its entry points
into a temporary folder put first on ``sys.path``: to the engine's discovery, that is an
installed package. Package names are fresh per test, so nothing imported lingers.
"""

from __future__ import annotations

import logging
import sys
import textwrap
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import esper
import pytest

from engine.errors import TarnError
from engine.plugins import Plugins, discover_plugins
from engine.scene import SceneLoadError
from engine.scene.runtime import pass_order, warn_undrawn
from engine.systems import order_systems
from tests.conftest import ASSETS, REPO, SHADERS
from tests.support.plugin_site import write_dist_info

COMPONENTS = '''
from dataclasses import dataclass
from typing import Annotated, Literal

from engine.components import PassMarker
from engine.fields import Doc, Range


@dataclass(eq=False)
class Beacon(PassMarker):
    """A beacon on a pole."""

    height: Annotated[float, Range(0.0, 10.0), Doc("pole height")] = 1.0
    colour: Literal["red", "green"] = "red"
'''
SYSTEMS = """
import esper


class Blink(esper.Processor):
    after = ("water_flow",)

    def process(self, clock):
        pass
"""
PASSES = """
from pathlib import Path

from engine.components import Material, Mesh, Transform
from engine.render.instancing import InstancedMeshPass
from {package}.components import Beacon


class BeaconPass(InstancedMeshPass):
    name = "{pass_name}"
    query = (Transform, Mesh, Material, Beacon)
    marker = Beacon
    programs = ("lit",)
    shader_folder = Path(__file__).resolve().parent / "shaders"
"""


@dataclass
class Plugin:
    name: str  # the distribution
    package: str
    table: str  # its component's scene table
    pass_name: str
    system: str


@pytest.fixture
def site(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    folder = tmp_path / "site"
    folder.mkdir()
    monkeypatch.syspath_prepend(str(folder))
    before = set(sys.modules)
    yield folder
    for name in set(sys.modules) - before:  # the plugin modules this test imported
        if name.startswith("tarn_test_"):
            del sys.modules[name]


def make_plugin(
    site: Path,
    broken: str | None = None,
    bad_entry: bool = False,
    breaks: str = "raise RuntimeError('the plugin author broke this module')",
    extra: dict[str, dict[str, str]] | None = None,
) -> Plugin:
    """Write a plugin package into ``site``; ``broken`` names a module that starts with
    ``breaks``; ``extra`` adds entry points (group -> name -> attribute of its package)."""
    tag = uuid.uuid4().hex[:8]
    plugin = Plugin(
        f"tarn-test-{tag}", f"tarn_test_{tag}", f"beacon_{tag}", f"beacons_{tag}", f"blink_{tag}"
    )
    package = site / plugin.package
    (package / "shaders").mkdir(parents=True)
    (package / "__init__.py").write_text("")
    sources = {
        "components": COMPONENTS,
        "systems": SYSTEMS,
        "passes": PASSES.format(package=plugin.package, pass_name=plugin.pass_name),
    }
    for module, text in sources.items():
        if module == broken:
            text = breaks + "\n" + text
        (package / f"{module}.py").write_text(textwrap.dedent(text))
    component = f"{plugin.package}.components:{'Beakon' if bad_entry else 'Beacon'}"
    groups = {
        "tarn.components": {plugin.table: component},
        "tarn.systems": {plugin.system: f"{plugin.package}.systems:Blink"},
        "tarn.render_passes": {plugin.pass_name: f"{plugin.package}.passes:BeaconPass"},
    }
    for group, entries in (extra or {}).items():
        groups[group].update({k: f"{plugin.package}.{v}" for k, v in entries.items()})
    write_dist_info(site, plugin.name, groups)
    return plugin


def scene_with(table: str | None = None, pass_name: str | None = None) -> str:
    passes = ["skybox", "lit"] + ([pass_name] if pass_name else [])
    text = f'[scene]\npasses = {passes!r}\n\n[[entities]]\nname = "camera"\ncamera = {{}}\n'
    if table:
        text += (
            '\n[[entities]]\nname = "pole"\ntransform = {}\nmesh = { kind = "cube" }\n'
            f'material = {{ program = "lit" }}\n{table} = {{ height = 2.0 }}\n'
        )
    return text


def test_a_plugin_adds_a_component_a_system_a_pass_and_a_shader_folder(site: Path):
    plugin = make_plugin(site)
    plugins = discover_plugins()
    assert plugin.table in plugins.schema and plugin.pass_name in plugins.passes
    assert plugins.systems[plugin.system].__name__ == "Blink"
    assert site / plugin.package / "shaders" in plugins.shader_roots
    assert "water_flow" in plugins.systems  # the engine's own, found the same way
    scene = plugins.loader([ASSETS], [SHADERS]).loads(
        scene_with(plugin.table, plugin.pass_name), source="p.toml"
    )
    beacon = scene.entity("pole").build(scene.schema)[-1]
    assert type(beacon).__name__ == "Beacon" and beacon.height == 2.0
    bad = scene_with(plugin.table).replace("height = 2.0", "height = 20.0")
    with pytest.raises(SceneLoadError) as caught:
        plugins.loader([ASSETS], [SHADERS]).loads(bad, source="p.toml")
    assert f"p.toml:13: entity 'pole': {plugin.table}.height: expected a number from 0 to 10" in (
        str(caught.value)
    )


@pytest.mark.parametrize(
    ("broken", "bad_entry", "reason"),
    [
        ("components", False, "failed to load: RuntimeError: the plugin author broke"),
        ("systems", False, "failed to load: RuntimeError: the plugin author broke"),
        (None, True, "failed to load: AttributeError"),
    ],
)
def test_a_broken_plugin_breaks_only_the_scenes_that_use_it(
    site: Path, caplog: pytest.LogCaptureFixture, broken: str | None, bad_entry: bool, reason: str
):
    plugin = make_plugin(site, broken=broken, bad_entry=bad_entry)
    with caplog.at_level(logging.WARNING):
        plugins = discover_plugins()
    said = [r.getMessage() for r in caplog.records if plugin.name in r.getMessage()]
    assert len(said) == 1, said  # one warning, naming the plugin and the entry point
    assert reason in said[0] and "=" in said[0] and plugin.package in said[0]
    # Whichever part broke, the whole plugin is set aside: no half-working buoys.
    assert plugin.table not in plugins.schema and plugin.pass_name not in plugins.passes
    assert plugin.system not in plugins.systems

    loader = plugins.loader([ASSETS], [SHADERS])
    assert loader.loads(scene_with(), source="plain.toml").names() == ["camera"]
    for text in (scene_with(table=plugin.table), scene_with(pass_name=plugin.pass_name)):
        with pytest.raises(SceneLoadError) as caught:
            loader.loads(text, source="uses.toml")
        message = str(caught.value)
        assert f"plugin {plugin.name}" in message and "uses.toml" in message


def test_a_pass_discovered_without_the_game_skips_a_broken_plugin(site: Path, caplog):
    from engine.render.pipeline import Pipeline, discover_passes

    plugin = make_plugin(site, broken="passes")
    with caplog.at_level(logging.WARNING):
        found = discover_passes()
    assert plugin.pass_name not in found and "lit" in found
    assert any(plugin.pass_name in r.getMessage() for r in caplog.records)
    assert Pipeline.build(["skybox", "lit"], found).names == ["lit", "skybox"]


def test_systems_run_in_tie_then_priority_order():
    def system(name: str, after=(), before=(), priority=0) -> type[esper.Processor]:
        attributes = {"after": after, "before": before, "priority": priority}
        return type(name, (esper.Processor,), {**attributes, "process": lambda self, c: None})

    registry = {
        "camera_follow": system("Follow", after=("physics",)),
        "physics": system("Physics", priority=10),
        "audio": system("Audio", priority=20),
        "particles": system("Particles", before=("physics",)),
        "water_flow": system("Flow"),
    }
    order = order_systems(registry)
    assert order.index("particles") < order.index("physics") < order.index("camera_follow")
    assert order[0] == "audio"  # the highest priority, with nothing tied before it
    registry["physics"] = system("Physics", after=("camera_follow",))
    with pytest.raises(TarnError, match="cycle: .*camera_follow.*physics"):
        order_systems(registry)


def test_an_entity_whose_pass_is_missing_is_warned_about_once(
    caplog: pytest.LogCaptureFixture,
):
    plugins: Plugins = discover_plugins()
    text = """
[scene]
passes = ["skybox", "terrain"]

[[entities]]
name = "camera"
camera = {}

[[entities]]
name = "globe"
transform = {}
mesh = { kind = "sphere" }
material = { program = "lit" }
"""
    for name in ("pond", "lake", "mere"):
        text += f"""
[[entities]]
name = "{name}"
transform = {{}}
mesh = {{ kind = "quad" }}
material = {{ program = "water", cubemaps = {{ u_cube = "cubemaps/sky" }} }}
water = {{}}
"""
    scene = plugins.loader([ASSETS], [SHADERS]).loads(text, source="ponds.toml")
    said: set[str] = set()
    with caplog.at_level(logging.WARNING):
        for _ in range(3):  # a scene reload that changes nothing says nothing again
            warn_undrawn(scene, pass_order(scene, plugins.passes), plugins.passes, said)
    lines = [r.getMessage() for r in caplog.records]
    water = [line for line in lines if "'water'" in line]
    assert len(water) == 1 and "3 entities ('pond', 'lake', 'mere')" in water[0]
    lit = [line for line in lines if "'lit'" in line]
    assert len(lit) == 1 and "entity ('globe')" in lit[0]
    assert len(lines) == 2


# ---- isolation: a name clash, an exit at import -------------------------------------------

SKY = """
from engine.render.pass_base import RenderPass


class MySky(RenderPass):
    name = "skybox"

    def render(self, frame):
        raise RuntimeError("never drawn: the engine's skybox is kept")
"""


def test_a_plugin_cannot_take_a_built_in_name(site: Path, caplog: pytest.LogCaptureFixture):
    """Its entries come first on the path, as an installed plugin's may: the engine's
    skybox pass, transform table and water_flow system are kept all the same, each clash
    is one warning naming the plugin and the engine, and the plugin's own entries work."""
    from engine.render.passes.skybox import SkyboxPass
    from engine.systems import WaterFlowSystem

    tag = uuid.uuid4().hex[:8]
    (site / f"tarn_test_sky_{tag}.py").write_text(textwrap.dedent(SKY))
    plugin = make_plugin(
        site,
        extra={
            "tarn.render_passes": {"skybox": "passes:BeaconPass"},
            "tarn.components": {"transform": "components:Beacon"},
            "tarn.systems": {"water_flow": "systems:Blink"},
        },
    )
    with caplog.at_level(logging.WARNING):
        plugins = discover_plugins()
    assert plugins.passes["skybox"] is SkyboxPass
    assert plugins.systems["water_flow"] is WaterFlowSystem
    assert plugins.schema["transform"].cls.__module__ == "engine.components"
    assert plugin.pass_name in plugins.passes and plugin.table in plugins.schema
    assert plugin.system in plugins.systems
    assert plugins.broken_plugins == [] and plugins.unusable_passes == {}
    said = [r.getMessage() for r in caplog.records if plugin.name in r.getMessage()]
    assert len(said) == 3, said
    for name in ("skybox", "transform", "water_flow"):
        line = next(line for line in said if f"registers {name!r}" in line)
        assert "which tarn-engine already registers: the engine's own is kept" in line
    scene = plugins.loader([ASSETS], [SHADERS]).load(REPO / "game" / "levels" / "demo.toml")
    assert "skybox" in scene.passes


def test_two_plugins_with_one_name_keep_the_first_and_both_plugins(site: Path, caplog):
    """The plugin whose name sorts first keeps the name, whatever order they are found
    in; the other keeps the rest of its entries."""
    one = make_plugin(site)
    other = make_plugin(site, extra={"tarn.systems": {one.system: "systems:Blink"}})
    # ``other`` registers ``one``'s system name too: the one named first keeps it
    first, second = sorted([one, other], key=lambda p: p.name)
    first_system = one.system
    with caplog.at_level(logging.WARNING):
        plugins = discover_plugins()
    assert plugins.systems[first_system].__module__ == f"{first.package}.systems"
    assert second.pass_name in plugins.passes and second.system in plugins.systems
    said = [r.getMessage() for r in caplog.records if second.name in r.getMessage()]
    assert len(said) == 1 and f"which {first.name} already registers" in said[0], said


@pytest.mark.parametrize(
    ("breaks", "reason"),
    [
        ("import sys\nsys.exit(0)", "its import called sys.exit(0)"),
        ("raise SystemExit", "its import called sys.exit()"),
        ("raise KeyboardInterrupt", "its import raised KeyboardInterrupt"),
    ],
    ids=["sys.exit(0)", "SystemExit", "KeyboardInterrupt"],
)
def test_a_plugin_that_exits_at_import_is_a_broken_plugin(
    site: Path, caplog: pytest.LogCaptureFixture, breaks: str, reason: str
):
    plugin = make_plugin(site, broken="passes", breaks=breaks)
    with caplog.at_level(logging.WARNING):
        plugins = discover_plugins()
    assert plugins.broken_plugins == [plugin.name]
    said = [r.getMessage() for r in caplog.records if plugin.name in r.getMessage()]
    assert len(said) == 1 and f"failed to load: PluginBailed: {reason}" in said[0], said
    assert "skybox" in plugins.passes and plugin.system not in plugins.systems
