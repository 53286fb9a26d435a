"""Loading scene files: the shipped levels, prefabs and overrides, defaults, paths, passes."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pytest

from engine.components import (
    Camera,
    Light,
    Material,
    Name,
    Prefab,
    ReflectionProbe,
    Reflective,
    Transform,
    Water,
)
from engine.errors import SceneError
from engine.render.pass_base import RenderPass
from engine.scene import Scene, load_scene, loads_scene, world_snapshot
from engine.scene.runtime import build_pipeline, pass_order
from engine.world import World
from game import demo
from tests.conftest import ASSETS, REPO, SHADERS

LEVELS = REPO / "game" / "levels"
PASSES = ["skybox", "terrain", "water", "reflective"]


def load(text: str, **kwargs) -> Scene:
    kwargs.setdefault("asset_roots", [ASSETS])
    kwargs.setdefault("shader_roots", [SHADERS])
    kwargs.setdefault("passes", PASSES)
    return loads_scene(textwrap.dedent(text), source="test.toml", **kwargs)


def level(name: str) -> Scene:
    return load_scene(LEVELS / name, asset_roots=[ASSETS], shader_roots=[SHADERS])


def test_demo_scene_is_the_demo_level_entity_for_entity(world: World):
    level("demo.toml").instantiate(world)
    coded = World()
    try:
        demo.build_demo(coded)
        assert world_snapshot(world) == world_snapshot(coded)
    finally:
        coded.delete()


def test_demo_scene_header():
    scene = level("demo.toml")
    assert scene.name == "demo"
    assert scene.passes == [
        "sun_shadows",
        "planar_reflection",
        "skybox",
        "terrain",
        "scene_depth",
        "water",
    ]
    assert scene.resources.cubemaps == ["cubemaps/sky"]
    assert scene.names() == ["camera", "sky", "daylight", "sun-lamp", "terrain", "water"]
    assert scene.asset_roots[0] == LEVELS.resolve()  # paths start at the scene's folder


def test_gallery_has_every_new_kind_of_entity(world: World):
    names = level("gallery.toml").instantiate(world)
    waters = [t for _, (t, _w) in world.query(Transform, Water)]
    assert len(waters) == 2 and len({float(t.position[1]) for t in waters}) == 2
    cubes = {
        world.component(names[n], Material).cubemaps["u_cube"]
        for n in ("mirror", "portal", "chrome-sphere")
    }
    assert cubes == {"cubemaps/sunset", "probe:chrome-sphere"}  # the sphere's own probe
    assert world.component(names["chrome-sphere"], ReflectionProbe).update == "once"
    assert world.component(names["portal"], Reflective).mode == "portal"
    columns = [e for e, p in world.query_component(Prefab) if p.name == "column"]
    assert len(columns) == 6
    assert len(list(world.query_component(Light))) == 4


def test_prefab_instances_share_the_template_and_override_fields():
    scene = level("gallery.toml")
    first, tall = scene.entity("column-1"), scene.entity("column-6")
    assert first.prefab == tall.prefab == "column"
    assert first.components["material"] == tall.components["material"]
    assert first.components["transform"]["scale"] == [14.0, 70.0, 14.0]  # from the prefab
    assert tall.components["transform"]["scale"] == [14.0, 100.0, 14.0]  # overridden
    assert first.components["transform"]["position"] != tall.components["transform"]["position"]
    red = scene.entity("lamp-red").components["light"]
    assert red["radius"] == 520.0 and red["colour"] == [1.0, 0.25, 0.2, 1.0]
    assert scene.entity("lamp-amber").components["light"]["radius"] == 700.0


def test_override_replaces_a_whole_field_and_false_drops_a_component():
    scene = load(
        """
        [prefabs.ball]
        transform = { position = [1, 2, 3], scale = [2, 2, 2] }
        mesh = { kind = "sphere" }
        reflective = {}

        [prefabs.ball.material]
        program = "reflective"
        cubemaps = { u_cube = "cubemaps/sky" }
        uniforms = { u_specular = 0.5, u_shininess = 10.0 }

        [[entities]]
        name = "a"
        prefab = "ball"
        material = { uniforms = { u_specular = 0.9 } }

        [[entities]]
        name = "b"
        prefab = "ball"
        reflective = false
        """
    )
    a, b = scene.entity("a"), scene.entity("b")
    assert a.components["material"]["uniforms"] == {"u_specular": 0.9}
    assert a.components["material"]["cubemaps"] == {"u_cube": "cubemaps/sky"}
    assert a.components["transform"]["scale"] == [2.0, 2.0, 2.0]
    assert "reflective" not in b.components and "mesh" in b.components


def test_defaults_fill_what_a_table_leaves_out(world: World):
    names = load(
        """
        [[entities]]
        name = "eye"
        camera = { position = [1, 2, 3] }
        """
    ).instantiate(world)
    camera = world.component(names["eye"], Camera)
    assert (camera.fov, camera.near, camera.far, camera.active) == (45.0, 1.0, 15000.0, True)
    assert camera.position.dtype == np.float32 and list(camera.position) == [1.0, 2.0, 3.0]
    assert world.component(names["eye"], Name).value == "eye"


def test_each_instantiation_builds_its_own_components():
    scene = level("gallery.toml")
    worlds = [World(), World()]
    try:
        ids = [scene.instantiate(w) for w in worlds]
        materials = [w.component(i["column-1"], Material) for w, i in zip(worlds, ids, strict=True)]
        materials[0].uniforms["u_specular"] = 0.0
        assert materials[1].uniforms["u_specular"] == 0.15
        assert scene.entity("column-1").components["material"]["uniforms"]["u_specular"] == 0.15
    finally:
        for w in worlds:
            w.delete()


def test_paths_are_relative_to_the_scene_file_or_the_asset_roots(tmp_path: Path):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "crate.png").write_bytes((ASSETS / "textures" / "rock.png").read_bytes())
    path = tmp_path / "level.toml"
    path.write_text(
        textwrap.dedent(
            """
            [[entities]]
            name = "crate"
            transform = {}
            mesh = { kind = "cube" }
            terrain = {}

            [entities.material]
            program = "terrain"
            textures = { u_diffuse = "mine/crate.png", u_bump = "textures/rock.png" }
            """
        )
    )
    scene = load_scene(path, asset_roots=[ASSETS], shader_roots=[SHADERS], passes=PASSES)
    finder = scene.finder()
    assert finder.find("mine/crate.png") == (tmp_path / "mine" / "crate.png").resolve()
    assert finder.find("textures/rock.png") == (ASSETS / "textures" / "rock.png").resolve()


def test_scene_pass_order_builds_the_pipeline():
    pipeline = build_pipeline(level("gallery.toml"))
    # The file lists skybox before the opaque passes; phases put the other views first
    # (probes before the mirrored view, by their tie) and the sky after the opaque passes.
    assert pipeline.names == [
        "sun_shadows",
        "reflection_probes",
        "planar_reflection",
        "terrain",
        "lit",
        "reflective",
        "skybox",
        "scene_depth",
        "water",
    ]


def test_a_pass_order_that_breaks_a_constraint_is_a_scene_error():
    class First(RenderPass):
        name = "first"

    class Second(RenderPass):
        name = "second"
        after = ("first",)

    scene = load("[scene]\npasses = ['second', 'first']\n", passes=["first", "second"])
    with pytest.raises(SceneError, match=r"scene\.passes: .*'first' must come first"):
        pass_order(scene, {"first": First, "second": Second})


def test_no_pass_order_means_every_registered_pass():
    scene = load("[scene]\nname = 'x'\n")
    assert scene.passes is None
    order = pass_order(scene)
    assert order.index("terrain") < order.index("skybox") < order.index("water")
