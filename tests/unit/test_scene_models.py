"""Scene files with models and a hierarchy: load, check, and save back as written."""

from __future__ import annotations

from pathlib import Path

import pytest

from engine.clock import SceneClock
from engine.components import Model, Parent, Transform
from engine.errors import SceneError
from engine.hierarchy import HierarchySystem
from engine.model_system import ModelSystem
from engine.scene import load_scene, loads_scene, save_scene, scene_from_world
from engine.world import World
from tests.conftest import ASSETS, SHADERS
from tests.unit.test_hierarchy import CpuModels

LEVEL = """\
[scene]
name = "harbour"
version = 1

[[entities]]
name = "camera"
camera = { position = [0.0, 3.0, 10.0] }

[[entities]]
name = "boat"
# the boat rocks; its lantern hangs from it
transform = { position = [1.0, 0.0, 0.0] }
model = { source = "models/boat.gltf", uniforms = { u_specular = 0.1 } }
sway = { roll = 4.0 }

[[entities]]
name = "lantern"
transform = { position = [0.5, 0.4, 0.0] }
model = { source = "models/lantern.gltf" }
parent = "boat"
"""


def load(text: str, tmp_path: Path):
    path = tmp_path / "harbour.toml"
    path.write_text(text)
    return load_scene(path, asset_roots=[ASSETS], shader_roots=[SHADERS])


def test_models_parents_and_sway_load(tmp_path: Path):
    scene = load(LEVEL, tmp_path)
    boat = scene.entity("boat").components
    assert boat["model"] == {
        "source": "models/boat.gltf",
        "program": "",
        "textures": {},
        "uniforms": {"u_specular": 0.1},
        "cast_shadows": True,
        "receive_shadows": True,
        "shading": "lit",
        "environment": "",
    }
    assert boat["sway"]["roll"] == 4.0 and boat["sway"]["period"] == 5.0
    assert scene.entity("lantern").components["parent"] == {"name": "boat"}
    long_form = LEVEL.replace('parent = "boat"', 'parent = { name = "boat" }')
    assert load(long_form, tmp_path).entity("lantern").components["parent"] == {"name": "boat"}


@pytest.mark.parametrize(
    "edit, expected",
    [
        (
            ('parent = "boat"', 'parent = "boot"'),
            "entity 'lantern'.*parent.*'boot'.*did you mean 'boat'",
        ),
        (('parent = "boat"', 'parent = "lantern"'), "cannot be its own parent"),
        (("sway = { roll = 4.0 }", 'sway = {}\nparent = "lantern"'), "cycle"),
        (("models/boat.gltf", "models/nothing.glb"), "model.source.*'models/nothing.glb'"),
        (("models/boat.gltf", "models/boat.fbx"), "unknown model format '.fbx'"),
        (('model = { source = "models/lantern.gltf" }', ""), None),
    ],
)
def test_mistakes_are_scene_errors_naming_entity_and_field(tmp_path, edit, expected):
    text = LEVEL.replace(*edit)
    if expected is None:  # a lantern without a model is fine: a parent needs a transform only
        load(text, tmp_path)
        return
    with pytest.raises(SceneError, match=expected):
        load(text, tmp_path)


def test_a_broken_model_file_fails_the_scene_load_naming_file_and_reason(tmp_path: Path):
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "bad.glb").write_bytes(b"glTF\x02\x00\x00\x00\xff\x00\x00\x00")
    text = LEVEL.replace("models/boat.gltf", "models/bad.glb")
    with pytest.raises(SceneError, match=r"model.source.*bad.glb: truncated .glb: 12 bytes"):
        load(text, tmp_path)


def test_saving_writes_the_hierarchy_back_and_never_the_parts(tmp_path: Path, world: World):
    scene = load(LEVEL, tmp_path)
    ids = scene.instantiate(world)
    models = CpuModels(ASSETS)
    ModelSystem(world, lambda: models).process(SceneClock())
    HierarchySystem(world).process(SceneClock())
    assert len(world.entities()) > 3  # the parts are in the world
    path = tmp_path / "harbour.toml"
    save_scene(scene_from_world(world, like=scene), path)
    assert path.read_text() == LEVEL  # nothing changed: the file as written
    world.component(ids["lantern"], Parent).name = "camera"
    world.component(ids["lantern"], Transform).position = (0.0, 1.0, 0.0)
    save_scene(scene_from_world(world, like=scene), path)
    text = path.read_text()
    assert 'parent = "camera"' in text and "# the boat rocks" in text
    assert load(text, tmp_path).entity("lantern").components["parent"]["name"] == "camera"


def test_a_scene_made_in_code_writes_the_short_form(tmp_path: Path, world: World):
    from engine.components import Name

    world.create_entity(Name("a"), Transform(), Model("models/crate.glb"))
    world.create_entity(Name("b"), Transform((0, 2, 0)), Parent("a"))
    path = save_scene(scene_from_world(world, name="made"), tmp_path / "made.toml")
    text = path.read_text()
    assert 'parent = "a"' in text and "models = [" in text
    again = loads_scene(text, asset_roots=[ASSETS], path=path)
    assert again.entity("b").components["parent"] == {"name": "a"}
    assert again.resources.models == ["models/crate.glb"]
