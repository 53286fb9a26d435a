"""The scene schema is derived from the component dataclasses, built-in and plugin alike."""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass, field
from typing import Annotated, Literal

import numpy as np
import pytest

from engine.components import Camera, Light, Mesh
from engine.errors import PluginError
from engine.fields import Doc, Key, Range, Runtime, Vector
from engine.scene import SceneLoadError, loads_scene
from engine.scene.schema import (
    BUILTIN,
    COMPONENT_SPECS,
    MESH_PARAMS,
    REQUIRED,
    Table,
    component_spec,
)


def test_every_built_in_field_comes_from_its_dataclass():
    for spec in COMPONENT_SPECS:
        attributes = [f.name for f in dataclasses.fields(spec.cls) if not f.name.startswith("_")]
        assert [f.attr for f in spec.fields] == attributes, spec.key
        made = spec.make(spec.defaults() | {k: _some(spec, k) for k in spec.required()})
        for item in spec.fields:  # a default written to a scene and read back is the default
            if item.default is not REQUIRED:
                assert spec.dump(made)[item.key] == item.default, f"{spec.key}.{item.key}"


def _some(spec, key):
    given = {"kind": "quad", "program": "lit", "cubemap": "cubemaps/sky", "pass": "lit"}
    given["texture"] = "textures/crate.png"
    return {**given, "source": "models/boat.gltf", "name": "boat", "target": "player"}[key]


def test_mesh_kinds_are_the_mesh_builders():
    # A scene names the builders with parameters; the engine's own kinds come on top.
    assert BUILTIN["mesh"].by_key["kind"].type.choices == tuple(MESH_PARAMS)
    hint = typing.get_type_hints(Mesh)["kind"]
    assert set(typing.get_args(hint)) == {*MESH_PARAMS, "model", "circles"}


def test_ranges_docs_and_keys_come_from_annotations():
    camera = BUILTIN["camera"]
    assert camera.by_key["fov"].type.expected == "a number from 1 to 179"
    assert camera.by_key["fov"].doc == "vertical field of view, degrees"
    assert camera.by_key["near"].type.expected == "a number greater than 0"
    assert BUILTIN["pass_settings"].by_key["pass"].attr == "pass_name"
    assert BUILTIN["reflective"].by_key["mode"].type.expected == "one of 'reflect', 'portal'"
    assert BUILTIN["water"].requires == ("transform", "mesh", "material")
    assert BUILTIN["water"].samplers == ("u_cube",)


@dataclass
class Wick:
    length: Annotated[float, Range(above=0.0)] = 1.0
    colour: tuple[float, float, float] = (1.0, 0.8, 0.4)


@dataclass
class Lamp:
    """A lamp that flickers."""

    style: Literal["oil", "gas", "electric"] = "oil"
    flicker: Annotated[float, Range(0.0, 1.0), Doc("how much it flickers")] = 0.2
    count: int = 1
    on: bool = True
    label: str = ""
    offset: Annotated[np.ndarray, Vector(3)] = field(default_factory=lambda: np.zeros(3))
    steps: list[float] = field(default_factory=list)
    wick: Wick = field(default_factory=Wick)
    kind: Annotated[str, Key("class")] = "a"
    seen: Annotated[int, Runtime()] = 0


def lamp_scene(body: str) -> str:
    return f"""
[[entities]]
name = "lamp"
lamp = {body}
"""


def load_lamp(body: str):
    schema = BUILTIN.with_components({"lamp": component_spec("lamp", Lamp)})
    scene = loads_scene(lamp_scene(body), source="lamps.toml", passes=[], schema=schema)
    return scene.entity("lamp").build(scene.schema)[1]


def test_a_plugin_dataclass_loads_with_every_kind_of_field():
    lamp = load_lamp(
        '{ style = "gas", flicker = 0.5, count = 3, on = false, label = "porch", '
        'offset = [1, 2, 3], steps = [0.5, 1], wick = { length = 2.0 }, class = "b" }'
    )
    assert isinstance(lamp, Lamp) and lamp.style == "gas" and lamp.count == 3
    assert lamp.offset.dtype == np.float32 and lamp.offset.tolist() == [1.0, 2.0, 3.0]
    assert lamp.steps == [0.5, 1.0] and lamp.kind == "b" and lamp.seen == 0
    assert isinstance(lamp.wick, Wick) and lamp.wick.length == 2.0
    assert lamp.wick.colour == (1.0, 0.8, 0.4)  # the nested table's own default
    assert component_spec("lamp", Lamp).doc == "A lamp that flickers."


@pytest.mark.parametrize(
    ("body", "pieces"),
    [
        (
            '{ style = "gaz" }',
            [
                "lamps.toml:4:",
                "entity 'lamp'",
                "lamp.style",
                "one of 'oil', 'gas'",
                "found 'gaz'",
                "did you mean 'gas'",
            ],
        ),
        ("{ flicker = 2.0 }", ["lamp.flicker", "a number from 0 to 1", "found 2.0"]),
        ("{ count = 1.5 }", ["lamp.count", "a whole number", "found 1.5"]),
        ("{ wick = { length = -1 } }", ["lamp.wick.length", "greater than 0", "found -1"]),
        ("{ wick = { lenght = 1 } }", ["lamp.wick.lenght", "did you mean 'length'"]),
        ("{ steps = [1, 'x'] }", ["lamp.steps[1]", "a number"]),
        ("{ flickr = 0.1 }", ["lamp.flickr", "a field of lamp", "did you mean 'flicker'"]),
        ("{ seen = 3 }", ["lamp.seen", "a field of lamp"]),  # run-time state is not scene data
    ],
)
def test_a_plugin_field_error_reads_like_a_built_in_one(body: str, pieces: list[str]):
    with pytest.raises(SceneLoadError) as caught:
        load_lamp(body)
    for piece in pieces:
        assert piece in str(caught.value)


def test_a_plugin_check_in_post_init_names_the_entity():
    @dataclass
    class Span:
        low: float = 0.0
        high: float = 1.0

        def __post_init__(self) -> None:
            if self.high <= self.low:
                raise ValueError(f"high ({self.high}) must be above low ({self.low})")

    schema = BUILTIN.with_components({"span": component_spec("span", Span, built_check=True)})
    text = '[[entities]]\nname = "s"\nspan = { low = 2.0 }\n'
    with pytest.raises(SceneLoadError, match=r"entity 's': span: .*high \(1.0\) must be above"):
        loads_scene(text, source="s.toml", passes=[], schema=schema)


def test_a_field_with_no_scene_form_is_the_plugins_error_naming_it():
    @dataclass
    class Bad:
        when: complex = 0j

    with pytest.raises(PluginError, match=r"Bad\.when: a scene file cannot hold a complex"):
        component_spec("bad", Bad)

    @dataclass
    class Outside:
        level: Annotated[float, Range(0.0, 1.0)] = 5.0

    with pytest.raises(PluginError, match=r"Outside\.level: the default 5.0 .*from 0 to 1"):
        component_spec("outside", Outside)

    with pytest.raises(PluginError, match="is not a dataclass"):
        component_spec("plain", int)


def test_a_nested_table_is_a_field_type():
    spec = component_spec("lamp", Lamp)
    assert isinstance(spec.by_key["wick"].type, Table)
    assert spec.defaults()["wick"] == {"length": 1.0, "colour": [1.0, 0.8, 0.4]}


def test_a_camera_or_light_moved_with_a_tuple_keeps_an_array() -> None:
    """``camera.position = (x, y, z)`` is what a game writes; the view matrix and the
    lights' block read an array of three float32, whatever was assigned."""
    camera = Camera(position=(1.0, 2.0, 3.0))
    camera.position = (4.0, 5.0, 6.0)
    light = Light(position=[0.0, 1.0, 2.0])
    light.position = (7, 8, 9)
    for vector, expected in ((camera.position, (4, 5, 6)), (light.position, (7, 8, 9))):
        assert isinstance(vector, np.ndarray) and vector.dtype == np.float32
        assert vector.tolist() == list(expected)
    with pytest.raises(ValueError):
        camera.position = (1.0, 2.0)
