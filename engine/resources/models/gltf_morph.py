"""Morph targets at their default weights: a primitive's shape as the file shows it.

A target holds displacements of POSITION, NORMAL and TANGENT; the drawn shape is the
base plus each displacement times its weight (the mesh's ``weights``, zero if absent).
They are applied once, on the CPU, when the file is read: SimpleMorph and
MorphPrimitivesTest are authored to be seen at weights 0.5, not in their base shape.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from engine.errors import ResourceError
from engine.resources.models.data import MorphTargets

MORPHED = (("POSITION", 3), ("NORMAL", 3), ("TANGENT", 3))


class Reader(Protocol):
    def fail(self, message: str) -> ResourceError: ...

    def accessor(self, index: Any, where: str, normalise: bool = True) -> np.ndarray: ...


def default_weights(reader: Reader, mesh: dict[str, Any], where: str) -> list[float]:
    """A mesh's ``weights`` (checked numbers), or [] when it gives none."""
    weights = mesh.get("weights", [])
    if not isinstance(weights, list):
        raise reader.fail(f"{where}'s weights is not an array")
    out = []
    for value in weights:
        if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
            raise reader.fail(f"{where}'s weights hold {value!r}, not a finite number")
        out.append(float(value))
    return out


def target_deltas(
    reader: Reader, targets: Any, count: int, where: str
) -> list[dict[str, np.ndarray]]:
    """Each target's displacements by attribute name, checked against the vertex count."""
    if not isinstance(targets, list) or not all(isinstance(t, dict) for t in targets):
        raise reader.fail(f"{where}'s targets is not an array of objects")
    out: list[dict[str, np.ndarray]] = []
    for number, target in enumerate(targets):
        deltas: dict[str, np.ndarray] = {}
        for name, width in MORPHED:
            if name not in target:
                continue
            delta = reader.accessor(target[name], f"{where}'s target {number} {name}")
            if delta.shape != (count, width):
                raise reader.fail(
                    f"{where}'s target {number} {name} is {delta.shape}, "
                    f"expected ({count}, {width})"
                )
            deltas[name] = delta
        out.append(deltas)
    return out


def morphed(
    reader: Reader,
    deltas: list[dict[str, np.ndarray]],
    weights: list[float],
    base: dict[str, np.ndarray | None],
    where: str,
) -> dict[str, np.ndarray | None]:
    """``base`` (POSITION, NORMAL, TANGENT arrays) with the weighted targets added."""
    if weights and len(weights) != len(deltas):
        raise reader.fail(f"{where} has {len(deltas)} morph targets but {len(weights)} weights")
    out = {k: None if array is None else np.array(array, np.float32) for k, array in base.items()}
    for target, weight in zip(deltas, weights, strict=False):
        if weight == 0.0:
            continue
        for name, delta in target.items():
            array = out.get(name)
            if array is not None:
                array[:, : delta.shape[1]] += np.float32(weight) * delta
    return out


def morph_targets(
    deltas: list[dict[str, np.ndarray]],
    rest_positions: np.ndarray,
    rest_normals: np.ndarray,
    corners: np.ndarray | None,
) -> MorphTargets:
    """The targets in the drawn vertex order (``corners``: the source vertex of each)."""
    pick: Any = slice(None) if corners is None else corners

    def stacked(name: str) -> np.ndarray:
        zero = np.zeros_like(rest_positions)
        return np.stack([d.get(name, zero)[:, :3] for d in deltas]).astype(np.float32)[:, pick]

    has_normals = any("NORMAL" in d for d in deltas) and corners is None
    return MorphTargets(
        np.asarray(rest_positions, np.float32)[pick],
        np.asarray(rest_normals, np.float32),
        stacked("POSITION"),
        stacked("NORMAL") if has_normals else None,
    )
