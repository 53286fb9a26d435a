"""Skinning matches the glTF specification: joint matrices and skinned positions of
CesiumMan at several times equal a reference computed here, independently, straight from
the file's JSON and accessors (numpy, no engine reader)."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pytest

from engine.animation import AnimationSystem
from engine.clock import SceneClock
from engine.components import Animation, Model, Transform
from engine.model_system import ModelSystem
from engine.skinning import SkinSystem, palette_key
from engine.world import World
from tests.gl.corpus import CORPUS
from tests.unit.test_hierarchy import CpuModels

MAN = "khronos/CesiumMan/glTF-Binary/CesiumMan.glb"
TYPES = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}
DTYPES = {5121: np.uint8, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}


class Reference:
    """CesiumMan read the plain way: the JSON chunk, the BIN chunk, accessors by hand."""

    def __init__(self, path: Path) -> None:
        data = path.read_bytes()
        size = struct.unpack_from("<I", data, 12)[0]
        self.doc = json.loads(data[20 : 20 + size])
        self.bin = data[20 + size + 8 :]

    def accessor(self, index: int) -> np.ndarray:
        a = self.doc["accessors"][index]
        view = self.doc["bufferViews"][a["bufferView"]]
        dtype = np.dtype(DTYPES[a["componentType"]])
        width = TYPES[a["type"]]
        start = view.get("byteOffset", 0) + a.get("byteOffset", 0)
        stride = view.get("byteStride", dtype.itemsize * width)
        rows = [
            np.frombuffer(self.bin, dtype, width, start + i * stride) for i in range(a["count"])
        ]
        return np.array(rows, dtype=np.float64)

    def local(self, node: dict, t: float) -> np.ndarray:
        trs = {
            "translation": np.array(node.get("translation", [0, 0, 0]), float),
            "rotation": np.array(node.get("rotation", [0, 0, 0, 1]), float),
            "scale": np.array(node.get("scale", [1, 1, 1]), float),
        }
        trs.update(self.animated.get(id(node), {}))
        x, y, z, w = trs["rotation"] / np.linalg.norm(trs["rotation"])
        rotation = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
            ]
        )
        m = np.eye(4)
        m[:3, :3] = rotation * trs["scale"]
        m[:3, 3] = trs["translation"]
        if "matrix" in node:
            m = np.array(node["matrix"], float).reshape(4, 4).T
        return m

    def pose(self, t: float) -> None:
        """Sample the first clip (all LINEAR) at ``t``: lerp, and slerp for rotations."""
        self.animated: dict[int, dict[str, np.ndarray]] = {}
        clip = self.doc["animations"][0]
        for channel in clip["channels"]:
            sampler = clip["samplers"][channel["sampler"]]
            times = self.accessor(sampler["input"]).ravel()
            values = self.accessor(sampler["output"])
            k = int(np.clip(np.searchsorted(times, t) - 1, 0, len(times) - 2))
            s = float(np.clip((t - times[k]) / (times[k + 1] - times[k]), 0, 1))
            a, b = values[k], values[k + 1]
            if channel["target"]["path"] == "rotation":
                if a @ b < 0:
                    b = -b
                angle = np.arccos(np.clip(a @ b, -1, 1))
                value = (
                    a
                    if angle < 1e-9
                    else (np.sin((1 - s) * angle) * a + np.sin(s * angle) * b) / np.sin(angle)
                )
            else:
                value = a + s * (b - a)
            node = self.doc["nodes"][channel["target"]["node"]]
            self.animated.setdefault(id(node), {})[channel["target"]["path"]] = value

    def globals(self, t: float) -> dict[int, np.ndarray]:
        self.pose(t)
        out: dict[int, np.ndarray] = {}

        def walk(index: int, parent: np.ndarray) -> None:
            node = self.doc["nodes"][index]
            out[index] = parent @ self.local(node, t)
            for child in node.get("children", []):
                walk(child, out[index])

        for root in self.doc["scenes"][self.doc.get("scene", 0)]["nodes"]:
            walk(root, np.eye(4))
        return out

    def joints(self, t: float) -> tuple[int, np.ndarray]:
        """(the skinned node, its joint matrices) at time ``t``."""
        world = self.globals(t)
        node = next(i for i, n in enumerate(self.doc["nodes"]) if "skin" in n)
        skin = self.doc["skins"][self.doc["nodes"][node]["skin"]]
        binds = self.accessor(skin["inverseBindMatrices"]).reshape(-1, 4, 4).transpose(0, 2, 1)
        inverse = np.linalg.inv(world[node])
        pairs = zip(skin["joints"], binds, strict=True)
        return node, np.array([inverse @ world[j] @ b for j, b in pairs])

    def skinned_positions(self, t: float) -> np.ndarray:
        _, matrices = self.joints(t)
        attributes = self.doc["meshes"][0]["primitives"][0]["attributes"]
        positions = self.accessor(attributes["POSITION"])
        joints = self.accessor(attributes["JOINTS_0"]).astype(int)
        weights = self.accessor(attributes["WEIGHTS_0"])
        blended = np.einsum("vk,vkij->vij", weights, matrices[joints])
        return np.einsum("vij,vj->vi", blended[:, :3, :3], positions) + blended[:, :3, 3]


class PaletteModels(CpuModels):
    """A CPU resource manager that keeps the joint palettes written to it."""

    def __init__(self, root: Path) -> None:
        super().__init__(root)
        self.palettes: dict[str, np.ndarray] = {}

    def joint_palette(self, key: str, rows: np.ndarray) -> None:
        self.palettes[key] = np.array(rows, dtype=np.float64)

    def release_palette(self, key: str) -> None:
        self.palettes.pop(key, None)


@pytest.fixture(scope="module")
def reference() -> Reference:
    return Reference(CORPUS / MAN)


@pytest.mark.parametrize("t", [0.0, 0.37, 1.0, 1.6])
def test_joint_matrices_and_skinned_positions_equal_the_specs(
    world: World, reference: Reference, t: float
):
    models = PaletteModels(CORPUS)
    spawner = ModelSystem(world, lambda: models)
    owner = world.create_entity(Transform((5, 0, 0)), Model(MAN), Animation())
    spawner.process()
    AnimationSystem(world, lambda: models, spawner).process(SceneClock(time=t))  # type: ignore[arg-type]
    SkinSystem(world, lambda: models, spawner).process()  # type: ignore[arg-type]
    node, expected = reference.joints(t)
    rows = models.palettes[palette_key(owner, node)]
    scale = np.abs(expected[:, :3, :]).max()
    assert np.abs(rows - expected[:, :3, :]).max() < 1e-4 * scale

    mesh = models.model(MAN).primitives[0].mesh
    blended = np.einsum("vk,vkij->vij", mesh.weights, rows[mesh.joints.astype(int)])
    ours = np.einsum("vij,vj->vi", blended[:, :, :3], mesh.positions) + blended[:, :, 3]
    theirs = reference.skinned_positions(t)
    size = np.ptp(theirs, axis=0).max()
    assert np.abs(ours - theirs).max() < 1e-4 * size
