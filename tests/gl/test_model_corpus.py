"""The Khronos sample models drawn as their screenshots show, a test per feature each
tests: no red marks where the model shows them for a wrong result, emissive parts bright,
the quantized and compressed Ducks the same as the plain one."""

from __future__ import annotations

import json
from collections.abc import Iterator

import moderngl
import numpy as np
import pytest

from engine.components import Model, Transform
from engine.resources.models.geometry import linear_to_srgb
from tests.gl.corpus import CorpusStage
from tests.gl.test_models_render import Stage
from tools.model_files import GltfBuilder, box

DARK = {"uniforms": {"u_ambient": [0.0, 0.0, 0.0]}}


@pytest.fixture
def draw(ctx: moderngl.Context) -> Iterator:
    stages: list[CorpusStage] = []

    def render(model: str, t: float = 0.0, **options) -> np.ndarray:
        stage = CorpusStage(ctx, f"khronos/{model}", **options)
        stages.append(stage)
        return stage.draw(t).astype(int)

    yield render
    for stage in stages:
        stage.close()


def red(pixels: np.ndarray) -> np.ndarray:
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    return (r > 150) & (g < 90) & (b < 90)


def test_a_negative_scale_flips_the_winding_and_keeps_culling(draw):
    pixels = draw("NegativeScaleTest/glTF-Binary/NegativeScaleTest.glb")
    assert (pixels.sum(axis=2) > 0).mean() > 0.3
    assert red(pixels).sum() == 0, "a red X: a back face drawn"


def test_samplers_clamp_and_mirror_as_the_file_says(draw):
    pixels = draw("TextureSettingsTest/glTF-Binary/TextureSettingsTest.glb")
    assert (pixels.sum(axis=2) > 0).mean() > 0.3
    assert red(pixels).sum() == 0, "a red X: a wrap mode not applied"


def test_emissive_parts_glow_blue_to_white_in_the_dark(draw):
    pixels = draw("EmissiveStrengthTest/glTF-Binary/EmissiveStrengthTest.glb", light=False, **DARK)
    glowing = (pixels[..., 2] > 200) & (pixels[..., 0] > 60)
    assert glowing.sum() > 300
    white = (pixels > 230).all(axis=2)
    assert white.sum() > 50, "strength 16 should clip to white"


def test_the_emissive_texture_reads_the_second_uv_set(draw):
    pixels = draw("MultiUVTest/glTF-Binary/MultiUVTest.glb", light=False, **DARK)
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    green = (g > 100) & (g > r + 40) & (g > b + 40)
    assert green.sum() > 200, "the glTF logo is on TEXCOORD_1"
    white_text = (pixels > 200).all(axis=2)
    assert white_text.sum() < 20, "'Multiple UVs not supported' is what TEXCOORD_0 shows"


def test_texture_transforms_offset_the_top_row(draw):
    pixels = draw("TextureTransformTest/glTF/TextureTransformTest.gltf")
    top = pixels[: pixels.shape[0] // 2]
    r, g, b = top[..., 0], top[..., 1], top[..., 2]
    yellow = (r > 150) & (g > 150) & (b < 80)
    assert yellow.sum() < 100, "yellow: the offset was not applied"


@pytest.mark.parametrize(
    "variant", ["glTF-Quantized/Duck.gltf", "glTF-Meshopt/Duck.glb", "glTF-Draco/Duck.gltf"]
)
def test_quantized_and_compressed_ducks_look_like_the_plain_one(draw, variant: str):
    plain = draw("Duck/glTF-Binary/Duck.glb", yaw=-40.0, pitch=-10.0)
    other = draw(f"Duck/{variant}", yaw=-40.0, pitch=-10.0)
    shown = (plain.sum(axis=2) > 0) | (other.sum(axis=2) > 0)
    assert shown.mean() > 0.2
    differ = np.abs(plain - other).max(axis=2) > 40
    assert differ.sum() < 0.01 * shown.sum(), f"{differ.sum()} pixels differ"
    dark = (plain.sum(axis=2) < 120) & shown
    assert dark.sum() > 10, "the duck's eyes"


def test_points_and_lines_are_drawn_not_dropped(ctx):
    stage = CorpusStage(ctx, "khronos/MeshPrimitiveModes/glTF/MeshPrimitiveModes.gltf")
    try:
        pixels = stage.draw().astype(int)
        model = stage.resources.model(stage.world.component(stage.model, Model).source)
    finally:
        stage.close()
    kinds = sorted({p.mesh.primitive for p in model.primitives})
    assert kinds == ["line_loop", "line_strip", "lines", "points", "triangles"]
    lit = pixels.sum(axis=2) > 150
    rows = np.array_split(lit, 3, axis=0)  # points on top, lines in the middle, fills below
    assert 4 <= rows[0].sum() < 200, "six points of a pixel or so"
    assert rows[1].sum() > 150, "the line shapes"
    assert rows[2].sum() > 5 * rows[1].sum(), "filled hexagons"


def test_gpu_instancing_draws_the_whole_grid_as_one_batch(ctx):
    stage = CorpusStage(ctx, "khronos/SimpleInstancing/glTF-Binary/SimpleInstancing.glb")
    try:
        pixels = stage.draw().astype(int)
        counters = stage.renderer.pipeline.counters
        assert counters.batches == 1
        assert counters.instances_drawn + counters.instances_culled == 125
    finally:
        stage.close()
    assert (pixels.sum(axis=2) > 0).mean() > 0.2


def test_an_unlit_material_shows_its_base_colour_exactly(ctx, tmp_path):
    from engine.components import Light

    g = GltfBuilder()
    primitive = box()
    primitive.material = g.material(colour=(0.2, 0.6, 1.0, 1.0))
    g.scene([g.node("box", g.mesh([primitive]))])
    doc = g.embedded()
    doc["materials"][0]["extensions"] = {"KHR_materials_unlit": {}}
    doc["extensionsUsed"] = ["KHR_materials_unlit"]
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "u.gltf").write_text(json.dumps(doc))
    stage = Stage(ctx, tmp_path)
    try:
        stage.world.create_entity(Transform(rotation=(20, 30, 0)), Model("models/u.gltf"))
        stage.world.create_entity(Light(position=(0.0, 3.0, 3.0), radius=30.0))
        pixels = stage.draw()
    finally:
        stage.close()
    shown = pixels[(pixels != 0).any(axis=2)]
    expected = np.round(255 * linear_to_srgb(np.array([0.2, 0.6, 1.0])))
    assert shown.size and np.abs(shown - expected).max() <= 1  # no light, no shading


def test_cesium_man_walks_skinned_on_the_gpu(ctx):
    from engine.components import Animation

    frames = []
    for t in (0.0, 0.5):
        stage = CorpusStage(ctx, "khronos/CesiumMan/glTF-Binary/CesiumMan.glb")
        try:
            stage.world.add_component(stage.model, Animation())
            frames.append(stage.draw(t).astype(int))
        finally:
            stage.close()
    shown = [(f.sum(axis=2) > 0) for f in frames]
    assert all(s.mean() > 0.03 for s in shown)
    assert (shown[0] != shown[1]).sum() > 0.1 * shown[0].sum(), "the pose changed"
    r, g, b = (frames[0][..., i] for i in range(3))
    assert ((b > r + 40) & shown[0]).sum() > 20, "its blue stripes: textured"


def test_simple_morph_changes_shape_as_its_weights_animate(ctx):
    from engine.components import Animation

    shapes = []
    for t in (0.0, 1.0):
        stage = CorpusStage(ctx, "khronos/SimpleMorph/glTF/SimpleMorph.gltf", pitch=0.0)
        try:
            stage.world.add_component(stage.model, Animation())
            shapes.append(stage.draw(t).sum(axis=2) > 0)
        finally:
            stage.close()
    assert shapes[0].sum() > 100 and shapes[1].sum() > 100
    assert (shapes[0] != shapes[1]).sum() > 0.3 * shapes[0].sum()
    width = shapes[1].shape[1]
    assert shapes[1][:, width // 2 :].sum() > shapes[1][:, : width // 2].sum()  # leans right
