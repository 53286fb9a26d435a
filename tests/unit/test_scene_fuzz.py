"""Fuzzing the loader: any document either loads (and then round-trips) or raises SceneError.

Three sources of input: random TOML documents built from the scene vocabulary, the shipped
levels with random structural mutations, and the shipped text with random edits. Nothing
may escape but our own error type: no KeyError, TypeError, ValueError or OSError.
"""

from __future__ import annotations

import copy
import math
import re
import tomllib
from typing import Any

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from engine import fields
from engine.errors import SceneError
from engine.scene import (
    SceneSyntaxError,
    dumps_scene,
    load_scene,
    loads_scene,
    scene_from_world,
    world_snapshot,
)
from engine.scene.schema import COMPONENT_SPECS, REQUIRED, ComponentSpec
from engine.world import World
from tests.conftest import ASSETS, REPO, SHADERS

LEVELS = REPO / "game" / "levels"
PASSES = ["skybox", "terrain", "lit", "water", "reflective"]
TEXTS = {name: (LEVELS / name).read_text() for name in ("demo.toml", "gallery.toml")}
DOCS = {name: tomllib.loads(text) for name, text in TEXTS.items()}

FIELD_KEYS = sorted({f.key for spec in COMPONENT_SPECS for f in spec.fields})
VOCABULARY = sorted(
    {"scene", "resources", "prefabs", "entities", "name", "prefab", "passes", "version"}
    | {spec.key for spec in COMPONENT_SPECS}
    | set(FIELD_KEYS)
    | {"textures", "cubemaps", "heightmaps", "shaders", "u_cube", "u_diffuse", "segments"}
)
PATHS = [
    "cubemaps/sky",
    "cubemaps/sunset",
    "textures/rock.png",
    "heightmaps/terrain.raw",
    "../etc/passwd",
    "/etc/passwd",
    "C:\\x",
    "textures",
    "nope.png",
    "a\x00b",
    "x" * 300,
]
WORDS = ["quad", "cube", "sphere", "heightmap", "reflect", "portal", "terrain", "water"]

FUZZ = settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow], database=None
)

keys = st.one_of(st.sampled_from(VOCABULARY), st.text(min_size=1, max_size=8))
scalars = st.one_of(
    st.booleans(),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, 1.0, -1.0, 45.0, 1e30, -1e-30]),
    st.text(max_size=12),
    st.sampled_from(PATHS + PASSES + WORDS),
)
vectors = st.lists(st.floats(-1e4, 1e4), min_size=1, max_size=5)
values = st.recursive(
    st.one_of(scalars, vectors),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(keys, inner, max_size=4),
    max_leaves=12,
)


REAL_ASSETS = {
    "texture": ["textures/rock.png", "textures/water.png"],
    "cubemap": ["cubemaps/sky", "cubemaps/sunset"],
    "heightmap": ["heightmaps/terrain.raw"],
    "model": ["models/crate.glb", "models/rock.obj"],
    "sound": ["sounds/pickup.wav", "sounds/music.ogg"],
    "font": [""],  # no font ships with the assets: "" is the system font
}


def valid_value(kind: fields.FieldType) -> st.SearchStrategy[Any]:
    """Values a field accepts (mostly), so whole entities load and get round-tripped."""
    if isinstance(kind, fields.Number):
        low = kind.minimum if kind.minimum is not None else (kind.above or 0.0) + 0.5
        high = kind.maximum if kind.maximum is not None else low + 1e4
        if kind.integer:
            return st.integers(int(math.ceil(low)), int(high))
        return st.floats(low, high)
    if isinstance(kind, fields.Vector):
        low = kind.minimum if kind.minimum is not None else -1e4
        high = kind.maximum if kind.maximum is not None else 1e4
        item = st.floats(low, high).filter(lambda v: not kind.nonzero or v != 0.0)
        return st.lists(item, min_size=kind.size, max_size=kind.size)
    if isinstance(kind, fields.Boolean):
        return st.booleans()
    if isinstance(kind, fields.Text):
        return st.sampled_from(kind.choices or ("terrain", "water", "reflective", "vignette"))
    if isinstance(kind, fields.AssetMap):
        return st.dictionaries(
            st.sampled_from(["u_cube", "u_diffuse"]),
            st.sampled_from(REAL_ASSETS[kind.kind]),
            max_size=2,
        )
    if isinstance(kind, fields.Asset):
        return st.sampled_from(REAL_ASSETS[kind.kind])
    if isinstance(kind, fields.Uniforms | fields.Settings):
        return st.dictionaries(
            st.sampled_from(["u_specular", "u_tint", "u_count"]),
            st.one_of(
                st.floats(-10, 10),
                st.booleans(),
                st.integers(-5, 5),
                st.lists(st.floats(0, 1), min_size=3, max_size=3),
            ),
            max_size=3,
        )
    if isinstance(kind, fields.Matrix4):
        return st.just([[float(i == j) for j in range(4)] for i in range(4)])
    return st.just({})


def component_tables(spec: ComponentSpec | None = None) -> st.SearchStrategy[dict[str, Any]]:
    """Tables that mostly use real field names and good values, with bad ones mixed in."""
    if spec is None or not spec.fields:
        return st.dictionaries(st.sampled_from(FIELD_KEYS) | keys, values, max_size=4)
    good = st.fixed_dictionaries(
        {f.key: valid_value(f.type) for f in spec.fields if f.default is REQUIRED},
        optional={
            f.key: st.one_of(valid_value(f.type), valid_value(f.type), values)
            for f in spec.fields
            if f.default is not REQUIRED
        },
    )
    return st.one_of(good, good, good, st.dictionaries(keys, values, max_size=3))


def _entity(parts: tuple[Any, Any, list[tuple[str, Any]]]) -> dict[str, Any]:
    name, prefab, tables = parts
    table: dict[str, Any] = {"name": name, **dict(tables)}
    if prefab is not None:
        table["prefab"] = prefab
    return table


component_entries = st.sampled_from(COMPONENT_SPECS).flatmap(
    lambda spec: st.tuples(
        st.just(spec.key), st.one_of(component_tables(spec), st.just(False), values)
    )
)
entities = st.tuples(
    st.one_of(st.sampled_from(["a", "b", "c", "d"]), st.text(max_size=6), scalars),
    st.one_of(st.none(), st.none(), st.sampled_from(["p", "q", "missing"])),
    st.lists(component_entries, max_size=3),
).map(_entity)
good_scene = st.fixed_dictionaries(
    {},
    optional={
        "name": st.text(max_size=8),
        "version": st.just(1),
        "passes": st.lists(st.sampled_from(PASSES), unique=True, max_size=4),
    },
)
documents = st.fixed_dictionaries(
    {"entities": st.one_of(st.lists(entities, min_size=1, max_size=4), values)},
    optional={
        "scene": st.one_of(good_scene, good_scene, st.dictionaries(keys, values, max_size=3)),
        "resources": st.dictionaries(
            st.sampled_from(["textures", "cubemaps", "heightmaps", "shaders"]),
            st.lists(st.sampled_from(PATHS) | scalars, max_size=3),
        ),
        "prefabs": st.dictionaries(
            st.sampled_from(["p", "q", "bad name"]),
            st.fixed_dictionaries(
                {}, optional={spec.key: component_tables(spec) for spec in COMPONENT_SPECS}
            ),
            max_size=2,
        ),
    },
)


def load_or_reject(text: str) -> None:
    """The property: load and round-trip, or raise our error; anything else fails."""
    try:
        scene = loads_scene(
            text,
            source="fuzz.toml",
            path=LEVELS / "fuzz.toml",
            asset_roots=[ASSETS],
            shader_roots=[SHADERS],
            passes=PASSES,
        )
    except SceneError as exc:
        assert str(exc).startswith("fuzz.toml")
        return
    world = World()
    again = World()
    try:
        scene.instantiate(world)
        saved = dumps_scene(scene_from_world(world, like=scene))
        loads_scene(
            saved,
            path=LEVELS / "fuzz.toml",
            asset_roots=[ASSETS],
            shader_roots=[SHADERS],
            passes=PASSES,
        ).instantiate(again)
        assert world_snapshot(again) == world_snapshot(world)
    finally:
        again.delete()
        world.delete()


def dumps(document: Any) -> str | None:
    try:
        return tomli_w.dumps(document)
    except (TypeError, ValueError):  # not representable in TOML (e.g. a top-level array)
        return None


@FUZZ
@given(documents)
def test_random_scene_documents_load_or_raise_scene_error(document: dict[str, Any]):
    text = dumps(document)
    if text is not None:
        load_or_reject(text)


@FUZZ
@given(st.dictionaries(keys, values, max_size=5))
def test_random_toml_documents_load_or_raise_scene_error(document: dict[str, Any]):
    text = dumps(document)
    if text is not None:
        load_or_reject(text)


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    found = [prefix]
    if isinstance(node, dict):
        for key, value in node.items():
            found += _paths(value, (*prefix, key))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            found += _paths(value, (*prefix, i))
    return found


def _mutate(document: dict[str, Any], data: st.DataObject) -> dict[str, Any]:
    doc = copy.deepcopy(document)
    for _ in range(data.draw(st.integers(1, 4))):
        paths = [p for p in _paths(doc) if p]
        if not paths:  # every table deleted already: nothing left to mutate
            break
        path = data.draw(st.sampled_from(paths))
        parent = doc
        for part in path[:-1]:
            parent = parent[part]
        last = path[-1]
        action = data.draw(st.sampled_from(["replace", "delete", "rename", "duplicate", "nudge"]))
        if action == "replace":
            parent[last] = data.draw(values)
        elif action == "delete":
            del parent[last]
        elif action == "rename" and isinstance(parent, dict):
            parent[data.draw(keys)] = parent.pop(last)
        elif action == "duplicate" and isinstance(parent, list):
            parent.append(copy.deepcopy(parent[last]))
        elif action == "nudge" and isinstance(parent[last], float):
            parent[last] = data.draw(st.sampled_from([0.0, -parent[last], math.inf, 1e300]))
    return doc


@FUZZ
@given(st.sampled_from(sorted(DOCS)), st.data())
def test_mutated_levels_load_or_raise_scene_error(name: str, data: st.DataObject):
    text = dumps(_mutate(DOCS[name], data))
    if text is not None:
        load_or_reject(text)


@FUZZ
@given(
    st.sampled_from(sorted(TEXTS)),
    st.lists(
        st.tuples(
            st.floats(0.0, 1.0), st.integers(0, 3), st.sampled_from(list("[]{}=\"',.\n#x0 "))
        ),
        min_size=1,
        max_size=4,
    ),
)
def test_edited_level_text_loads_or_raises_scene_error(name: str, edits: list):
    text = TEXTS[name]
    for where, cut, insert in edits:
        at = int(where * len(text))
        text = text[:at] + insert + text[at + cut :]
    load_or_reject(text)


# ---- hostile variants: deep, huge and not UTF-8 -----------------------------------------

HOSTILE = settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow], database=None
)


def _nested(kinds: list[str], leaf: str = "1") -> str:
    """Arrays and inline tables nested in the order of ``kinds``, around ``leaf``."""
    opening = "".join("[" if k == "array" else "{ k = " for k in kinds)
    closing = "".join("]" if k == "array" else " }" for k in reversed(kinds))
    return opening + leaf + closing


@HOSTILE
@given(
    st.sampled_from(sorted(TEXTS)),
    st.floats(0.0, 1.0),
    st.lists(st.sampled_from(["array", "table"]), min_size=33, max_size=3000),
)
def test_deeply_nested_values_anywhere_are_a_scene_error(name: str, where: float, kinds):
    """A deep value pasted after any ``=`` of a level: a SceneError, never RecursionError."""
    text = TEXTS[name]
    # The "=" of a key on its own line (one in a comment or a string is no value).
    equals = [m.end() for m in re.finditer(r"^[^#\n\"'=]*=", text, re.M)]
    at = equals[int(where * (len(equals) - 1))]
    line_end = text.find("\n", at)
    mutated = text[:at] + " " + _nested(kinds) + text[line_end:]
    with pytest.raises(SceneError) as caught:
        loads_scene(mutated, source="fuzz.toml", passes=PASSES)
    assert "nested more than 32 deep" in str(caught.value)


@HOSTILE
@given(
    st.sampled_from(sorted(TEXTS)),
    st.integers(1, 3000),
    st.sampled_from(["entities", "unknown-keys", "bad-values"]),
)
def test_huge_levels_load_or_raise_a_bounded_scene_error(name: str, copies: int, how: str):
    """Many copies of the level's entities, or thousands of mistakes: still one error."""
    text = TEXTS[name]
    if how == "entities":
        blocks = text.split("[[entities]]")[1:]
        text += "".join(
            "[[entities]]" + block.replace('name = "', f'name = "copy{i}-', 1)
            for i in range(copies)
            for block in blocks[:1]
        )
    elif how == "unknown-keys":
        text += '\n[[entities]]\nname = "many"\n' + "\n".join(f"k{i} = {i}" for i in range(copies))
    else:
        text += "".join(
            f'\n[[entities]]\nname = "bad{i}"\ncamera = {{ fov = {500 + i} }}\n'
            for i in range(copies)
        )
    load_or_reject(text)
    if how != "entities":
        with pytest.raises(SceneError) as caught:
            loads_scene(text, source="fuzz.toml", passes=PASSES)
        lines = str(caught.value).splitlines()
        assert len(lines) <= 22
        if copies > 20:
            assert lines[-1].startswith("  ... and ") and lines[-1].endswith(" more")


@HOSTILE
@given(
    st.sampled_from(sorted(TEXTS)),
    st.lists(
        st.tuples(st.floats(0.0, 1.0), st.binary(min_size=1, max_size=4)), min_size=1, max_size=4
    ),
)
def test_bytes_that_are_not_utf8_are_a_syntax_error_naming_the_line(
    tmp_path_factory: pytest.TempPathFactory, name: str, edits: list
):
    data = TEXTS[name].encode()
    for where, junk in edits:
        at = int(where * len(data))
        data = data[:at] + junk + data[at:]
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        expected_line = data[: exc.start].count(b"\n") + 1
        text = None
    path = tmp_path_factory.mktemp("fuzz") / "level.toml"
    path.write_bytes(data)
    if text is not None:  # the junk happened to be UTF-8: the ordinary property holds
        load_or_reject(text)
        return
    with pytest.raises(SceneSyntaxError) as caught:
        load_scene(path, asset_roots=[ASSETS], shader_roots=[SHADERS], passes=PASSES)
    assert caught.value.line == expected_line
    assert str(caught.value).startswith(f"{path}:{expected_line}: expected UTF-8 text")
