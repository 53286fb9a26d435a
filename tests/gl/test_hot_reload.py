"""Hot reload on a real (headless) GL context: edit files on disk, watch the frames change.

Each test renders the demo world from temporary copies of ``shaders/`` and ``assets/`` at a
tiny size, drives :class:`HotReloader` on a simulated clock (one frame = 1/60 s) and edits
the files the way editors do. Frames are read back and compared pixel for pixel.
Textures and stages that do not exist are swept every fourth poll, so edits to them may
take up to three frames longer to be seen.
"""

from __future__ import annotations

import ctypes
import logging
import os
import shutil
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from engine.errors import ShaderError
from engine.render.pipeline import Pipeline
from engine.render.target import OffscreenTarget
from engine.renderer import Renderer
from engine.resources.finder import AssetFinder
from engine.resources.hot_reload import HotReloader, Reload
from engine.resources.manager import ResourceManager
from engine.world import World
from game import demo
from game.cli import main as cli_main
from game.still import DEFAULT_PASSES, StillOptions, render_still
from tests.conftest import ASSETS

SIZE = (64, 36)
FRAME = 1.0 / 60.0
DEBOUNCE = 0.05
# Looking up a little: the top rows are sky, the bottom rows terrain and water.
CAMERA = demo.CameraStart(pitch=10.0)
LOGGER = "engine.resources.hot_reload"
GREEN = (0, 255, 0)


def solid_sky(rgb: tuple[int, int, int], pad: int = 0) -> str:
    """A sky fragment shader that outputs one colour; ``pad`` varies the file's size."""
    r, g, b = (c / 255.0 for c in rgb)
    return (
        "#version 330 core\n"
        f"// solid sky{' ' * pad}\n"
        "out vec4 f_colour;\n"
        "void main() {\n"
        f"    f_colour = vec4({r:.4f}, {g:.4f}, {b:.4f}, 1.0);\n"
        "}\n"
    )


# Line 5 is the broken one: the error must point there.
BROKEN_SKY = (
    "#version 330 core\nout vec4 f_colour;\n\nvoid main() {\n    f_colour = vec4(1.0) +;\n}\n"
)
BROKEN_LINE = 5


class Scene:
    """The demo world, a renderer, a target and a reloader on one simulated clock."""

    def __init__(
        self, ctx, shaders: Path, assets: Path, passes: tuple[str, ...] | None = None
    ) -> None:
        self.ctx = ctx
        self.now = 0.0
        self.shaders = shaders
        self.world = World()
        demo.build_demo(self.world, CAMERA)
        self.resources = ResourceManager(ctx, AssetFinder([assets]), [shaders])
        pipeline = Pipeline.from_names(list(DEFAULT_PASSES))
        if passes is not None:
            pipeline.only(passes)
        self.renderer = Renderer(ctx, self.resources, pipeline)
        self.target = OffscreenTarget(ctx, SIZE)
        # Only the simulated clock counts (not file ages), so a slow machine cannot settle a
        # change earlier than the test expects.
        self.reloader = HotReloader(
            self.resources,
            debounce=DEBOUNCE,
            interval=0.0,
            clock=lambda: self.now,
            trust_mtime=False,
        )
        self.reloads: list[Reload] = []
        # Textures load on first use, during a frame; the next poll starts watching them.
        self.frame()
        self.reloader.poll()

    def frame(self) -> np.ndarray:
        """One turn of the frame loop: poll between frames, draw, read back."""
        self.now += FRAME
        self.reloads += self.reloader.poll()
        self.reloader.run_frame(
            lambda: self.renderer.draw(self.world, self.target.framebuffer, SIZE, 0.0)
        )
        return self.target.read_pixels()

    def frames(self, count: int) -> list[np.ndarray]:
        return [self.frame() for _ in range(count)]

    def until(self, predicate: Callable[[np.ndarray], bool], limit: int = 8) -> int:
        """Frames drawn until one satisfies ``predicate``; fail after ``limit``."""
        for n in range(1, limit + 1):
            if predicate(self.frame()):
                return n
        raise AssertionError(f"no frame within {limit} frames showed the change")

    def until_reloaded(self, count: int, limit: int = 12) -> None:
        """Draw frames until ``count`` reloads have happened in all; fail after ``limit``."""
        for _ in range(limit):
            self.frame()
            if len(self.reloads) >= count:
                return
        raise AssertionError(f"{len(self.reloads)} reloads after {limit} frames, not {count}")

    def wait_out_debounce(self) -> None:
        """See the change, then let the quiet period pass without drawing (a tight loop)."""
        self.now += FRAME
        self.reloads += self.reloader.poll()
        self.now += DEBOUNCE

    def close(self) -> None:
        self.reloader.close()
        self.target.release()
        self.renderer.release()
        self.resources.close()
        self.world.delete()


@pytest.fixture
def asset_copy(tmp_path: Path) -> Path:
    target = tmp_path / "assets"
    shutil.copytree(ASSETS, target)
    return target


# The demo's passes but its planar reflection: with it the lakes mirror whatever the sky
# pass draws, so a sky edit rightly changes them too; these tests check that a shader edit
# changes that shader's own pixels and nothing else.
UNMIRRORED = tuple(p for p in DEFAULT_PASSES if p != "planar_reflection")


@pytest.fixture
def scene(ctx, shader_copy: Path) -> Iterator[Scene]:
    s = Scene(ctx, shader_copy, ASSETS, passes=UNMIRRORED)
    yield s
    s.close()


def test_a_sky_edit_shows_in_the_lakes_that_mirror_it(ctx, shader_copy: Path) -> None:
    """With the planar reflection the water shows the sky pass's own picture, so an edit
    of the sky shader reaches the lakes too (a reflection of the cube map would not)."""
    scene = Scene(ctx, shader_copy, ASSETS)
    try:
        before = scene.frame()
        (scene.shaders / "skybox.frag").write_text(solid_sky(GREEN))
        scene.until(lambda px: is_colour(sky(px), GREEN), limit=6)
        after = scene.frame().astype(int)
        greener = after[..., 1] - before[..., 1].astype(int)
        assert (greener[-4:] > 8).mean() > 0.2, "the lake in front mirrors the green sky"
    finally:
        scene.close()


@pytest.fixture
def sky_scene(ctx, shader_copy: Path) -> Iterator[Scene]:
    """Only the sky pass: a cheap frame, for the save patterns and the 200 cycles."""
    s = Scene(ctx, shader_copy, ASSETS, passes=("skybox",))
    yield s
    s.close()


def sky(pixels: np.ndarray) -> np.ndarray:
    return pixels[:4]


def ground(pixels: np.ndarray) -> np.ndarray:
    return pixels[-4:]


def is_colour(region: np.ndarray, rgb: tuple[int, int, int]) -> bool:
    return bool(np.all(np.abs(region.astype(int) - rgb) <= 1))


def error_records(caplog: pytest.LogCaptureFixture) -> list[logging.LogRecord]:
    return [r for r in caplog.records if r.name == LOGGER and r.levelno >= logging.ERROR]


def live_gl_objects(kind: str, upto: int = 1 << 16) -> int:
    """How many GL names of ``kind`` (Program, Shader, Texture) exist in the context.

    Mesa hands out new names above every name used before in the process (a long suite
    reaches the thousands), so the count goes far past what one test makes.
    """
    gl = ctypes.CDLL("libOpenGL.so.0")
    # A program deleted while in use lives on until another is used: count none as in use.
    gl.glUseProgram.argtypes = [ctypes.c_uint]
    gl.glUseProgram(0)
    is_name = getattr(gl, f"glIs{kind}")
    is_name.restype = ctypes.c_ubyte
    is_name.argtypes = [ctypes.c_uint]
    return sum(1 for name in range(1, upto) if is_name(name))


# ---- the sky becomes what the shader says ----------------------------------------------


def test_editing_the_sky_shader_shows_within_the_next_frames(scene: Scene) -> None:
    before = scene.frame()
    assert not is_colour(sky(before), GREEN)
    terrain = scene.resources.program("terrain")
    water = scene.resources.program("water")
    camera = scene.world.query_component(demo.Camera).__next__()[1]
    camera_before = (camera.position.copy(), camera.yaw, camera.pitch)

    (scene.shaders / "skybox.frag").write_text(solid_sky(GREEN))
    frames = scene.until(lambda px: is_colour(sky(px), GREEN), limit=6)

    assert frames <= 5  # the debounce (3 frames) and the frame that draws it
    after = scene.frame()
    assert np.array_equal(ground(after), ground(before))  # terrain and water untouched
    assert scene.resources.program("terrain") is terrain
    assert scene.resources.program("water") is water
    assert (camera.position.tolist(), camera.yaw, camera.pitch) == (
        camera_before[0].tolist(),
        *camera_before[1:],
    )
    assert [r.resource for r in scene.reloads] == ["program:skybox"]
    assert scene.reloader.errors == {}


def test_the_new_program_gets_every_uniform_and_texture_again(scene: Scene) -> None:
    before = scene.frame()
    # The same sky with red and blue swapped: only right if the cube map is bound and the
    # view, projection and rotation uniforms are set on the new program object.
    path = scene.shaders / "skybox.frag"
    path.write_text(path.read_text().replace(".rgb, 1.0)", ".bgr, 1.0)"))
    scene.until(lambda px: not np.array_equal(sky(px), sky(before)))
    after = scene.frame()
    assert np.abs(sky(after).astype(int) - sky(before)[..., ::-1]).max() <= 1
    assert np.array_equal(ground(after), ground(before))


# ---- a broken shader -------------------------------------------------------------------


def test_a_broken_shader_keeps_the_last_good_frame_and_names_file_and_line(
    scene: Scene, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.INFO, logger=LOGGER)
    good = scene.frame()
    path = scene.shaders / "skybox.frag"
    path.write_text(BROKEN_SKY)

    for pixels in scene.frames(12):  # nothing raises; every frame is the last good one
        assert np.array_equal(pixels, good)

    error = scene.reloader.errors["program:skybox"]
    assert error.message.startswith(f"{path}:{BROKEN_LINE}: ")
    assert (str(path), BROKEN_LINE) in error.locations
    records = error_records(caplog)
    assert len(records) == 1, "the error is logged once per change, not once per frame"
    assert records[0].getMessage().startswith(f"{path}:{BROKEN_LINE}: ")
    count = scene.resources.stats()["programs"]["count"]

    path.write_text(solid_sky(GREEN))
    scene.until(lambda px: is_colour(sky(px), GREEN))
    assert scene.reloader.errors == {}
    assert scene.resources.stats()["programs"]["count"] == count
    assert len(error_records(caplog)) == 1


def test_an_error_in_an_include_names_the_included_file(
    scene: Scene, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.INFO, logger=LOGGER)
    good = scene.frame()
    include = scene.shaders / "include" / "lighting.glsl"
    lines = include.read_text().splitlines()
    lines.insert(2, "float broken_here = ;")  # becomes line 3 of lighting.glsl
    include.write_text("\n".join(lines) + "\n")

    for pixels in scene.frames(6):
        assert np.array_equal(pixels, good)
    errors = scene.reloader.errors
    # The water's feature variants (water#WATER_...) include it too, and are named with it.
    assert {"program:terrain", "program:water"} <= set(errors)
    assert all(e.startswith(("program:terrain", "program:water")) for e in errors)
    for error in errors.values():
        assert error.message.startswith(f"{include}:3: ")
    # Two programs, one mistake: one log record naming both.
    records = error_records(caplog)
    assert len(records) == 1
    assert "program:terrain" in records[0].getMessage()
    assert "program:water" in records[0].getMessage()


def test_a_program_that_compiles_but_breaks_the_frame_is_swapped_back(
    scene: Scene, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.INFO, logger=LOGGER)
    good = scene.frame()
    old = scene.resources.program("skybox")
    vert = scene.shaders / "skybox.vert"
    # Valid GLSL, but the pass sets a float on what is now a matrix: drawing raises.
    source = vert.read_text()
    source = source.replace("uniform float u_sky_rotation;", "uniform mat3 u_sky_rotation;")
    source = source.replace("radians(u_sky_rotation)", "u_sky_rotation[0][0]")
    vert.write_text(source)

    for pixels in scene.frames(6):
        assert np.array_equal(pixels, good)  # the failed frame was drawn again, not lost
    assert scene.resources.program("skybox") is old
    error = scene.reloader.errors["program:skybox"]
    assert error.message.startswith(f"{vert}: ")
    assert "drawing with it failed" in error.message
    assert len(error_records(caplog)) == 1


# ---- includes ---------------------------------------------------------------------------


@pytest.mark.parametrize("include", ["include/lighting.glsl", "include/surface.vert.glsl"])
def test_editing_an_include_reloads_every_program_that_includes_it(
    scene: Scene, include: str
) -> None:
    scene.frame()
    generations = {n: scene.resources.program_generation(n) for n in ("skybox", "terrain", "water")}
    path = scene.shaders / include
    path.write_text(path.read_text() + "\n// edited\n")
    scene.frames(5)
    reloaded = sorted(r.resource for r in scene.reloads)
    # The water's feature variants (water#WATER_...) include both files too, and so do the
    # variants the demo's sun draws with (name#...SUN...) and its shadow maps' programs
    # (name@shadow_caster: the material's vertex stage).
    assert [r for r in reloaded if "#" not in r and "@" not in r] == [
        "program:terrain",
        "program:water",
    ]
    bases = {r.split("#")[0] for r in reloaded}
    assert bases <= {
        "program:terrain",
        "program:water",
        "program:terrain_one_light",
        "program:water_one_light",
        "program:terrain@shadow_caster",
    }, bases
    assert all(r.startswith("program:water#") or "SUN" in r for r in reloaded if "#" in r)
    assert all(r.ok for r in scene.reloads)
    assert scene.resources.program_generation("terrain") == generations["terrain"] + 1
    assert scene.resources.program_generation("water") == generations["water"] + 1
    assert scene.resources.program_generation("skybox") == generations["skybox"]


def test_an_include_added_later_is_watched_and_a_missing_one_is_retried(scene: Scene) -> None:
    scene.frame()
    frag = scene.shaders / "skybox.frag"
    frag.write_text(
        '#version 330 core\n#include "include/sky_colour.glsl"\nout vec4 f_colour;\n'
        "void main() { f_colour = vec4(sky_colour(), 1.0); }\n"
    )
    scene.frames(5)
    error = scene.reloader.errors["program:skybox"]
    assert error.message.startswith(f"{frag}:2: ")
    assert "not found" in error.message

    new_include = scene.shaders / "include" / "sky_colour.glsl"
    new_include.write_text("vec3 sky_colour() { return vec3(0.0, 1.0, 0.0); }\n")
    scene.until(lambda px: is_colour(sky(px), GREEN))  # creating the file retried the build
    assert scene.reloader.errors == {}

    new_include.write_text("vec3 sky_colour() { return vec3(0.0, 0.0, 1.0); }\n")
    scene.until(lambda px: is_colour(sky(px), (0, 0, 255)))  # and it is watched from now on


def test_an_include_cycle_is_a_clear_error_and_fixing_it_clears_it(sky_scene: Scene) -> None:
    good = sky_scene.frame()
    include = sky_scene.shaders / "include"
    (include / "a.glsl").write_text('#include "b.glsl"\nvec3 a() { return vec3(0.0, 1.0, 0.0); }\n')
    (include / "b.glsl").write_text('#include "a.glsl"\n')
    frag = sky_scene.shaders / "skybox.frag"
    frag.write_text(
        '#version 330 core\n#include "include/a.glsl"\nout vec4 f_colour;\n'
        "void main() { f_colour = vec4(a(), 1.0); }\n"
    )
    for pixels in sky_scene.frames(5):
        assert np.array_equal(pixels, good)
    message = sky_scene.reloader.errors["program:skybox"].message
    assert message.startswith(f"{include / 'b.glsl'}:1: include cycle: ")
    assert "a.glsl -> " in message and message.endswith("a.glsl")

    (include / "b.glsl").write_text("// no longer includes a.glsl\n")
    sky_scene.until(lambda px: is_colour(sky(px), GREEN))
    assert sky_scene.reloader.errors == {}


# ---- editors' save patterns -------------------------------------------------------------


def test_atomic_save_by_rename_like_vs_code(sky_scene: Scene) -> None:
    sky_scene.frame()
    path = sky_scene.shaders / "skybox.frag"
    temp = path.with_name(".skybox.frag.tmp-1234")
    temp.write_text(solid_sky(GREEN))
    os.replace(temp, path)
    sky_scene.until(lambda px: is_colour(sky(px), GREEN))
    assert sky_scene.reloader.errors == {}


def test_vim_save_renames_the_original_away_and_writes_a_new_file(sky_scene: Scene) -> None:
    sky_scene.frame()
    path = sky_scene.shaders / "skybox.frag"
    backup = path.with_name("skybox.frag~")
    os.rename(path, backup)  # for a moment there is no skybox.frag at all
    (path.parent / "4913").write_text("")  # vim's probe file
    (path.parent / "4913").unlink()
    path.write_text(solid_sky(GREEN))
    backup.unlink()
    sky_scene.until(lambda px: is_colour(sky(px), GREEN))
    assert sky_scene.reloader.errors == {}
    assert [r.ok for r in sky_scene.reloads] == [True]


def test_truncate_then_write_inside_the_quiet_period_is_one_clean_reload(
    sky_scene: Scene,
) -> None:
    sky_scene.frame()
    path = sky_scene.shaders / "skybox.frag"
    with path.open("w") as f:  # truncated: an empty file is on disk now
        f.flush()
        sky_scene.frame()
        f.write(solid_sky(GREEN))
    sky_scene.until(lambda px: is_colour(sky(px), GREEN))
    assert sky_scene.reloader.errors == {}
    assert [r.ok for r in sky_scene.reloads] == [True]


def test_a_half_written_file_seen_mid_save_resolves_on_the_next_change(
    sky_scene: Scene,
) -> None:
    good = sky_scene.frame()
    path = sky_scene.shaders / "skybox.frag"
    text = solid_sky(GREEN)
    with path.open("w") as f:
        f.write(text[: len(text) // 2])
        f.flush()
        for pixels in sky_scene.frames(6):  # a slow save: the half file settles and fails
            assert np.array_equal(pixels, good)
        assert "program:skybox" in sky_scene.reloader.errors
        f.write(text[len(text) // 2 :])
    sky_scene.until(lambda px: is_colour(sky(px), GREEN))
    assert sky_scene.reloader.errors == {}


def test_several_saves_in_quick_succession_are_one_reload(sky_scene: Scene) -> None:
    sky_scene.frame()
    path = sky_scene.shaders / "skybox.frag"
    colours = [(255, 0, 0), (0, 0, 255), (255, 255, 0), (0, 255, 255), GREEN]
    for i, colour in enumerate(colours):
        path.write_text(solid_sky(colour, pad=i))
        sky_scene.frame()  # 17 ms apart: inside the quiet period every time
    sky_scene.until(lambda px: is_colour(sky(px), GREEN))
    assert [r.resource for r in sky_scene.reloads] == ["program:skybox"]


def test_a_deleted_file_keeps_the_program_reports_once_and_recovers(
    sky_scene: Scene, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.INFO, logger=LOGGER)
    good = sky_scene.frame()
    path = sky_scene.shaders / "skybox.frag"
    path.unlink()
    for pixels in sky_scene.frames(30):  # half a second without the file
        assert np.array_equal(pixels, good)
    error = sky_scene.reloader.errors["program:skybox"]
    assert "skybox.frag not found" in error.message
    assert len(error_records(caplog)) == 1

    path.write_text(solid_sky(GREEN))
    sky_scene.until(lambda px: is_colour(sky(px), GREEN))
    assert sky_scene.reloader.errors == {}


def test_a_briefly_missing_file_reports_nothing(sky_scene: Scene) -> None:
    sky_scene.frame()
    path = sky_scene.shaders / "skybox.frag"
    path.unlink()
    sky_scene.frame()  # missing for one frame, less than the debounce
    assert sky_scene.reloader.errors == {}
    path.write_text(solid_sky(GREEN))
    sky_scene.until(lambda px: is_colour(sky(px), GREEN))
    assert sky_scene.reloader.errors == {}
    assert [r.ok for r in sky_scene.reloads] == [True]


# ---- no leaks -------------------------------------------------------------------------------


def test_200_edit_and_reload_cycles_leak_nothing(sky_scene: Scene) -> None:
    scene = sky_scene
    path = scene.shaders / "skybox.frag"
    scene.frame()
    scene.reloader.poll()
    # One edit before the counts: what the first reload retires is not a leak.
    path.write_text(solid_sky((1, 2, 3)))
    scene.wait_out_debounce()
    assert is_colour(sky(scene.frame()), (1, 2, 3))
    stats = scene.resources.stats()
    gpu_bytes = scene.resources.gpu_bytes()
    programs = live_gl_objects("Program")
    shaders = live_gl_objects("Shader")
    rng = np.random.default_rng(4)
    shown = None
    for cycle in range(200):
        if cycle % 5 == 4:
            path.write_text(BROKEN_SKY + " " * (cycle % 2))  # every fifth edit is a mistake
        else:
            shown = tuple(int(c) for c in rng.integers(0, 256, 3))
            path.write_text(solid_sky(shown, pad=cycle % 2))
        scene.wait_out_debounce()
        pixels = scene.frame()
        assert is_colour(sky(pixels), shown), f"cycle {cycle}"
        assert ("program:skybox" in scene.reloader.errors) == (cycle % 5 == 4)
    assert len(scene.reloads) == 201
    scene.frame()
    assert scene.resources.stats() == stats
    assert scene.resources.gpu_bytes() == gpu_bytes
    assert live_gl_objects("Program") == programs
    assert live_gl_objects("Shader") == shaders


@pytest.mark.parametrize(
    ("stage", "text"),
    [
        ("skybox.frag", BROKEN_SKY),
        ("skybox.vert", "#version 330 core\nvoid main() { gl_Position = vec4(1.0) +; }\n"),
        ("skybox.geom", "#version 330 core\nlayout(triangles) in;\nbroken;\n"),
    ],
)
def test_a_failed_compile_of_any_stage_leaves_no_gl_object_behind(
    ctx, shader_copy: Path, stage: str, text: str
) -> None:
    with ResourceManager(ctx, AssetFinder([ASSETS]), [shader_copy]) as manager:
        manager.program("skybox")
        programs, shaders = live_gl_objects("Program"), live_gl_objects("Shader")
        (shader_copy / stage).write_text(text)
        for _ in range(3):
            with pytest.raises(ShaderError, match=stage.replace(".", r"\.")):
                manager.compile_program("skybox")
        assert (live_gl_objects("Program"), live_gl_objects("Shader")) == (programs, shaders)


def test_texture_and_cube_map_reloads_leak_nothing(ctx, shader_copy: Path, asset_copy) -> None:
    scene = Scene(ctx, shader_copy, asset_copy)
    try:
        scene.frame()
        gpu_bytes = scene.resources.gpu_bytes()
        textures = live_gl_objects("Texture")
        rock = asset_copy / "textures" / "rock.png"
        original = rock.read_bytes()
        for i in range(6):
            if i % 2:
                rock.write_bytes(original)
            else:
                Image.new("RGB", (512, 512), (200, 40 + i, 40)).save(rock)
            face = asset_copy / "cubemaps" / "sky" / "px.png"
            face.write_bytes(face.read_bytes())  # touched: the cube map reloads too
            scene.until_reloaded(2 * (i + 1))
        assert len(scene.reloads) == 12 and all(r.ok for r in scene.reloads)
        assert scene.resources.gpu_bytes() == gpu_bytes
        assert live_gl_objects("Texture") == textures
    finally:
        scene.close()


# ---- textures and cube-map faces -----------------------------------------------------------


def test_repainting_the_cube_map_faces_repaints_sky_and_reflection(
    ctx, shader_copy: Path, asset_copy: Path
) -> None:
    scene = Scene(ctx, shader_copy, asset_copy)
    try:
        before = scene.frame()
        folder = asset_copy / "cubemaps" / "sky"
        for face in ("px", "nx", "py", "ny", "pz", "nz"):  # "save all": six files at once
            Image.new("RGB", (16, 16), (255, 0, 255)).save(folder / f"{face}.png")
        scene.until(lambda px: is_colour(sky(px), (255, 0, 255)))
        after = scene.frame()
        assert not np.array_equal(ground(after), ground(before))  # the water reflects it
        assert [r.resource for r in scene.reloads] == ["cubemap:cubemaps/sky"]
        assert scene.resources.cubemap("cubemaps/sky").size == (16, 16)
    finally:
        scene.close()


def test_a_broken_image_keeps_the_old_texture_and_reports_the_file(
    ctx, shader_copy: Path, asset_copy: Path, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.INFO, logger=LOGGER)
    scene = Scene(ctx, shader_copy, asset_copy)
    try:
        good = scene.frame()
        rock = asset_copy / "textures" / "rock.png"
        original = rock.read_bytes()
        rock.write_bytes(original[: len(original) // 3])  # a half-written PNG
        for pixels in scene.frames(6):
            assert np.array_equal(pixels, good)
        error = scene.reloader.errors["texture:textures/rock.png"]
        assert error.message.startswith(f"{rock}: ")
        assert len(error_records(caplog)) == 1

        Image.new("RGB", (64, 64), (255, 0, 0)).save(rock)
        scene.until(lambda px: not np.array_equal(ground(px), ground(good)))
        assert scene.reloader.errors == {}
        red_terrain = scene.frame()
        assert red_terrain[..., 0].mean() > good[..., 0].mean()
    finally:
        scene.close()


# ---- heightmaps -----------------------------------------------------------------------------


def test_a_saved_heightmap_reshapes_the_terrain_and_a_broken_one_keeps_it(
    ctx, shader_copy: Path, asset_copy: Path, caplog: pytest.LogCaptureFixture
) -> None:
    """Heightmaps were not watched at all. Now a broken save (1000 bytes: no square) keeps
    the last good terrain with one error naming the file; a good one, of another size,
    is cut into chunks again; the old terrain's buffers are released each time."""
    caplog.set_level(logging.INFO, logger=LOGGER)
    scene = Scene(ctx, shader_copy, asset_copy)
    try:
        good = scene.frame()
        gpu_bytes = scene.resources.gpu_bytes()
        raw = asset_copy / "heightmaps" / "terrain.raw"
        original = raw.read_bytes()
        raw.write_bytes(original[:1000])
        for pixels in scene.frames(6):
            assert np.array_equal(pixels, good)
        error = scene.reloader.errors["heightmap:heightmaps/terrain.raw"]
        assert error.message == (
            f"{raw}: a .raw heightmap must hold N*N bytes (a square of 8-bit heights); "
            "1000 bytes is not a square number"
        )
        assert len(error_records(caplog)) == 1

        raw.write_bytes(bytes([255]) * (129 * 129))  # flat, high and smaller: another terrain
        scene.until(lambda px: not np.array_equal(ground(px), ground(good)))
        assert scene.reloader.errors == {}
        assert scene.resources.heightmap("heightmaps/terrain.raw").shape == (129, 129)

        raw.write_bytes(original)
        scene.until(lambda px: np.array_equal(px, good))
        assert scene.resources.gpu_bytes() == gpu_bytes, "the replaced terrains are released"
        names = [r.resource for r in scene.reloads]
        assert set(names) == {"heightmap:heightmaps/terrain.raw"} and len(names) == 3
    finally:
        scene.close()


def test_a_heightmap_saved_over_the_gpu_budget_keeps_the_terrain(
    ctx, shader_copy: Path, asset_copy: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The budget is checked before the old terrain is let go: a 513 x 513 save under an
    8 MiB budget (the 257 x 257 terrain needs 5.6 MiB) is one error naming the file and
    the variable, and the last good terrain keeps drawing."""
    monkeypatch.setenv("TARN_LIMIT_HEIGHTMAP_GPU_BYTES", str(8 * 1024 * 1024))
    scene = Scene(ctx, shader_copy, asset_copy)
    try:
        good = scene.frame()
        raw = asset_copy / "heightmaps" / "terrain.raw"
        raw.write_bytes(bytes(513 * 513))
        for pixels in scene.frames(6):
            assert np.array_equal(pixels, good)
        error = scene.reloader.errors["heightmap:heightmaps/terrain.raw"]
        assert error.message.startswith(f"{raw}: a 513x513 heightmap makes 22 MiB of vertex")
        assert "over the 8 MiB GPU budget" in error.message
        assert "TARN_LIMIT_HEIGHTMAP_GPU_BYTES raises it" in error.message
        assert scene.resources.heightmap("heightmaps/terrain.raw").shape == (257, 257)
    finally:
        scene.close()


# ---- start-up ------------------------------------------------------------------------------


def test_a_shader_broken_at_start_up_is_a_clear_start_up_error(shader_copy: Path) -> None:
    path = shader_copy / "skybox.frag"
    path.write_text(BROKEN_SKY)
    options = StillOptions(size=SIZE, shader_roots=(shader_copy,))
    with pytest.raises(ShaderError) as caught:
        render_still(options)
    assert str(caught.value).startswith(f"{path}:{BROKEN_LINE}: ")


def test_the_render_command_reports_a_broken_shader_by_file_and_line(
    shader_copy: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    include = shader_copy / "include" / "lighting.glsl"
    include.write_text("float oops = ;\n" + include.read_text())
    out = tmp_path / "shot.png"
    code = cli_main(["render", "--size", "64x36", "--shaders", str(shader_copy), "--out", str(out)])
    assert code == 1
    assert f"error: {include}:1: " in capsys.readouterr().err
    assert not out.exists()
