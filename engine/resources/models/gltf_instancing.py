"""EXT_mesh_gpu_instancing: a node's mesh drawn at many transforms.

Each instance becomes one entity under the node (the model system makes them), so the
lit pass batches them as it batches any entities sharing a mesh and a material: one
instanced draw for the whole grid, its per-instance matrices in the pass's buffer.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from engine.errors import ResourceError
from engine.resources.models.rotations import quaternions_to_euler

EXTENSION = "EXT_mesh_gpu_instancing"


class Reader(Protocol):
    def fail(self, message: str) -> ResourceError: ...

    def accessor(self, index: Any, where: str, normalise: bool = True) -> np.ndarray: ...


def node_instances(reader: Reader, item: dict[str, Any], where: str) -> np.ndarray | None:
    """(n, 9) position, Euler degrees, scale of each instance; None if the node has none."""
    extension = (item.get("extensions") or {}).get(EXTENSION)
    if extension is None:
        return None
    attributes = extension.get("attributes") if isinstance(extension, dict) else None
    if not isinstance(attributes, dict) or not attributes:
        raise reader.fail(f"{where}'s {EXTENSION} has no attributes")
    found: dict[str, np.ndarray] = {}
    for name, width in (("TRANSLATION", 3), ("ROTATION", 4), ("SCALE", 3)):
        if name in attributes:
            values = reader.accessor(attributes[name], f"{where}'s {EXTENSION} {name}")
            if values.shape[1] != width:
                raise reader.fail(f"{where}'s {EXTENSION} {name} is not VEC{width}")
            found[name] = values
    counts = {values.shape[0] for values in found.values()}
    if len(counts) != 1:
        raise reader.fail(f"{where}'s {EXTENSION} attributes differ in count: {sorted(counts)}")
    (count,) = counts
    out = np.zeros((count, 9), dtype=np.float64)
    out[:, 6:] = 1.0
    if "TRANSLATION" in found:
        out[:, :3] = found["TRANSLATION"]
    if "ROTATION" in found:
        out[:, 3:6] = quaternions_to_euler(found["ROTATION"])
    if "SCALE" in found:
        out[:, 6:] = found["SCALE"]
    return out
