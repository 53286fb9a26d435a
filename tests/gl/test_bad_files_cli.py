"""Hostile files through the command line, as a careless user or an attacker would hand them
over: ``python -m game render`` with ``--scene``, ``--skybox`` or ``--shaders`` naming crafted
files (textures, cube faces, heightmaps, shaders; ``test_bad_input_cli.py`` has the scene
text and option cases). Every case must exit 1 with one line naming the file and the
problem, no traceback, in bounded time and bounded memory (the child's own peak RSS, from
``wait4``).
"""

from __future__ import annotations

import re
import shutil
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from tests.conftest import REPO, SHADERS
from tools.hostile_files import (
    blank_png,
    eps_as_png,
    fifo,
    header_only_png,
    many_faces_obj,
    many_nodes_gltf,
    node_chain_gltf,
    scene_with,
    scene_with_long_text,
    scene_with_model,
    sky_with,
    sparse_file,
    truncated_png,
)
from tools.measured_run import MeasuredRun, run_measured

MiB = 1024 * 1024
TIME_LIMIT = 60.0  # seconds; a good run takes 1-3 s, the old 12000^2 decode took 20+
MEMORY_LIMIT_MB = 400  # a good render peaks near 215 MiB, a refused file near 120-165 MiB;
# the decodes these cases used to do took 1.8 GB


def run_game(*args: str, timeout: float = TIME_LIMIT) -> MeasuredRun:
    """Run the CLI and read that child's own peak memory; running past ``timeout`` fails."""
    run = run_measured([sys.executable, "-m", "game", *args], REPO, timeout)
    if run.timed_out:
        pytest.fail(f"{args} ran past {timeout} s")
    return run


def shaders_with(folder: Path, edit: Callable[[Path], object]) -> Path:
    shaders = folder / "shaders"
    shutil.copytree(SHADERS, shaders)
    edit(shaders)
    return shaders


def include_in_terrain(name: str) -> Callable[[Path], None]:
    def edit(shaders: Path) -> None:
        frag = shaders / "terrain.frag"
        text = frag.read_text().replace('#include "include/lighting.glsl"', f'#include "{name}"')
        frag.write_text(text)

    return edit


def symlinked_include(shaders: Path) -> None:
    secret = shaders.parent / "secret.glsl"
    secret.write_text("// not a shader\n")
    (shaders / "include" / "link.glsl").symlink_to(secret)
    include_in_terrain("include/link.glsl")(shaders)


def deep_include_chain(shaders: Path) -> None:
    """terrain.frag -> include/d1.glsl -> ... -> include/d3000.glsl: once Python's
    RecursionError naming no file."""
    for number in range(1, 3000):
        (shaders / "include" / f"d{number}.glsl").write_text(f'#include "d{number + 1}.glsl"\n')
    (shaders / "include" / "d3000.glsl").write_text("// the end\n")
    include_in_terrain("include/d1.glsl")(shaders)


def replace_sky_shader(make: Callable[[Path], object]) -> Callable[[Path], None]:
    def edit(shaders: Path) -> None:
        (shaders / "skybox.frag").unlink()
        make(shaders / "skybox.frag")

    return edit


# Each case: (build the arguments in a folder -> (args, the file the error must name),
#             what the one line must say)
Case = tuple[Callable[[Path], tuple[list[str], str]], str]


def scene_arg(make: Callable[[Path], Path]) -> Callable[[Path], tuple[list[str], str]]:
    def build(folder: Path) -> tuple[list[str], str]:
        path = make(folder)
        return ["--scene", str(path)], str(path)

    return build


def texture_case(make: Callable[[Path], object]) -> Callable[[Path], tuple[list[str], str]]:
    def build(folder: Path) -> tuple[list[str], str]:
        make(folder / "bad.png")
        return ["--scene", str(scene_with(folder, texture="bad.png"))], "bad.png"

    return build


def heightmap_case(name: str, make: Callable[[Path], object]) -> Callable[..., tuple]:
    def build(folder: Path) -> tuple[list[str], str]:
        make(folder / name)
        return ["--scene", str(scene_with(folder, heightmap=name))], name

    return build


def skybox_case(make: Callable[[Path], object]) -> Callable[[Path], tuple[list[str], str]]:
    def build(folder: Path) -> tuple[list[str], str]:
        return ["--skybox", str(sky_with(folder, make))], "px.png"

    return build


def shaders_case(
    edit: Callable[[Path], object], names: str
) -> Callable[[Path], tuple[list[str], str]]:
    def build(folder: Path) -> tuple[list[str], str]:
        return ["--shaders", str(shaders_with(folder, edit))], names

    return build


CASES: dict[str, Case] = {
    # scene files
    "scene-fifo": (scene_arg(lambda f: fifo(f / "level.toml")), r"not a regular file \(a FIFO\)"),
    "scene-dev-zero": (scene_arg(lambda f: Path("/dev/zero")), r"\(a character device\)"),
    "scene-folder": (scene_arg(lambda f: f), r"not a regular file \(a folder\)"),
    "scene-oversized": (
        scene_arg(lambda f: sparse_file(f / "level.toml", 17 * MiB)),
        r"17 MiB is over the 16 MiB limit",
    ),
    # textures named by a scene
    "texture-12000x12000": (
        texture_case(lambda p: blank_png(p, 12000, 12000)),
        r"texture is 12000x12000, which decodes to .* over the 256 MiB budget",
    ),
    "texture-decompression-bomb": (
        texture_case(lambda p: header_only_png(p, 20000, 15000)),
        r"image too large to decode: 300,000,000 pixels, over the 178,956,970 that Pillow",
    ),
    "texture-truncated": (texture_case(truncated_png), r"not a readable image"),
    "texture-text": (
        texture_case(lambda p: p.write_text("not pixels")),
        r"not a readable image \(not a PNG, JPEG, TGA or BMP file\)",
    ),
    "texture-postscript": (
        texture_case(eps_as_png),
        r"not a readable image \(not a PNG, JPEG, TGA or BMP file\)",
    ),
    "texture-fifo": (texture_case(fifo), r"bad\.png is a FIFO, not a regular file"),
    # --skybox faces
    "skybox-face-12000x12000": (
        skybox_case(lambda p: blank_png(p, 12000, 12000, colour_type=2)),
        r"cube face is 12000x12000, which decodes to",
    ),
    "skybox-face-fifo": (skybox_case(fifo), r"not a regular file \(a FIFO\)"),
    "skybox-face-bomb": (
        skybox_case(lambda p: header_only_png(p, 15000, 15000)),
        r"image too large to decode",
    ),
    "skybox-face-truncated": (skybox_case(truncated_png), r"not a readable image"),
    # heightmaps named by a scene
    "heightmap-raw-50mb": (
        heightmap_case("big.raw", lambda p: sparse_file(p, 50_000_000)),
        r"47\.7 MiB is over the 16\.0 MiB limit for a \.raw heightmap",
    ),
    "heightmap-png-4098": (
        heightmap_case("big.png", lambda p: header_only_png(p, 4098, 4098, colour_type=0)),
        r"heightmap is 4098x4098, larger than the heightmap limit",
    ),
    "heightmap-raw-fifo": (
        heightmap_case("pipe.raw", fifo),
        r"pipe\.raw is a FIFO, not a regular file",
    ),
    # shader sources under --shaders
    "include-parent": (
        shaders_case(include_in_terrain("../secret.glsl"), "terrain.frag"),
        r"terrain\.frag:\d+: #include path '\.\./secret\.glsl' must not climb out",
    ),
    "include-absolute": (
        shaders_case(include_in_terrain("/etc/passwd"), "terrain.frag"),
        r"terrain\.frag:\d+: #include path '/etc/passwd' must be relative",
    ),
    "include-symlink-out": (
        shaders_case(symlinked_include, "terrain.frag"),
        r"terrain\.frag:\d+: .*link\.glsl.*outside the shader roots",
    ),
    "include-3000-deep": (
        shaders_case(deep_include_chain, "terrain.frag"),
        r"d31\.glsl:1: #include nested deeper than 32 files: .*terrain\.frag -> ",
    ),
    "shader-fifo": (
        shaders_case(replace_sky_shader(fifo), "skybox.frag"),
        r"not a regular file \(a FIFO\)",
    ),
    "shader-oversized": (
        shaders_case(replace_sky_shader(lambda p: sparse_file(p, 2 * MiB)), "skybox.frag"),
        r"2 MiB is over the 1 MiB limit for one shader file",
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_hostile_input_is_one_clear_error_in_bounded_time_and_memory(case: str, tmp_path: Path):
    build, message = CASES[case]
    args, names = build(tmp_path)
    result = run_game("render", "--out", str(tmp_path / "out.png"), "--size", "32x18", *args)
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: ") and names in lines[0], lines[0]
    assert re.search(message, lines[0]), lines[0]
    assert not (tmp_path / "out.png").exists()
    assert result.seconds < TIME_LIMIT
    assert result.peak_rss_mb < MEMORY_LIMIT_MB, f"peak RSS {result.peak_rss_mb:.0f} MiB"


def test_a_texture_wider_than_the_driver_allows_is_one_clear_error(ctx, tmp_path: Path):
    """Past GL_MAX_TEXTURE_SIZE (16384 on llvmpipe, 32768 on many GPUs) the texture used to
    draw black with exit status 0; the width comes from this machine's driver."""
    side = ctx.info["GL_MAX_TEXTURE_SIZE"]
    blank_png(tmp_path / "wide.png", side + 1, 1, colour_type=2)
    scene = scene_with(tmp_path, texture="wide.png")
    result = run_game("render", "--out", str(tmp_path / "o.png"), "--scene", str(scene))
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert result.stderr.strip() == (
        f"error: {tmp_path / 'wide.png'}: texture is {side + 1}x1, larger than the driver's "
        f"maximum texture size (GL_MAX_TEXTURE_SIZE) {side}"
    )


def test_a_good_render_stays_within_the_same_bounds(tmp_path: Path):
    """The bounds are those of a normal render (about 215 MiB here), not looser."""
    scene = scene_with(tmp_path)
    result = run_game(
        "render", "--out", str(tmp_path / "ok.png"), "--size", "32x18", "--scene", str(scene)
    )
    assert result.returncode == 0, result.stderr
    assert result.peak_rss_mb < MEMORY_LIMIT_MB


# ---- budgets by work, not by bytes (issue 23 point 5) ---------------------------------
# Small files that asked for minutes and gigabytes (tools/bench_inputs.py has the before
# and after): each is refused from its counts before the work, naming the limit's variable.
# The bound is loose for a shared 2-core machine; on a quiet one each takes about a second.
BUDGET_TIME_LIMIT = 20.0  # seconds; before: 17 s to past 90 s


def model_case(name: str, make: Callable[[Path], object]) -> Callable[..., tuple]:
    def build(folder: Path) -> tuple[list[str], str]:
        make(folder / name)
        return ["--scene", str(scene_with_model(folder, name))], name

    return build


def text_case(field: str, chars: int) -> Callable[[Path], tuple[list[str], str]]:
    def build(folder: Path) -> tuple[list[str], str]:
        return ["--scene", str(scene_with_long_text(folder, field, chars))], "level.toml"

    return build


def size_case(size: str) -> Callable[[Path], tuple[list[str], str]]:
    def build(folder: Path) -> tuple[list[str], str]:
        return ["--scene", str(scene_with(folder)), "--size", size], f"--size {size}"

    return build


BUDGETS: dict[str, Case] = {
    "gltf-10^6-nodes": (
        model_case("many.gltf", lambda p: many_nodes_gltf(p, 10**6)),
        r"its JSON holds more than 250,000 objects .*TARN_LIMIT_MAX_MODEL_OBJECTS raises it",
    ),
    "gltf-100000-node-chain": (
        model_case("chain.gltf", lambda p: node_chain_gltf(p, 100_000)),
        r"its node count is 100,000, over the limit of 8,192 "
        r"\(TARN_LIMIT_MAX_MODEL_NODES raises it\)",
    ),
    "gltf-1000-deep": (
        model_case("deep.gltf", lambda p: node_chain_gltf(p, 1000)),
        r"its node tree's depth at node \d+ is 257 levels, over the limit of 256 "
        r"\(TARN_LIMIT_MAX_MODEL_DEPTH raises it\)",
    ),
    "obj-10^7-faces": (
        model_case("faces.obj", lambda p: many_faces_obj(p, 10**7)),
        r"its index count \(10,000,000 faces of at least 3 corners\) is 30,000,000, over the "
        r"limit of 12,582,912 \(TARN_LIMIT_MAX_MODEL_INDICES raises it\)",
    ),
    "description-15mb": (
        text_case("description", 15_000_000),
        r"level\.toml:3: description: a string is 15,000,000 characters, over the limit of "
        r"4,096 \(TARN_LIMIT_MAX_DESCRIPTION_CHARS raises it\)",
    ),
    "entity-name-10mb": (
        text_case("name", 10_000_000),
        r"name: a string is 10,000,000 characters, over the limit of 256 "
        r"\(TARN_LIMIT_MAX_NAME_CHARS raises it\)",
    ),
    "heightmap-raw-4097": (
        heightmap_case("max.raw", lambda p: sparse_file(p, 4097 * 4097)),
        r"a 4097x4097 heightmap makes 1,409 MiB of vertex and index buffers, over the 512 MiB "
        r"GPU budget for one heightmap \(TARN_LIMIT_HEIGHTMAP_GPU_BYTES raises it\)",
    ),
    "size-8192x8192": (
        size_case("8192x8192"),
        r"--size 8192x8192 is 67,108,864 pixels, over the limit of 8,388,608 "
        r"\(TARN_LIMIT_MAX_RENDER_PIXELS raises it\)",
    ),
}


@pytest.mark.parametrize("case", list(BUDGETS))
def test_work_over_a_budget_is_refused_before_it_starts(case: str, tmp_path: Path):
    build, message = BUDGETS[case]
    args, names = build(tmp_path)
    result = run_game(
        "render",
        "--out",
        str(tmp_path / "out.png"),
        "--size",
        "32x18",
        *args,
        timeout=BUDGET_TIME_LIMIT,
    )
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: ") and names in lines[0], lines[0]
    assert re.search(message, lines[0]), lines[0]
    assert not (tmp_path / "out.png").exists()
    assert result.peak_rss_mb < MEMORY_LIMIT_MB, f"peak RSS {result.peak_rss_mb:.0f} MiB"


def test_a_raised_limit_lets_the_same_work_through(tmp_path: Path, monkeypatch):
    """The variable each message names really raises that limit (a 300-deep chain draws)."""
    node_chain_gltf(tmp_path / "deep.gltf", 300)
    scene = scene_with_model(tmp_path, "deep.gltf")
    monkeypatch.setenv("TARN_LIMIT_MAX_MODEL_DEPTH", "400")
    result = run_game(
        "render", "--out", str(tmp_path / "ok.png"), "--size", "32x18", "--scene", str(scene)
    )
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "ok.png").exists()
