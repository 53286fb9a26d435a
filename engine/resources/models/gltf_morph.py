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


def morphed(
    reader: Reader,
    targets: Any,
    weights: list[float],
    base: dict[str, np.ndarray | None],
    count: int,
    where: str,
) -> dict[str, np.ndarray | None]:
    """``base`` (POSITION, NORMAL, TANGENT arrays) with the weighted targets added."""
    if not isinstance(targets, list) or not all(isinstance(t, dict) for t in targets):
        raise reader.fail(f"{where}'s targets is not an array of objects")
    if weights and len(weights) != len(targets):
        raise reader.fail(f"{where} has {len(targets)} morph targets but {len(weights)} weights")
    out = {
        name: None if array is None else np.array(array, np.float32) for name, array in base.items()
    }
    for number, (target, weight) in enumerate(zip(targets, weights, strict=False)):
        if weight == 0.0:
            continue
        for name, width in MORPHED:
            array = out.get(name)
            if name not in target or array is None:
                continue
            delta = reader.accessor(target[name], f"{where}'s target {number} {name}")
            if delta.shape != (count, width):
                raise reader.fail(
                    f"{where}'s target {number} {name} is {delta.shape}, "
                    f"expected ({count}, {width})"
                )
            array[:, :width] += np.float32(weight) * delta
    return out
