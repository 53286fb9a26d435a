"""A plugin's pass that raises costs that pass, never the frame, and says which it was.

In a frame, a pass from outside the engine whose ``prepare`` or ``render`` raises is
switched off with one log line and a banner line naming it and its plugin, and every
other pass still draws; switched on again, it is tried again and its line goes once it
draws. A still (``render``) instead fails with that one line. A plugin that calls
``sys.exit(0)`` at import is a broken plugin: ``render`` draws without it.
"""

from __future__ import annotations

import logging
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from engine.components import Camera, Name, ReloadErrors, Skybox
from engine.errors import PipelineError
from engine.render.pass_base import RenderPass
from engine.render.passes.skybox import SkyboxPass
from engine.render.pipeline import BANNER_ENTITY, Pipeline
from engine.render.target import OffscreenTarget
from engine.renderer import Renderer
from engine.resources.finder import AssetFinder
from engine.resources.manager import ResourceManager
from engine.world import World
from tests.conftest import ASSETS, REPO, SHADERS
from tests.support.plugin_site import exploding_pass_plugin as boom_plugin

SIZE = (64, 36)


class Exploding(RenderPass):
    """A pass made in code (as a game's own may be): raises while ``broken`` is set."""

    name = "exploding"
    broken: str | None = "render"  # or "prepare", or None: it draws (nothing)

    def __init__(self) -> None:
        super().__init__()
        self.calls = 0

    def prepare(self, frame) -> None:
        if self.broken == "prepare":
            raise RuntimeError("prepare exploded")

    def render(self, frame) -> None:
        self.calls += 1
        if self.broken == "render":
            raise RuntimeError("pass exploded")


def sky_world() -> World:
    world = World()
    world.create_entity(Name("camera"), Camera())
    world.create_entity(Name("sky"), Skybox(cubemap="cubemaps/sky"))
    return world


def banner(world: World) -> list[str]:
    return [
        m
        for _, (n, e) in world.query(Name, ReloadErrors)
        if n.value == BANNER_ENTITY
        for m in e.messages
    ]


@pytest.mark.parametrize("where", ["render", "prepare"])
def test_a_pass_that_raises_is_switched_off_and_the_frame_goes_on(
    ctx, caplog: pytest.LogCaptureFixture, where: str
):
    world = sky_world()
    resources = ResourceManager(ctx, AssetFinder([ASSETS]), [SHADERS])
    exploding = Exploding()
    exploding.broken = where
    pipeline = Pipeline([SkyboxPass(), exploding])
    renderer = Renderer(ctx, resources, pipeline)
    target = OffscreenTarget(ctx, SIZE)
    try:
        with caplog.at_level(logging.INFO):
            for _ in range(3):
                renderer.draw(world, target.framebuffer, SIZE, 0.0)
        sky = np.asarray(target.read_image().convert("RGB"))
        assert sky.std() > 2 or sky.mean() > 20, "the sky is still drawn"
        assert not exploding.enabled
        expected = (
            f"render pass 'exploding' (module {__name__}) failed and is switched off: "
            f"RuntimeError: {where if where == 'prepare' else 'pass'} exploded"
        )
        assert pipeline.failed == {"exploding": expected}
        assert banner(world) == [expected]
        errors = [r.getMessage() for r in caplog.records if r.levelno >= logging.ERROR]
        assert errors == [expected], "said once, not every frame"
        assert exploding.calls == (1 if where == "render" else 0)

        exploding.broken = None  # fixed; its number key switches it on again
        pipeline.set_enabled("exploding", True)
        with caplog.at_level(logging.INFO):
            renderer.draw(world, target.framebuffer, SIZE, 0.0)
        assert pipeline.failed == {} and banner(world) == []
        assert any("render pass 'exploding' works again" in r.getMessage() for r in caplog.records)
    finally:
        target.release()
        renderer.release()
        resources.close()
        world.delete()


def test_the_engine_s_own_passes_still_raise(ctx):
    """A built-in pass's failure is the engine's to handle (a missing asset, say): it is
    not silently switched off."""

    class Broken(SkyboxPass):
        def render(self, frame) -> None:
            raise RuntimeError("an engine bug")

    Broken.__module__ = "engine.render.passes.skybox"
    world = sky_world()
    resources = ResourceManager(ctx, AssetFinder([ASSETS]), [SHADERS])
    renderer = Renderer(ctx, resources, Pipeline([Broken()]))
    target = OffscreenTarget(ctx, SIZE)
    try:
        with pytest.raises(RuntimeError, match="an engine bug"):
            renderer.draw(world, target.framebuffer, SIZE, 0.0)
    finally:
        target.release()
        renderer.release()
        resources.close()
        world.delete()


def test_a_still_fails_naming_the_pass(ctx):
    world = sky_world()
    resources = ResourceManager(ctx, AssetFinder([ASSETS]), [SHADERS])
    pipeline = Pipeline([SkyboxPass(), Exploding()])
    pipeline.contain_failures = False
    renderer = Renderer(ctx, resources, pipeline)
    target = OffscreenTarget(ctx, SIZE)
    try:
        with pytest.raises(PipelineError) as caught:
            renderer.draw(world, target.framebuffer, SIZE, 0.0)
        assert str(caught.value) == (
            f"render pass 'exploding' (module {__name__}) failed: RuntimeError: pass exploded"
        )
    finally:
        target.release()
        renderer.release()
        resources.close()
        world.delete()


# ---- through the command line, with the pass in an installed plugin ---------------------


def run_game(site: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(site), str(REPO)]))
    return subprocess.run(
        [sys.executable, "-m", "game", *args],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )


def test_render_names_the_pass_and_its_plugin(tmp_path: Path):
    plugin, name, scene = boom_plugin(tmp_path / "site")
    out = tmp_path / "out.png"
    result = run_game(tmp_path / "site", "render", "--scene", str(scene), "--out", str(out))
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr
    assert result.stderr.strip() == (
        f"error: render pass {name!r} (plugin {plugin}) failed: RuntimeError: pass exploded"
    )
    assert not out.exists()


def test_a_plugin_that_exits_at_import_is_left_out_of_render(tmp_path: Path):
    site = tmp_path / "site"
    plugin, _, _ = boom_plugin(site, prefix="import sys\nsys.exit(0)\n")
    out = tmp_path / "out.png"
    result = run_game(site, "render", "--size", "64x36", "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert out.is_file(), "the picture is drawn without the plugin"
    assert "Traceback" not in result.stderr
    warned = [line for line in result.stderr.splitlines() if plugin in line]
    assert len(warned) == 1 and "its import called sys.exit(0)" in warned[0], result.stderr
