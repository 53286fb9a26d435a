"""Budgets by work, not by bytes (issue 23 point 5), through the readers' public surface:
each limit refuses a file from its counts, before the work, with the limit and the
variable that raises it in the message; the same file loads once the limit is raised.
The command-line cases, with their time and memory, are in tests/gl/test_bad_files_cli.py.
"""

from __future__ import annotations

import dataclasses
import time
import tracemalloc
from pathlib import Path

import pytest

from engine.errors import InputError, ResourceError, TarnError
from engine.resources.finder import AssetFinder
from engine.resources.input_policy import InputLimits
from engine.resources.models import load_model
from engine.scene import SceneLoadError, SceneSyntaxError, loads_scene
from engine.scene.text import long_string, too_deep
from tools.hostile_files import many_faces_obj, many_nodes_gltf, node_chain_gltf

MiB = 1024 * 1024


def load(folder: Path, name: str, **limits: int):
    return load_model(AssetFinder([folder]), name, InputLimits(**limits))


def test_a_node_count_over_the_limit_names_it_and_its_variable(tmp_path: Path):
    many_nodes_gltf(tmp_path / "m.gltf", 120)
    with pytest.raises(
        InputError,
        match=r"its node count is 120, over the limit of 100 "
        r"\(TARN_LIMIT_MAX_MODEL_NODES raises it\)",
    ) as caught:
        load(tmp_path, "m.gltf", max_model_nodes=100)
    assert caught.value.path == tmp_path / "m.gltf"
    assert len(load(tmp_path, "m.gltf", max_model_nodes=120).nodes) == 120


def test_a_json_with_too_many_objects_stops_parsing_early(tmp_path: Path):
    """10^5 nodes with a budget of 1,000 objects: the parse stops after 1,000, not 10^5."""
    many_nodes_gltf(tmp_path / "m.gltf", 100_000)
    tracemalloc.start()
    try:
        with pytest.raises(
            ResourceError,
            match=r"more than 1,000 objects .*"
            r"TARN_LIMIT_MAX_MODEL_OBJECTS raises it",
        ):
            load(tmp_path, "m.gltf", max_model_objects=1000)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 3.5 * (tmp_path / "m.gltf").stat().st_size + 4 * MiB  # the text, not a tree


def test_a_deep_chain_is_refused_at_the_depth_limit_without_recursion(tmp_path: Path):
    node_chain_gltf(tmp_path / "c.gltf", 5000)
    start = time.perf_counter()
    with pytest.raises(
        ResourceError,
        match=r"depth at node 300 is 301 levels, over the limit "
        r"of 300 \(TARN_LIMIT_MAX_MODEL_DEPTH raises it\)",
    ):
        load(tmp_path, "c.gltf", max_model_depth=300)
    assert time.perf_counter() - start < 5.0
    assert len(load(tmp_path, "c.gltf", max_model_depth=5000).nodes) == 5000  # iterative


def test_gltf_vertex_and_index_totals_are_counted_across_primitives(tmp_path: Path):
    many_nodes_gltf(tmp_path / "m.gltf", 2)  # one mesh of 3 vertices, drawn twice
    with pytest.raises(
        ResourceError,
        match=r"its vertex count \(at mesh 0 primitive 0\) is 3, "
        r"over the limit of 2 \(TARN_LIMIT_MAX_MODEL_VERTICES raises it\)",
    ):
        load(tmp_path, "m.gltf", max_model_vertices=2)
    with pytest.raises(ResourceError, match=r"TARN_LIMIT_MAX_MODEL_INDICES"):
        load(tmp_path, "m.gltf", max_model_indices=2)


def test_obj_faces_are_counted_before_a_line_is_split(tmp_path: Path):
    many_faces_obj(tmp_path / "f.obj", 1000)
    with pytest.raises(
        ResourceError,
        match=r"its index count \(1,000 faces of at least 3 "
        r"corners\) is 3,000, over the limit of 2,999",
    ):
        load(tmp_path, "f.obj", max_model_indices=2999)
    with pytest.raises(ResourceError, match=r"its position \(v\) count is 3, over the limit of 2"):
        load(tmp_path, "f.obj", max_model_vertices=2)
    assert load(tmp_path, "f.obj", max_model_indices=3000).triangle_count() == 1000


def test_an_obj_polygon_that_fans_past_the_index_limit_is_refused(tmp_path: Path):
    """One face line of 2,000 corners passes the face count; its fan does not."""
    corners = " ".join(str(1 + i % 3) for i in range(2000))
    (tmp_path / "p.obj").write_text(f"v 0 0 0\nv 1 0 0\nv 0 1 0\nf {corners}\n")
    with pytest.raises(ResourceError, match=r"its index count is 5,994, over the limit of 3,000"):
        load(tmp_path, "p.obj", max_model_indices=3000)


def test_the_environment_raises_and_lowers_each_new_limit():
    environ = {
        "TARN_LIMIT_MAX_MODEL_NODES": "7",
        "TARN_LIMIT_MAX_MODEL_DEPTH": "8",
        "TARN_LIMIT_MAX_MODEL_OBJECTS": "9",
        "TARN_LIMIT_MAX_MODEL_VERTICES": "10",
        "TARN_LIMIT_MAX_MODEL_INDICES": "11",
        "TARN_LIMIT_MAX_NAME_CHARS": "12",
        "TARN_LIMIT_MAX_DESCRIPTION_CHARS": "13",
        "TARN_LIMIT_MAX_RENDER_PIXELS": "14",
        "TARN_LIMIT_HEIGHTMAP_GPU_BYTES": "15",
    }
    limits = InputLimits.from_env(environ)
    got = [
        limits.max_model_nodes,
        limits.max_model_depth,
        limits.max_model_objects,
        limits.max_model_vertices,
        limits.max_model_indices,
        limits.max_name_chars,
        limits.max_description_chars,
        limits.max_render_pixels,
        limits.heightmap_gpu_bytes,
    ]
    assert got == list(range(7, 16))
    with pytest.raises(TarnError, match="TARN_LIMIT_MAX_MODEL_NODES='many'"):
        InputLimits.from_env({"TARN_LIMIT_MAX_MODEL_NODES": "many"})


SCENE = """\
[scene]
name = "strings"
description = "{description}"
version = 1

[[entities]]
name = "{name}"
transform = {{}}
"""


def test_a_long_description_is_refused_from_the_text_with_its_limit(monkeypatch):
    """Before TOML parses it (15 MB: 1.9 GB and 'expected text'); the message is right."""
    text = SCENE.format(description="x" * 5000, name="a")
    with pytest.raises(SceneSyntaxError) as caught:
        loads_scene(text)
    assert str(caught.value).startswith("<string>:3: ")
    assert (
        "description: a string is 5,000 characters, over the limit of 4,096 "
        "(TARN_LIMIT_MAX_DESCRIPTION_CHARS raises it)"
    ) in str(caught.value)
    monkeypatch.setenv("TARN_LIMIT_MAX_DESCRIPTION_CHARS", "5000")
    assert len(loads_scene(text).description) == 5000


def test_a_long_entity_name_says_how_long_and_the_limit(monkeypatch):
    with pytest.raises(SceneLoadError) as caught:
        loads_scene(SCENE.format(description="", name="n" * 300))
    assert (
        "name: expected text of at most 256 characters, found 300 characters "
        "(TARN_LIMIT_MAX_NAME_CHARS raises the limit)"
    ) in str(caught.value)
    monkeypatch.setenv("TARN_LIMIT_MAX_NAME_CHARS", "300")
    assert loads_scene(SCENE.format(description="", name="n" * 300)).entities[0].name == "n" * 300


def test_the_text_scan_measures_strings_in_linear_memory():
    """The string patterns are unrolled: a 4 MB string no longer costs ~130 bytes a char."""
    text = 'a = 1\n# "not a string"\nkey = "' + "y" * 4_000_000 + '"\n'
    tracemalloc.start()
    try:
        assert long_string(text, 4096) == (3, 4_000_000, "key")
        assert too_deep(text) is None
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 64 * 1024 * 1024
    assert long_string("a = \"short\"\nb = '''also\nshort'''\n", 10) is None


def test_every_limit_is_in_the_readme_limits_section():
    """Each InputLimits field's variable is documented where people look for it."""
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    section = readme.split("\n## Limits\n", 1)[1].split("\n## ", 1)[0]
    missing = [
        f"TARN_LIMIT_{item.name.upper()}"
        for item in dataclasses.fields(InputLimits)
        if f"TARN_LIMIT_{item.name.upper()}" not in section
    ]
    assert missing == []
