"""glTF and OBJ features read as their files mean them (no GL): samplers, texture
transforms, emission, compression, cameras, MTL whitespace. Corpus files are read where
they lie in ``../shared/corpus``."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from engine.errors import ResourceError, TarnError
from engine.render.samplers import parse_sampler
from engine.resources.finder import AssetFinder
from engine.resources.models import load_model
from engine.resources.models.gltf_textures import texture_transform, uv_matrix4
from tests.gl.corpus import CORPUS
from tools.model_files import GltfBuilder, box

KHRONOS = "khronos"


def corpus(name: str):
    return load_model(AssetFinder([CORPUS]), name)


@pytest.fixture
def root(tmp_path: Path) -> Path:
    (tmp_path / "models").mkdir()
    return tmp_path


def box_doc() -> dict:
    g = GltfBuilder()
    primitive = box()
    primitive.material = g.material()
    g.scene([g.node("box", g.mesh([primitive]))])
    return g.embedded()


def write(root: Path, doc: dict, name: str = "x.gltf") -> str:
    (root / "models" / name).write_text(json.dumps(doc))
    return f"models/{name}"


def test_texture_settings_samplers_are_read_per_texture():
    model = corpus(f"{KHRONOS}/TextureSettingsTest/glTF-Binary/TextureSettingsTest.glb")
    specs = {m.name: m.samplers.get("u_diffuse") for m in model.materials}
    assert specs["TextureClampMaterialT"] == "repeat clamp nearest_mipmap_linear linear"
    assert specs["TextureClampMaterialS"] == "clamp repeat nearest_mipmap_linear linear"
    assert specs["TextureMirrorMaterialT"] == "repeat mirror nearest_mipmap_linear linear"
    assert specs["TextureMirrorMaterialS"] == "mirror repeat nearest_mipmap_linear linear"
    for spec in specs.values():
        if spec:
            parse_sampler(spec)  # every one is a spec the renderer takes


def test_a_bad_sampler_spec_is_refused_with_the_words_it_takes():
    with pytest.raises(TarnError, match="wrap 'wobble'"):
        parse_sampler("wobble clamp")
    assert parse_sampler("clamp") == ("clamp", "repeat", "linear_mipmap_linear", "linear")


@pytest.mark.parametrize("seed", range(5))
def test_texture_transform_acts_on_the_engines_flipped_v_as_on_gltfs(seed: int):
    rng = np.random.default_rng(seed)
    offset, scale = rng.uniform(-1, 1, 2), rng.uniform(0.2, 3, 2)
    rotation = float(rng.uniform(-3, 3))
    info = {
        "extensions": {
            "KHR_texture_transform": {
                "offset": offset.tolist(),
                "scale": scale.tolist(),
                "rotation": rotation,
            }
        }
    }
    matrix, _ = texture_transform(info, ResourceError)
    uv = rng.uniform(-2, 2, (20, 2))
    # The transform on glTF's UVs, as three.js applies it (v down the image).
    c, s = np.cos(rotation), np.sin(rotation)
    su, sv = uv[:, 0] * scale[0], uv[:, 1] * scale[1]
    gltf = np.stack([c * su + s * sv + offset[0], -s * su + c * sv + offset[1]], axis=1)
    engine_uv = np.stack([uv[:, 0], 1.0 - uv[:, 1]], axis=1)
    m4 = uv_matrix4(matrix)
    moved = engine_uv @ m4[:2, :2].T + m4[:2, 3]
    assert np.allclose(moved[:, 0], gltf[:, 0], atol=1e-5)
    assert np.allclose(moved[:, 1], 1.0 - gltf[:, 1], atol=1e-5)


def test_quantized_uvs_are_dequantised_by_their_texture_transform():
    plain = corpus(f"{KHRONOS}/Duck/glTF-Binary/Duck.glb")
    packed = corpus(f"{KHRONOS}/Duck/glTF-Quantized/Duck.gltf")
    matrix = packed.materials[0].texture_matrix
    assert matrix is not None
    uv = packed.primitives[0].mesh.texcoords @ matrix[:2, :2].T + matrix[:2, 3]
    assert 0.0 <= uv.min() and uv.max() <= 1.0
    ranges = [np.ptp(p.primitives[0].mesh.texcoords, axis=0) for p in (plain,)]
    assert np.allclose(np.ptp(uv, axis=0), ranges[0], atol=0.01)
    assert not any("texture transform" in w for w in packed.warnings)


def test_emissive_factor_and_strength_become_the_emissive_colour():
    model = corpus(f"{KHRONOS}/EmissiveStrengthTest/glTF-Binary/EmissiveStrengthTest.glb")
    emitted = {m.name: m.uniforms.get("u_emissive") for m in model.materials}
    assert emitted["FlatBackdrop"] is None
    one, four = np.array(emitted["Emit1"]), np.array(emitted["Emit4"])
    assert one[2] > one[1] > one[0] > 0.2  # (0.1, 0.5, 0.9) in linear light, encoded
    assert np.all(four >= one) and four[1] == pytest.approx(1.0)  # x4 clips to white
    assert model.warnings == []


def test_an_emissive_texture_on_the_second_uv_set_reads_texcoord_1():
    model = corpus(f"{KHRONOS}/MultiUVTest/glTF-Binary/MultiUVTest.glb")
    (material,) = model.materials
    assert material.uniforms["u_emissive_map_uv"] == 1 and "u_emissive_map" in material.textures
    mesh = model.primitives[0].mesh
    assert mesh.texcoords1 is not None and mesh.texcoords1.shape == mesh.texcoords.shape
    assert not np.allclose(mesh.texcoords1, mesh.texcoords)


def test_meshopt_and_draco_ducks_decode_to_the_ducks_triangles():
    plain = corpus(f"{KHRONOS}/Duck/glTF-Binary/Duck.glb")
    for variant in ("glTF-Meshopt/Duck.glb", "glTF-Draco/Duck.gltf"):
        model = corpus(f"{KHRONOS}/Duck/{variant}")
        assert model.triangle_count() == plain.triangle_count(), variant
        assert model.materials[0].textures, variant
        assert not [w for w in model.warnings if "camera" not in w], (variant, model.warnings)


@pytest.mark.parametrize(
    ("module", "extension", "variant"),
    [
        ("meshoptimizer", "EXT_meshopt_compression", "glTF-Meshopt/Duck.glb"),
        ("DracoPy", "KHR_draco_mesh_compression", "glTF-Draco/Duck.gltf"),
    ],
)
def test_without_its_decoder_a_compressed_file_is_one_error_naming_both(
    monkeypatch: pytest.MonkeyPatch, module: str, extension: str, variant: str
):
    monkeypatch.setitem(sys.modules, module, None)  # import fails as if not installed
    with pytest.raises(ResourceError) as caught:
        corpus(f"{KHRONOS}/Duck/{variant}")
    message = str(caught.value)
    assert extension in message and f"pip install {module}" in message
    assert "byteLength" not in message


def test_a_scene_naming_an_undecodable_model_says_why_not_that_it_is_missing(
    monkeypatch: pytest.MonkeyPatch,
):
    from engine.scene.loader import loads_scene

    monkeypatch.setitem(sys.modules, "DracoPy", None)
    text = (
        "[[entities]]\nname = 'duck'\ntransform = {}\n"
        "model = { source = 'khronos/Duck/glTF-Draco/Duck.gltf' }\n"
    )
    with pytest.raises(TarnError) as caught:
        loads_scene(text, asset_roots=[CORPUS])
    message = str(caught.value)
    assert "KHR_draco_mesh_compression" in message
    assert "an existing model file" not in message


def test_cameras_in_a_file_become_inactive_camera_entities_at_their_nodes(world):
    import math

    from engine.components import Camera, Model, Transform
    from engine.hierarchy import HierarchySystem
    from engine.model_cameras import ModelCameraSystem
    from engine.model_system import ModelSystem
    from tests.unit.test_hierarchy import CpuModels

    source = f"{KHRONOS}/Duck/glTF-Binary/Duck.glb"
    models = CpuModels(CORPUS)
    spawner = ModelSystem(world, lambda: models)
    world.create_entity(Camera(position=(0, 0, 10)))  # the scene's own, active
    world.create_entity(Transform((1.0, 2.0, 3.0)), Model(source))
    for system in (spawner, HierarchySystem(world), ModelCameraSystem(world)):
        system.process()
    cameras = [c for _, c in world.query_component(Camera) if not c.active]
    assert len(cameras) == 1 and cameras[0].controller == "none"
    data = (CORPUS / source).read_bytes()
    doc = json.loads(data[20 : 20 + int.from_bytes(data[12:16], "little")])
    node = next(n for n in doc["nodes"] if "camera" in n)
    parent = next(n for n in doc["nodes"] if doc["nodes"].index(node) in n.get("children", []))
    matrix = np.array(parent["matrix"]).reshape(4, 4).T @ np.array(node["matrix"]).reshape(4, 4).T
    expected = matrix[:3, 3] + [1.0, 2.0, 3.0]
    assert np.allclose(cameras[0].position, expected, atol=1e-3)
    forward = -matrix[:3, 2] / np.linalg.norm(matrix[:3, 2])
    yaw, pitch = np.radians(cameras[0].yaw), np.radians(cameras[0].pitch)
    looks = [-np.sin(yaw) * np.cos(pitch), np.sin(pitch), -np.cos(yaw) * np.cos(pitch)]
    assert np.allclose(looks, forward, atol=1e-4)
    yfov = doc["cameras"][node["camera"]]["perspective"]["yfov"]
    assert cameras[0].fov == pytest.approx(math.degrees(yfov))


def test_the_meshlab_obj_keeps_its_tab_separated_material_and_texture():
    model = corpus("models/fuze.obj")
    (material,) = model.materials
    assert material.name == "a-super-duper-material"
    assert material.textures["u_diffuse"] == "models/fuze uv.jpg"
    assert material.colour[3] == 1.0 and not material.blend  # "Tr 1" is opaque
    assert model.warnings == []


def test_tabs_between_mtl_keywords_and_values_and_names_with_spaces(root: Path):
    from PIL import Image

    models = root / "models"
    Image.new("RGB", (2, 2), (9, 9, 9)).save(models / "wood grain.png")
    mtl = "newmtl\tmy wood\t\t\nKd\t0.5\t0.25  0.125\nmap_Kd\twood grain.png\n"
    (models / "m.mtl").write_text(mtl)
    obj = "mtllib\tm.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl\tmy wood\nf\t1 2 3\n"
    (models / "t.obj").write_text(obj)
    model = load_model(AssetFinder([root]), "models/t.obj")
    (material,) = model.materials
    assert material.name == "my wood"
    assert material.colour[:3] == (0.5, 0.25, 0.125)
    assert material.textures["u_diffuse"] == "models/wood grain.png"
    assert model.primitives[0].material == 0


@pytest.mark.parametrize("weight", [0.0, 0.5, 1.0, 0.25])
def test_morph_weights_move_vertices_that_fraction_of_the_way(root: Path, weight: float):
    rng = np.random.default_rng(int(weight * 100))
    g = GltfBuilder()
    primitive = box()
    g.scene([g.node("box", g.mesh([primitive]))])
    delta = rng.uniform(-1, 1, (24, 3))
    target = g.accessor(delta)
    doc = g.embedded()
    doc["meshes"][0]["primitives"][0]["targets"] = [{"POSITION": target}]
    doc["meshes"][0]["weights"] = [weight]
    (root / "models" / "m.gltf").write_text(json.dumps(doc))
    model = load_model(AssetFinder([root]), "models/m.gltf")
    moved = model.primitives[0].mesh.positions
    assert np.allclose(moved, primitive.positions + weight * delta, atol=1e-5)
    assert not [w for w in model.warnings if "morph" in w]


def test_the_corpus_morphs_show_their_default_weights():
    simple = corpus(f"{KHRONOS}/SimpleMorph/glTF/SimpleMorph.gltf")
    top = simple.primitives[0].mesh.positions[2]
    assert np.allclose(top, [0.5, 1.5, 0.0])  # base (0.5, 0.5) + 0.5 (-1, 1) + 0.5 (1, 1)
    both = corpus(f"{KHRONOS}/MorphPrimitivesTest/glTF-Binary/MorphPrimitivesTest.glb")
    assert all(p.mesh.positions[:, 1].max() > 0.05 for p in both.primitives)  # raised


def test_a_ktx2_texture_is_named_as_such_and_the_rest_draws(root: Path):
    doc = box_doc()
    doc["images"] = [{"uri": "wood.ktx2", "mimeType": "image/ktx2"}]
    doc["textures"] = [{"extensions": {"KHR_texture_basisu": {"source": 0}}}]
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0}
    doc["extensionsUsed"] = ["KHR_texture_basisu"]
    model = load_model(AssetFinder([root]), write(root, doc))
    assert model.triangle_count() == 12 and not model.materials[0].textures
    assert any("KTX2" in w and "KHR_texture_basisu" in w for w in model.warnings)
