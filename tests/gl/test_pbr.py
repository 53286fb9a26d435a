"""The pbr pass (headless GL): a white furnace stays white at any roughness, metal mirrors
the sky and roughness blurs it, the corpus's material tests still read right, the image-
based light is baked once, again when a probe redraws, released, and timed."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import moderngl
import numpy as np
import pytest
from PIL import Image

from engine.components import Model, PbrSurface, Skybox
from tests.gl.corpus import CorpusStage
from tools.pbr_spheres import SphereStage, write_spheres

GREY = 188  # sRGB 188 is linear 0.50


def cube_folder(root: Path, name: str, faces: dict[str, tuple[int, int, int]]) -> str:
    folder = root / "cubemaps" / name
    folder.mkdir(parents=True)
    for face in ("px", "nx", "py", "ny", "pz", "nz"):
        Image.new("RGB", (16, 16), faces.get(face, faces["default"])).save(folder / f"{face}.png")
    return f"cubemaps/{name}"


@pytest.fixture
def stages(ctx: moderngl.Context) -> Iterator[list[SphereStage]]:
    made: list[SphereStage] = []
    yield made
    for stage in made:
        stage.close()


def sphere_discs(pixels: np.ndarray, count: int, spacing: float, distance: float) -> list:
    """Each sphere's central disc of pixels, one row of ``count`` (SphereStage's camera)."""
    h, w = pixels.shape[:2]
    half_height = distance * np.tan(np.radians(40.0 / 2))  # SphereStage's wide field of view
    scale = (h / 2) / half_height  # pixels a world unit at the spheres' plane
    yy, xx = np.mgrid[0:h, 0:w]
    discs = []
    for i in range(count):
        cx = w / 2 + (i - (count - 1) / 2) * spacing * scale
        r = 0.5 * scale  # half the sphere's radius of 1 (its rim sees the grazing angles)
        discs.append(pixels[(yy - h / 2) ** 2 + (xx - cx) ** 2 < r * r])
    return discs


@pytest.mark.parametrize("metal", [0.0, 1.0])
def test_a_white_furnace_stays_white_at_any_roughness(ctx, tmp_path, stages, metal):
    sky = cube_folder(tmp_path, "grey", {"default": (GREY, GREY, GREY)})
    roughness = (0.0, 0.3, 0.6, 1.0)
    model = write_spheres(tmp_path / "white.glb", metals=(metal,), roughness=roughness, spacing=2.2)
    stage = SphereStage(
        ctx, model, sky=sky, size=(352, 88), roots=(tmp_path,), lights=False,
        program="pbr#PBR_LINEAR_OUTPUT", distance=4.2,
    )  # fmt: skip
    stages.append(stage)
    pixels = stage.draw().astype(float)
    Image.fromarray(pixels.astype(np.uint8)).save(tmp_path / "furnace.png")
    for rough, disc in zip(roughness, sphere_discs(pixels, 4, 2.2, 4.2), strict=True):
        assert disc.size, "the sphere is in view"
        mean = disc.mean(axis=0)
        # Linear 0.5 in, linear 0.5 out (127.5 levels), within 4%: no light lost or made.
        assert np.all(np.abs(mean - 127.5) < 5.5), (metal, rough, mean)


def test_metal_mirrors_the_sky_and_roughness_blurs_it(ctx, tmp_path, stages):
    model = write_spheres(tmp_path / "metal.glb", metals=(1.0,), roughness=(0.0, 1.0))
    stage = SphereStage(ctx, model, size=(320, 160), lights=False, distance=4.0)
    stages.append(stage)
    pixels = stage.draw().astype(float)
    luminance = pixels @ np.array([0.2126, 0.7152, 0.0722])
    h, w = luminance.shape
    smooth, rough = luminance[:, : w // 2], luminance[:, w // 2 :]
    # The upper half of the smooth ball mirrors the bright sky, the lower the dark ground.
    upper, lower = (
        smooth[h // 2 - 40 : h // 2 - 10, 50:110],
        smooth[h // 2 + 10 : h // 2 + 40, 50:110],
    )
    assert upper.mean() > lower.mean() + 40, (upper.mean(), lower.mean())

    def detail(image: np.ndarray) -> float:
        core = image[h // 2 - 35 : h // 2 + 35, 45:115]
        return float(np.abs(np.diff(core, axis=1)).mean() + np.abs(np.diff(core, axis=0)).mean())

    assert detail(rough) < 0.4 * detail(smooth), (detail(rough), detail(smooth))


def test_the_environment_is_baked_once_and_released(ctx, tmp_path, stages):
    model = write_spheres(tmp_path / "two.glb", metals=(1.0,), roughness=(0.2, 0.8))
    stage = SphereStage(ctx, model, size=(96, 48), lights=False)
    stages.append(stage)
    stage.draw()
    stage.draw(0.5)
    assert stage.resources.ibl_bakes == 1, "one sky, one bake, whatever the frames"
    assert stage.resources.stats()["environments"]["count"] == 2  # the sky's and the table
    stage.resources.reload_cubemap("cubemaps/sky")
    assert stage.resources.stats()["environments"]["count"] == 1, "a reload lets it go"
    stage.draw(1.0)
    assert stage.resources.ibl_bakes == 2, "and bakes it again from the new faces"


def test_a_probe_that_redraws_is_baked_again(ctx, tmp_path, stages):
    from engine.components import ReflectionProbe, Transform

    model = write_spheres(tmp_path / "probe.glb", metals=(1.0,), roughness=(0.3,))
    stage = SphereStage(
        ctx, model, size=(64, 64), lights=False, passes=("reflection_probes", "skybox", "pbr")
    )
    stages.append(stage)
    probe = stage.world.create_entity(
        Transform(position=(0.0, 0.0, 3.0)),
        ReflectionProbe(resolution=16, update="every", interval=1),
    )
    stage.draw()
    for _, model in stage.world.query_component(Model):
        model.environment = f"probe:#{probe}"  # the parts are made again, lit by the probe
    stage.draw(0.1)
    assert {s.environment for _, s in stage.world.query_component(PbrSurface)} == {
        f"probe:#{probe}"
    }
    first = stage.resources.ibl_bakes
    stage.draw(0.2)
    assert stage.resources.ibl_bakes == first + 1, "the probe redrew: its light is baked again"
    assert stage.resources.stats()["environments"]["count"] == 3, "in place: sky, probe, table"


def test_ibl_prefiltering_of_a_512_sky_is_timed(ctx, tmp_path, stages):
    sky = cube_folder(tmp_path, "big", {"default": (90, 140, 200), "py": (255, 255, 240)})
    for face in (tmp_path / "cubemaps" / "big").iterdir():
        Image.open(face).resize((512, 512)).save(face)
    model = write_spheres(tmp_path / "one.glb", metals=(1.0,), roughness=(0.5,))
    stage = SphereStage(ctx, model, sky=sky, size=(32, 32), roots=(tmp_path,), lights=False)
    stages.append(stage)
    resources = stage.resources
    resources.brdf_lut()
    resources.cubemap(sky)
    for program in ("ibl_irradiance", "ibl_prefilter"):
        resources.program(program)  # compiled at start-up, not part of the bake
    ctx.finish()
    start = time.perf_counter()
    resources.environment(sky)
    ctx.finish()
    seconds = time.perf_counter() - start
    print(f"IBL bake of a 512² cube map: {seconds * 1000:.0f} ms")
    assert seconds < 2.0, "the budget is 200 ms on an idle machine; 10x for a shared one"


@pytest.fixture
def corpus(ctx: moderngl.Context) -> Iterator:
    stages: list[CorpusStage] = []

    def render(model: str, sky: bool = True, **options) -> np.ndarray:
        stage = CorpusStage(
            ctx, f"khronos/{model}", passes=("skybox", "pbr"), shading="pbr", **options
        )
        if sky:
            stage.world.create_entity(Skybox(cubemap="cubemaps/sky"))
        stages.append(stage)
        return stage.draw().astype(int)

    yield render
    for stage in stages:
        stage.close()


def red(pixels: np.ndarray) -> np.ndarray:
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    return (r > 150) & (g < 90) & (b < 90)


def test_pbr_samplers_clamp_and_mirror_as_the_file_says(corpus):
    pixels = corpus("TextureSettingsTest/glTF-Binary/TextureSettingsTest.glb", sky=False)
    assert (pixels.sum(axis=2) > 0).mean() > 0.3
    assert red(pixels).sum() == 0, "a red X: a wrap mode not applied"


def test_pbr_emissive_strength_glows_past_white(corpus):
    pixels = corpus("EmissiveStrengthTest/glTF-Binary/EmissiveStrengthTest.glb", sky=False)
    glowing = (pixels[..., 2] > 200) & (pixels[..., 0] > 60)
    assert glowing.sum() > 300
    # Strength 16 is tone mapped towards white, still blue-tinted (PBR Neutral desaturates
    # what it compresses); the grey backdrop under the same light stays below it.
    near_white = (pixels[..., 0] > 200) & (pixels[..., 2] > 250)
    assert near_white.sum() > 50, "strength 16 should tone map to near white"


def test_pbr_clear_coat_base_layers_show_their_labels(corpus):
    pixels = corpus("ClearCoatTest/glTF-Binary/ClearCoatTest.glb")
    dark_text = (pixels.sum(axis=2) < 150).mean()
    assert 0.005 < dark_text < 0.5, dark_text


def test_a_saved_bake_shader_bakes_the_sky_again(ctx, tmp_path, stages):
    model = write_spheres(tmp_path / "reload.glb", metals=(1.0,), roughness=(0.5,))
    stage = SphereStage(ctx, model, size=(64, 32), lights=False)
    stages.append(stage)
    stage.draw()
    resources = stage.resources
    program, files = resources.compile_program("ibl_prefilter")  # what a hot reload does
    resources.replace_program("ibl_prefilter", program, files)
    stage.draw(0.1)
    assert resources.ibl_bakes == 2, "the new prefilter shader's light, not the old one's"
    stage.draw(0.2)
    assert resources.ibl_bakes == 2


def test_pbr_reads_the_emissive_texture_on_the_second_uv_set(corpus):
    pixels = corpus("MultiUVTest/glTF-Binary/MultiUVTest.glb", sky=False, light=False)
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    green = (g > 100) & (g > r + 40) & (g > b + 40)
    assert green.sum() > 200, "the glTF logo is on TEXCOORD_1"


def test_pbr_applies_texture_transforms(corpus):
    pixels = corpus("TextureTransformTest/glTF/TextureTransformTest.gltf", sky=False)
    top = pixels[: pixels.shape[0] // 2]
    r, g, b = top[..., 0], top[..., 1], top[..., 2]
    assert ((r > 150) & (g > 150) & (b < 80)).sum() < 100, "yellow: the offset was not applied"


def map_png(rgb: tuple[int, int, int]) -> bytes:
    import io

    stream = io.BytesIO()
    Image.new("RGB", (4, 4), rgb).save(stream, format="PNG")
    return stream.getvalue()


@pytest.mark.parametrize(
    ("slot", "rgb"),
    [("metallicRoughnessTexture", (0, 0, 255)), ("occlusionTexture", (40, 40, 40))],
)
def test_data_maps_change_the_surface_as_the_file_says(ctx, tmp_path, stages, slot, rgb):
    """Beside a gold metal sphere of roughness factor 1 (rough) and 0 (smooth): a map of
    roughness 0 (green) and metal 1 (blue) makes the rough one a mirror (more of the
    sky's detail); an occlusion map of 0.16 darkens the smooth one's sky light."""
    factor = 1.0 if slot.startswith("metal") else 0.0
    plain = write_spheres(tmp_path / "plain.glb", colour=(1.0, 0.8, 0.4, 1.0), metals=(1.0,),
                          roughness=(factor,))  # fmt: skip
    mapped = tmp_path / "mapped.glb"
    from tools.model_files import GltfBuilder
    from tools.pbr_spheres import sphere

    g = GltfBuilder()
    material = g.material("m", (1.0, 0.8, 0.4, 1.0), metallic=1.0, roughness=0.0)
    where = g.doc["materials"][material]
    holder = where["pbrMetallicRoughness"] if slot.startswith("metallic") else where
    holder[slot] = {"index": g.image(map_png(rgb))}
    where["pbrMetallicRoughness"]["roughnessFactor"] = factor
    shape = sphere()
    shape.material = material
    g.scene([g.node("s", g.mesh([shape]))])
    g.write_glb(mapped)
    drawn = []
    for path in (plain, mapped):
        stage = SphereStage(ctx, path, size=(160, 80), lights=False, distance=3.0)
        stages.append(stage)
        drawn.append(stage.draw().astype(float)[20:60, 60:100] @ [0.2126, 0.7152, 0.0722])
    before, after = drawn
    if slot.startswith("metal"):
        detail = [np.abs(np.diff(d, axis=1)).mean() for d in drawn]
        assert detail[1] > 2.0 * detail[0], detail
    else:
        assert after.mean() < 0.6 * before.mean(), (after.mean(), before.mean())


@pytest.mark.parametrize("shadows", [True, False])
def test_a_pbr_ground_receives_the_sun_shadow_of_a_pbr_sphere(ctx, tmp_path, stages, shadows):
    from engine.components import Camera, Sun
    from tools.model_files import GltfBuilder, box
    from tools.pbr_spheres import sphere

    g = GltfBuilder()
    white = g.material("white", (0.8, 0.8, 0.8, 1.0), metallic=0.0, roughness=0.8)
    ground, ball = box((6.0, 0.1, 6.0)), sphere()
    ground.material = ball.material = white
    g.scene([
        g.node("ground", g.mesh([ground]), translation=(0.0, -1.2, 0.0)),
        g.node("ball", g.mesh([ball]), translation=(0.0, 0.5, 0.0)),
    ])  # fmt: skip
    model = g.write_glb(tmp_path / "shadow.glb")
    stage = SphereStage(
        ctx, model, size=(96, 96), lights=False, passes=("sun_shadows", "skybox", "pbr")
    )
    stages.append(stage)
    stage.world.create_entity(Sun(direction=(0.0, -1.0, 0.0), intensity=1.0, shadows=shadows))
    for _, camera in stage.world.query_component(Camera):
        camera.position, camera.pitch = (0.0, 3.0, 7.0), -35.0
    pixels = stage.draw().astype(float)
    ground_row = pixels[39:44] @ [0.2126, 0.7152, 0.0722]  # the ground just below the ball
    under, beside = ground_row[:, 44:52].mean(), ground_row[:, 8:16].mean()
    if shadows:
        assert under < 0.7 * beside, (under, beside)
    else:
        assert abs(under - beside) < 0.1 * beside, (under, beside)


def test_a_pbr_model_in_a_scene_without_the_pass_is_named(caplog):
    import logging

    from engine.plugins import discover_plugins
    from engine.scene.runtime import pass_order, warn_undrawn
    from tests.conftest import ASSETS, SHADERS

    plugins = discover_plugins()
    text = """
[scene]
passes = ["skybox", "lit"]

[[entities]]
name = "camera"
camera = {}

[[entities]]
name = "helmet"
transform = {}
model = { source = "models/spheres.glb", shading = "pbr" }
"""
    scene = plugins.loader([ASSETS], [SHADERS]).loads(text, source="helmet.toml")
    with caplog.at_level(logging.WARNING):
        warn_undrawn(scene, pass_order(scene, plugins.passes), plugins.passes)
    lines = [r.getMessage() for r in caplog.records if "'pbr'" in r.getMessage()]
    assert len(lines) == 1 and "('helmet')" in lines[0], lines
