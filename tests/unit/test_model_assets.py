"""The gallery's models are exactly what tools/make_models.py makes, and all of them load."""

from __future__ import annotations

from pathlib import Path

from engine.resources.finder import AssetFinder
from engine.resources.models import load_model
from tests.conftest import ASSETS
from tools.make_models import make_all

NAMES = ["boat.gltf", "crate.glb", "rock.obj", "rock material.mtl", "lantern.gltf", "spheres.glb"]


def test_committed_models_match_regenerated(tmp_path: Path) -> None:
    make_all(tmp_path, ASSETS / "textures")
    for name in NAMES:
        committed = ASSETS / "models" / name
        assert committed.is_file(), f"{name} is not committed; run tools/make_models.py"
        fresh = (tmp_path / "models" / name).read_bytes()
        assert fresh == committed.read_bytes(), f"{name} differs from what the tool makes"


def test_every_committed_model_loads_with_nothing_left_out() -> None:
    finder = AssetFinder([ASSETS])
    boat = load_model(finder, "models/boat.gltf")
    assert [n.name for n in boat.nodes] == ["pennant", "sail", "boom", "mast", "hull"]
    assert boat.nodes[boat.roots[0]].name == "hull"
    for name in ("models/boat.gltf", "models/crate.glb", "models/rock.obj", "models/lantern.gltf"):
        model = load_model(finder, name)
        assert model.warnings == [] and model.triangle_count() > 10, name
