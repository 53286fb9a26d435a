"""glTF and OBJ readers: known geometry in every container, conversions, broken and hostile
files each one clear ResourceError, never a huge allocation."""

from __future__ import annotations

import base64
import copy
import json
import os
import sys
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from engine.errors import ResourceError
from engine.resources.finder import AssetFinder
from engine.resources.models import load_model
from engine.resources.models.geometry import euler_xyz, quaternion_matrix
from engine.transform_store import trs_rows
from tools.model_files import (
    UBYTE,
    GltfBuilder,
    ObjGroup,
    Primitive,
    box,
    glb_bytes,
    write_mtl,
    write_obj,
)


def red_png() -> bytes:
    import io

    from PIL import Image

    stream = io.BytesIO()
    Image.new("RGB", (4, 4), (255, 0, 0)).save(stream, format="PNG")
    return stream.getvalue()


def box_builder(**material) -> GltfBuilder:
    g = GltfBuilder()
    primitive = box()
    if material:
        primitive.material = g.material(**material)
    g.scene([g.node("box", g.mesh([primitive]))])
    return g


@pytest.fixture
def root(tmp_path: Path) -> Path:
    folder = tmp_path / "assets"
    (folder / "models").mkdir(parents=True)
    return folder


def load(root: Path, name: str):
    return load_model(AssetFinder([root]), name)


def write_doc(root: Path, name: str, doc: dict) -> str:
    (root / "models" / name).write_text(json.dumps(doc))
    return f"models/{name}"


# ---- the same geometry in every container -------------------------------------------


def test_embedded_glb_and_separate_gltf_give_the_same_box(root: Path):
    g = box_builder(colour=(1, 1, 1, 1))
    g.write_embedded(root / "models" / "a.gltf")
    g.write_glb(root / "models" / "b.glb")
    g.write_separate(root / "models" / "c d.gltf", "c d.bin")  # a URI with a space: %20
    loaded = [load(root, f"models/{n}") for n in ("a.gltf", "b.glb", "c d.gltf")]
    for model in loaded:
        assert model.triangle_count() == 12 and len(model.nodes) == 1
        mesh = model.primitives[0].mesh
        assert np.allclose(np.abs(mesh.positions), 1.0)
        assert np.allclose(mesh.positions, loaded[0].primitives[0].mesh.positions)
    assert loaded[2].files[1].name == "c d.bin"  # the buffer is watched with the file


def test_winding_stays_counter_clockwise_outside_and_v_is_flipped(root: Path):
    model = load(root, write_doc(root, "box.gltf", box_builder().embedded()))
    mesh = model.primitives[0].mesh
    tris = mesh.indices.reshape(-1, 3)
    p = mesh.positions[tris]
    normal = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    assert (np.sum(normal * p.mean(axis=1), axis=1) > 0).all()  # every face points outwards
    assert np.allclose(mesh.texcoords[:, 1], 1.0 - box().texcoords[:, 1])


def test_tangents_are_computed_orthogonal_with_the_bitangent_up_the_image(root: Path):
    model = load(root, write_doc(root, "box.gltf", box_builder().embedded()))
    mesh = model.primitives[0].mesh
    t, n, w = mesh.tangents[:, :3], mesh.normals, mesh.tangents[:, 3]
    assert np.abs(np.sum(t * n, axis=1)).max() < 1e-5
    bitangent = np.cross(n, t) * w[:, None]
    tris = mesh.indices.reshape(-1, 3)
    # dP/dv from each triangle's own corners must agree with the bitangent's direction.
    p, uv = mesh.positions[tris], mesh.texcoords[tris]
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    d1, d2 = uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    dv = (e2 * d1[:, :1] - e1 * d2[:, :1]) / det[:, None]
    assert (np.sum(dv * bitangent[tris[:, 0]], axis=1) > 0).all()


@pytest.mark.parametrize("mode", [5, 6])
def test_strips_and_fans_become_triangle_lists(root: Path, mode: int):
    g = GltfBuilder()
    square = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], np.float32)
    if mode == 6:
        square = square[[0, 1, 3, 2]]
    g.scene([g.node(mesh=g.mesh([Primitive(square, mode=mode)]))])
    mesh = load(root, write_doc(root, "s.gltf", g.embedded())).primitives[0].mesh
    assert mesh.indices.size == 6
    p = mesh.positions[mesh.indices.reshape(-1, 3)]
    z = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2]
    assert (z > 0).all()  # both triangles counter-clockwise seen from +Z


@pytest.mark.parametrize("count", [200, 60000, 70000])
def test_indices_of_every_width(root: Path, count: int):
    g = GltfBuilder()
    positions = np.random.default_rng(1).random((count, 3)).astype(np.float32)
    indices = np.arange(count - count % 3)[::-1]
    g.scene([g.node(mesh=g.mesh([Primitive(positions, indices)]))])
    doc = g.embedded()
    mesh = load(root, write_doc(root, "i.gltf", doc)).primitives[0].mesh
    assert mesh.indices.size == indices.size


def test_vertex_colours_from_normalised_bytes_become_engine_colours(root: Path):
    prim = box()
    prim.colours = np.tile([0.0, 0.0, 1.0, 1.0], (24, 1))
    prim.colours[:4] = [0.2140, 0.2140, 0.2140, 0.5]  # linear 0.214 is sRGB 0.5
    g = GltfBuilder()
    g.scene([g.node(mesh=g.mesh([prim]))])
    doc = g.embedded()
    assert doc["accessors"][-2]["componentType"] == UBYTE or any(
        a.get("normalized") for a in doc["accessors"]
    )
    colours = load(root, write_doc(root, "c.gltf", doc)).primitives[0].mesh.colours
    assert np.allclose(colours[4:], [0, 0, 1, 1], atol=1e-6)
    assert np.allclose(colours[:4], [0.5, 0.5, 0.5, 0.5], atol=0.01)


def test_materials_textures_and_alpha_modes(root: Path):
    g = GltfBuilder()
    texture = g.image(red_png())
    a = g.material("a", (1, 1, 1, 0.5), texture=texture, alpha_mode="BLEND")
    b = g.material("b", normal_texture=texture, alpha_mode="MASK", double_sided=True)
    meshes = [g.mesh([Primitive(box().positions, box().indices, material=m)]) for m in (a, b)]
    g.scene([g.node(mesh=meshes[0]), g.node(mesh=meshes[1])])
    model = load(root, g.write_glb(root / "models" / "m.glb").name.join(["models/", ""]))
    first, second = model.materials
    assert first.blend and first.textures == {"u_diffuse": "models/m.glb#image/0"}
    assert first.colour[3] == 0.5 and not first.double_sided
    assert second.alpha_cutoff == 0.5 and second.double_sided and "u_bump" in second.textures
    assert model.images[0].data == red_png()


# ---- node transforms ----------------------------------------------------------------


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda q: np.linalg.norm(q) > 0.1))
def test_quaternions_become_euler_angles_that_rotate_the_same(q):
    rotation = quaternion_matrix(np.array(q))
    angles = euler_xyz(rotation)
    rebuilt = trs_rows(np.zeros((1, 3)), np.array([angles]), np.ones((1, 3)))[0, :, :3]
    assert np.allclose(rebuilt, rotation, atol=1e-5)


def test_matrix_nodes_are_decomposed_mirrors_included(root: Path):
    g = GltfBuilder()
    matrix = np.diag([2.0, -3.0, 4.0, 1.0])
    matrix[:3, 3] = (1, 2, 3)
    g.scene([g.node(mesh=g.mesh([box()]), matrix=matrix.T)])  # glTF is column-major
    node = load(root, write_doc(root, "m.gltf", g.embedded())).nodes[0]
    rebuilt = trs_rows(np.array([node.position]), np.array([node.rotation]), np.array([node.scale]))
    assert np.allclose(rebuilt[0], matrix[:3], atol=1e-5)


# ---- what is not drawn --------------------------------------------------------------


def test_an_unknown_extension_loads_the_rest_and_is_named_once(root: Path):
    doc = box_builder(colour=(1, 1, 1, 1)).embedded()
    doc["extensionsUsed"] = ["KHR_materials_clearcoat", "EXT_future_thing"]
    doc["extensionsRequired"] = ["EXT_future_thing"]
    doc["materials"][0]["extensions"] = {"KHR_materials_clearcoat": {"clearcoatFactor": 1}}
    doc["animations"] = [{"channels": [], "samplers": []}]
    model = load(root, write_doc(root, "x.gltf", doc))
    assert model.triangle_count() == 12
    assert sorted(model.warnings) == [  # the animation is read (and played), not warned of
        "extension EXT_future_thing",
        "extension KHR_materials_clearcoat",
    ]


def test_a_draco_file_without_its_decoder_is_one_error_naming_extension_and_package(
    root: Path, monkeypatch: pytest.MonkeyPatch
):
    doc = box_builder().embedded()
    doc["extensionsRequired"] = ["KHR_draco_mesh_compression"]
    extension = {"bufferView": 0, "attributes": {"POSITION": 0}}
    doc["meshes"][0]["primitives"][0]["extensions"] = {"KHR_draco_mesh_compression": extension}
    monkeypatch.setitem(sys.modules, "DracoPy", None)  # import fails as if not installed
    with pytest.raises(ResourceError) as caught:
        load(root, write_doc(root, "d.gltf", doc))
    message = str(caught.value)
    assert "KHR_draco_mesh_compression" in message and "pip install DracoPy" in message


# ---- broken files ---------------------------------------------------------------------


def broken_documents() -> dict[str, tuple[dict, str]]:
    doc = box_builder().embedded()

    def changed(edit) -> dict:
        copied = copy.deepcopy(doc)
        edit(copied)
        return copied

    return {
        "missing buffer": (
            changed(lambda d: d["buffers"][0].update(uri="nowhere.bin")),
            "buffer 0 .*'nowhere.bin'.* not found",
        ),
        "accessor past the end": (
            changed(lambda d: d["accessors"][0].update(count=10_000)),
            "accessor 0 .* runs past the end of its .*bufferView",
        ),
        "view past the buffer": (
            changed(lambda d: d["bufferViews"][0].update(byteLength=10**9)),
            "bufferView 0 .* runs past the end of its .*buffer",
        ),
        "index out of range": (
            changed(lambda d: d["buffers"][0].update(uri=_with_index(d, 4000))),
            r"index \d+ is past its 24 vertices",
        ),
        "huge count in a tiny file": (
            changed(
                lambda d: (
                    d["accessors"][0].pop("bufferView"),
                    d["accessors"][0].update(count=2**40),
                )
            ),
            r"its vertex count .* is 1,099,511,627,776, over the limit of 4,194,304 "
            r"\(TARN_LIMIT_MAX_MODEL_VERTICES raises it\)",
        ),
        "bad component type": (
            changed(lambda d: d["accessors"][0].update(componentType=1)),
            "componentType 1",
        ),
        "node cycle": (
            changed(
                lambda d: (
                    d["nodes"].append({"children": [1]}) or d["nodes"].append({"children": [1]})
                )
            ),
            "two parents|cycle",
        ),
        "glTF 1": (changed(lambda d: d["asset"].update(version="1.0")), "glTF 1.0 is not"),
    }


def _with_index(doc: dict, value: int) -> str:
    """The embedded buffer with its first index replaced (ubyte or ushort indices)."""
    blob = bytearray(base64.b64decode(doc["buffers"][0]["uri"].split(",", 1)[1]))
    index_accessor = doc["meshes"][0]["primitives"][0]["indices"]
    accessor = doc["accessors"][index_accessor]
    view = doc["bufferViews"][accessor["bufferView"]]
    start = view["byteOffset"]
    if accessor["componentType"] == UBYTE:
        accessor["componentType"] = 5123  # widen so 4000 fits; the view holds enough bytes
        accessor["count"] //= 2
    blob[start : start + 2] = value.to_bytes(2, "little")
    return "data:application/octet-stream;base64," + base64.b64encode(bytes(blob)).decode()


@pytest.mark.parametrize("kind", list(broken_documents()))
def test_each_broken_document_is_one_clear_error(root: Path, kind: str):
    doc, pattern = broken_documents()[kind]
    name = write_doc(root, "broken.gltf", doc)
    tracemalloc.start()
    try:
        with pytest.raises(ResourceError, match=pattern) as raised:
            load(root, name)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert "broken.gltf" in str(raised.value)
    assert peak < 32 * 1024 * 1024, f"{kind}: {peak / 1e6:.0f} MB allocated"


def test_bad_json_and_truncated_glb(root: Path):
    (root / "models" / "bad.gltf").write_text('{"asset": {"version": "2.0"}, "nodes": [}')
    with pytest.raises(ResourceError, match="bad.gltf: not valid JSON: .* line 1"):
        load(root, "models/bad.gltf")
    data = box_builder().glb()
    for cut in (10, 30, len(data) - 8):
        (root / "models" / "cut.glb").write_bytes(data[:cut])
        with pytest.raises(ResourceError, match="cut.glb: truncated .glb"):
            load(root, "models/cut.glb")
    (root / "models" / "lie.glb").write_bytes(glb_bytes(box_builder().document(None), b"\x00" * 16))
    with pytest.raises(ResourceError, match="buffer 0 holds 16 bytes but says byteLength"):
        load(root, "models/lie.glb")


# ---- hostile paths -------------------------------------------------------------------


@pytest.mark.parametrize(
    "uri, pattern",
    [
        ("../../etc/passwd", "climbs out of the asset roots"),
        ("/etc/passwd", "an absolute path"),
        ("file:///etc/passwd", "a file: URI"),
        ("https://example.com/x.bin", "a https: URI"),
        ("C:/Windows/win.ini", "a C: URI|an absolute path"),
    ],
)
def test_hostile_buffer_and_image_uris_are_refused(root: Path, uri: str, pattern: str):
    doc = box_builder().embedded()
    doc["buffers"][0]["uri"] = uri
    with pytest.raises(ResourceError, match=pattern):
        load(root, write_doc(root, "h.gltf", doc))
    doc = box_builder().embedded()
    doc["images"] = [{"uri": uri}]
    with pytest.raises(ResourceError, match=pattern):
        load(root, write_doc(root, "h.gltf", doc))


def test_data_uris_of_non_images_and_symlinks_out_are_refused(root: Path, tmp_path: Path):
    doc = box_builder().embedded()
    doc["images"] = [{"uri": "data:text/plain;base64," + base64.b64encode(b"hello").decode()}]
    with pytest.raises(ResourceError, match="text/plain is not an image"):
        load(root, write_doc(root, "t.gltf", doc))
    doc["images"] = [{"uri": "data:image/png;base64," + base64.b64encode(b"hello").decode()}]
    with pytest.raises(ResourceError, match="not a PNG image"):
        load(root, write_doc(root, "t.gltf", doc))
    secret = tmp_path / "secret.bin"
    secret.write_bytes(b"\x00" * 1024)
    os.symlink(secret, root / "models" / "link.bin")
    doc = box_builder().embedded()
    doc["buffers"][0]["uri"] = "link.bin"
    with pytest.raises(ResourceError, match="resolves outside"):
        load(root, write_doc(root, "s.gltf", doc))
    os.mkfifo(root / "models" / "fifo.bin")
    doc["buffers"][0]["uri"] = "fifo.bin"
    with pytest.raises(ResourceError, match="not a regular file"):
        load(root, write_doc(root, "f.gltf", doc))


# ---- OBJ ------------------------------------------------------------------------------


def test_obj_objects_materials_polygons_and_names_with_spaces(root: Path):
    models = root / "models"
    (root / "tex").mkdir()
    (root / "tex" / "planks 1.png").write_bytes(red_png())
    (models / "bump.png").write_bytes(red_png())
    write_mtl(
        models / "my materials.mtl",
        {
            "wood": {"Kd": "0.8 0.6 0.4", "map_Kd": "-s 1 1 1 ../tex/planks 1.png"},
            "glass": {"Kd": "0.2 0.3 0.9", "d": "0.5", "norm": "bump.png"},
            "moved": {"map_Kd": "C:\\Users\\artist\\Desktop\\bump.png"},  # found beside the MTL
        },
    )
    positions = np.array(
        [
            [0, 0, 0],
            [1, 0, 0],
            [1.3, 1, 0],
            [0.5, 1.6, 0],
            [-0.3, 1, 0],
            [0, 0, 1],
            [1, 0, 1],
            [1, 1, 1],
        ],
        float,
    )
    colours = np.tile([0.1, 0.9, 0.2], (8, 1))
    pentagon = [(i, None, None) for i in range(1, 6)]
    triangle = [(-3, None, None), (-2, None, None), (-1, None, None)]  # relative indices
    write_obj(
        models / "two things.obj",
        positions,
        [
            ObjGroup("panel", "wood", [pentagon]),
            ObjGroup("pane", "glass", [triangle]),
            ObjGroup("panel-back", "moved", [pentagon[::-1]]),
        ],
        mtllib="my materials.mtl",
        colours=colours,
    )
    model = load(root, "models/two things.obj")
    assert [n.name for n in model.nodes] == ["panel", "pane", "panel-back"]
    assert [p.mesh.indices.size // 3 for p in model.primitives] == [3, 1, 3]
    wood, glass, moved = model.materials
    assert wood.textures == {"u_diffuse": "tex/planks 1.png"}
    assert glass.textures == {"u_bump": "models/bump.png"} and glass.blend
    assert glass.colour == (0.2, 0.3, 0.9, 0.5)
    assert moved.textures == {"u_diffuse": "models/bump.png"}
    pane = model.primitives[1].mesh
    assert np.allclose(pane.positions[pane.indices], positions[5:])
    assert np.allclose(model.primitives[0].mesh.colours[:, :3], [0.1, 0.9, 0.2])
    normal = model.primitives[0].mesh.normals
    assert np.allclose(normal, [0, 0, 1], atol=1e-6)  # flat: no vn, no smoothing group
    assert model.files[1].name == "my materials.mtl"


def test_obj_mistakes_name_the_line(root: Path):
    (root / "models" / "bad.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n")
    with pytest.raises(ResourceError, match=r"bad.obj:5: a face uses vertex 9, but 3"):
        load(root, "models/bad.obj")
    (root / "models" / "nan.obj").write_text("v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(ResourceError, match="not finite"):
        load(root, "models/nan.obj")
    (root / "models" / "hostile.obj").write_text("mtllib ../../../etc/passwd\nv 0 0 0\nf 1 1 1\n")
    with pytest.raises(ResourceError, match="climbs out of the asset roots"):
        load(root, "models/hostile.obj")
