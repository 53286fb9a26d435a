"""glTF skins: joints, inverse bind matrices, and each vertex's JOINTS_0 / WEIGHTS_0.

The engine deforms a skinned mesh on the GPU (``shaders/skinned.vert``) from a palette of
joint matrices computed each frame (:mod:`engine.skinning`); here the file's parts are
read and checked: joint numbers inside the skin, weights normalised to sum to one.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from engine.errors import ResourceError
from engine.resources.models.data import ModelSkin

MAX_JOINTS = 256  # a palette row of 4 texels a joint stays far inside any texture width


class Reader(Protocol):
    def fail(self, message: str) -> ResourceError: ...

    def _item(self, key: str, index: Any, where: str) -> dict[str, Any]: ...

    def _strided(
        self, item: dict[str, Any], what: str, dtype: np.dtype, width: int, count: int
    ) -> np.ndarray: ...


def read_skins(reader: Reader, items: list[Any], node_count: int) -> list[ModelSkin]:
    skins = []
    for index, item in enumerate(items):
        where = f"skin {index}"
        if not isinstance(item, dict) or not isinstance(item.get("joints"), list):
            raise reader.fail(f"{where} has no joints array")
        joints = item["joints"]
        if not joints or len(joints) > MAX_JOINTS:
            raise reader.fail(f"{where} has {len(joints)} joints (1 to {MAX_JOINTS} are drawn)")
        for joint in joints:
            if not isinstance(joint, int) or not 0 <= joint < node_count:
                raise reader.fail(f"{where} names joint node {joint!r}, but there are {node_count}")
        binds = np.tile(np.eye(4), (len(joints), 1, 1))
        if "inverseBindMatrices" in item:
            binds = _matrices(reader, item["inverseBindMatrices"], len(joints), where)
        skins.append(ModelSkin(list(joints), binds, str(item.get("name", ""))))
    return skins


def _matrices(reader: Reader, index: Any, count: int, where: str) -> np.ndarray:
    """(count, 4, 4) float64 matrices of a MAT4 float accessor (stored column-major)."""
    item = reader._item("accessors", index, f"{where}'s inverseBindMatrices")
    if item.get("type") != "MAT4" or item.get("componentType") != 5126:
        raise reader.fail(f"{where}'s inverseBindMatrices are not float MAT4")
    if item.get("count") != count:
        raise reader.fail(f"{where} has {count} joints but {item.get('count')!r} bind matrices")
    raw = reader._strided(item, f"accessor {index}", np.dtype(np.float32), 16, count)
    matrices = raw.astype(np.float64).reshape(count, 4, 4).transpose(0, 2, 1)
    if not np.isfinite(matrices).all():
        raise reader.fail(f"{where}'s inverseBindMatrices are not finite")
    return matrices


def vertex_skin(
    reader: Reader, joints: np.ndarray, weights: np.ndarray, where: str
) -> tuple[np.ndarray, np.ndarray]:
    """(n, 4) float32 joint numbers and weights summing to one (a zero row: joint 0)."""
    if joints.shape[1] != 4 or weights.shape[1] != 4:
        raise reader.fail(f"{where}: JOINTS_0 and WEIGHTS_0 must be VEC4")
    if joints.shape[0] != weights.shape[0]:
        raise reader.fail(f"{where}: JOINTS_0 and WEIGHTS_0 differ in count")
    if joints.size and (joints.min() < 0 or joints.max() >= MAX_JOINTS):
        raise reader.fail(f"{where}: a joint number is outside 0..{MAX_JOINTS - 1}")
    total = weights.sum(axis=1, keepdims=True)
    fixed = np.where(total > 1e-8, weights / np.maximum(total, 1e-8), [[1.0, 0.0, 0.0, 0.0]])
    return joints.astype(np.float32), fixed.astype(np.float32)
