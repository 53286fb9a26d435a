"""Reference stills of every built-in pass, the gallery and each overlay, and proof that
their tolerance sees what a user sees: a flat normal map on the terrain or the water fails.
"""

from __future__ import annotations

import dataclasses
import tomllib
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from engine.components import Material, Terrain, Water
from engine.render.pass_base import is_overlay
from engine.render.pipeline import discover_passes
from engine.world import World
from game.still import DEFAULT_SCENE, render_still
from tests.support import references


def reference(case: str) -> np.ndarray:
    return np.asarray(Image.open(references.REFERENCE_DIR / f"{case}.png").convert("RGB"))


@pytest.mark.parametrize("case", references.all_cases())
def test_every_case_matches_its_reference_still(case: str) -> None:
    got = np.asarray(render_still(references.options(case)))
    comparison = references.compare(got, reference(case))
    assert comparison.matches, (
        f"{case}: {comparison.describe()}; if the change is intended, run "
        f"tools/update_references.py --only {case} and look at the new image"
    )


def scene_passes(scene: Path | None) -> list[str]:
    data = tomllib.loads((scene or DEFAULT_SCENE).read_text())
    return list(data["scene"]["passes"])


def test_every_built_in_pass_has_a_reference_that_draws_it() -> None:
    built_in = {n for n, cls in discover_passes().items() if cls.__module__.startswith("engine.")}
    drawn: set[str] = set()
    for name, case in references.CASES.items():
        drawn.update(case.passes if case.passes is not None else scene_passes(case.scene))
        if case.debug_view == "light_radii":
            drawn.add("light_radii")
        if case.debug_view == "colliders":
            drawn.add("collider_wireframes")
        if case.overlays is not None:
            drawn.add(name)  # an overlay's case is named after the pass that draws it
    overlays = {n for n in built_in if is_overlay(discover_passes()[n])}
    assert overlays <= set(references.CASES), overlays - set(references.CASES)
    assert built_in <= drawn, built_in - drawn


# ---- the tolerance fails when the bump mapping goes ----------------------------------


def flat_normal_root(tmp_path: Path) -> Path:
    """An asset root holding a normal map that says every surface is flat."""
    root = tmp_path / "flat-assets"
    (root / "textures").mkdir(parents=True)
    Image.new("RGB", (64, 64), (128, 128, 255)).save(root / "textures" / "flat_normal.png")
    return root


def without_bumps(kind: type, then: Callable[[World], None] | None) -> Callable[[World], None]:
    """An edit giving every ``kind`` entity's material the flat normal map."""

    def edit(world: World) -> None:
        if then is not None:
            then(world)
        for _, (material, _marker) in world.query(Material, kind):
            assert "u_bump" in material.textures
            material.textures["u_bump"] = "textures/flat_normal.png"

    return edit


@pytest.mark.parametrize(
    ("case", "kind"),
    [
        ("terrain", Terrain),
        ("full", Terrain),
        ("water", Water),
        ("full", Water),
        # Not full_features: at this camera its lakes are a few pixels tall, mirroring
        # hills that the ripples move less than any tolerance (mean difference 0.12).
    ],
)
def test_a_flat_normal_map_fails_the_reference(tmp_path: Path, case: str, kind: type) -> None:
    options = references.options(case)
    flat = dataclasses.replace(
        options,
        asset_roots=(*options.asset_roots, flat_normal_root(tmp_path)),
        edit=without_bumps(kind, options.edit),
    )
    got = np.asarray(render_still(flat))
    comparison = references.compare(got, reference(case))
    assert not comparison.matches, f"{case} without {kind.__name__} bumps: {comparison.describe()}"


@pytest.mark.parametrize("case", ["terrain", "water", "full"])
def test_a_render_with_4x_msaa_still_matches(case: str) -> None:
    """Every edge changes, as on a driver that rounds coverage its own way: still a match."""
    got = np.asarray(render_still(dataclasses.replace(references.options(case), msaa=4)))
    comparison = references.compare(got, reference(case))
    assert comparison.matches, f"{case} at 4x MSAA: {comparison.describe()}"


def test_the_same_render_matches_and_a_changed_one_does_not() -> None:
    image = reference("gallery")
    assert references.compare(image, image).matches
    assert references.compare(image, image).tile_correlation == pytest.approx(1.0)
    darker = (image.astype(np.int16) - 6).clip(0, 255).astype(np.uint8)
    assert not references.compare(darker, image).matches  # the mean moved by ~6
    blurred = np.asarray(Image.fromarray(image).resize((80, 45)).resize((320, 180)))
    assert not references.compare(blurred, image).matches  # the detail went
    flat = np.full_like(image, 90)
    assert references.compare(flat, flat).matches
    assert not references.compare(flat, image).matches
    with pytest.raises(ValueError, match="reference"):
        references.compare(image[:10], image)


def test_the_overlays_draw_over_the_frame_only_where_they_are() -> None:
    """Each overlay's still is the demo's frame outside the overlay's box."""
    plain = dataclasses.replace(
        references.options("help_overlay"), overlays=False, edit=references.features_off
    )
    frame = np.asarray(render_still(plain)).astype(np.int16)
    for case in ("help_overlay", "stats_overlay", "error_banner"):
        changed = np.abs(reference(case).astype(np.int16) - frame).max(axis=-1) > 2
        assert 0.05 < changed.mean() < 0.85, (case, changed.mean())
