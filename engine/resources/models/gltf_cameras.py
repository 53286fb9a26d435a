"""glTF cameras: a node's perspective (or orthographic) camera, in the engine's terms.

The model system makes each into a :class:`~engine.components.Camera` on its node's
entity, inactive until a game chooses it; :class:`engine.model_cameras.ModelCameraSystem`
keeps it where its node is. An orthographic camera is drawn in perspective (the engine
has none), which the warnings say.
"""

from __future__ import annotations

import math
from typing import Any, Protocol

from engine.errors import ResourceError
from engine.resources.models.data import ModelCamera


class Reader(Protocol):
    def fail(self, message: str) -> ResourceError: ...

    def note(self, message: str) -> None: ...


def read_cameras(reader: Reader, items: list[Any]) -> list[ModelCamera]:
    cameras = []
    for index, item in enumerate(items):
        where = f"camera {index}"
        if not isinstance(item, dict):
            raise reader.fail(f"{where} is not an object")
        kind = item.get("type")
        settings = item.get(kind) if isinstance(kind, str) else None
        if kind not in ("perspective", "orthographic") or not isinstance(settings, dict):
            raise reader.fail(f"{where} has type {kind!r} without its settings")
        near = _positive(reader, settings.get("znear", 0.1), f"{where}'s znear")
        far = _positive(reader, settings.get("zfar", 1000.0 * near), f"{where}'s zfar")
        fov = 45.0
        if kind == "perspective":
            yfov = _positive(reader, settings.get("yfov"), f"{where}'s yfov")
            fov = min(max(math.degrees(yfov), 1.0), 179.0)
        else:
            reader.note("orthographic cameras (made perspective, 45 degrees)")
        name = str(item.get("name", "")) or f"camera{index}"
        cameras.append(ModelCamera(name, fov, near, max(far, near * 1.001)))
    return cameras


def _positive(reader: Reader, value: Any, what: str) -> float:
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not ok or not math.isfinite(value) or value <= 0:
        raise reader.fail(f"{what} is {value!r}; expected a number above 0")
    return float(value)
