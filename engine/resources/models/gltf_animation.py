"""glTF animation clips read into :class:`ModelAnimation`: node TRS channels.

Key times and values are checked when the file is read (times non-decreasing and
finite, as many values as the interpolation needs), so playing a clip never fails.
Morph weight channels hold one value a target a key (:class:`~engine.components.MorphWeights`
carries them to the morph system).
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from engine.errors import ResourceError
from engine.resources.models.data import AnimationChannel, ModelAnimation

WIDTHS = {"translation": 3, "rotation": 4, "scale": 3}
INTERPOLATIONS = ("STEP", "LINEAR", "CUBICSPLINE")


class Reader(Protocol):
    def fail(self, message: str) -> ResourceError: ...

    def note(self, message: str) -> None: ...

    def accessor(self, index: Any, where: str, normalise: bool = True) -> np.ndarray: ...


def read_animations(reader: Reader, items: list[Any], node_count: int) -> list[ModelAnimation]:
    """Every clip of the file, in order (a clip with no usable channel is kept, empty)."""
    clips = []
    for index, item in enumerate(items):
        where = f"animation {index}"
        if not isinstance(item, dict):
            raise reader.fail(f"{where} is not an object")
        clip = ModelAnimation(str(item.get("name", "")) or f"animation{index}")
        samplers = item.get("samplers", [])
        channels = item.get("channels", [])
        if not isinstance(samplers, list) or not isinstance(channels, list):
            raise reader.fail(f"{where}'s samplers and channels must be arrays")
        for c, channel in enumerate(channels):
            read = _channel(reader, channel, samplers, node_count, f"{where} channel {c}")
            if read is not None:
                clip.channels.append(read)
        clips.append(clip)
    return clips


def _channel(
    reader: Reader, channel: Any, samplers: list[Any], node_count: int, where: str
) -> AnimationChannel | None:
    if not isinstance(channel, dict) or not isinstance(channel.get("target"), dict):
        raise reader.fail(f"{where} has no target")
    target = channel["target"]
    node, path = target.get("node"), target.get("path")
    if node is None:
        return None  # an extension's target (KHR_animation_pointer): not ours
    if not isinstance(node, int) or not 0 <= node < node_count:
        raise reader.fail(f"{where} targets node {node!r}, but the file has {node_count}")
    if path not in WIDTHS and path != "weights":
        raise reader.fail(f"{where} animates {path!r} (translation, rotation, scale, weights)")
    index = channel.get("sampler")
    if not isinstance(index, int) or not 0 <= index < len(samplers):
        raise reader.fail(f"{where} names sampler {index!r}, but there are {len(samplers)}")
    sampler = samplers[index]
    if not isinstance(sampler, dict):
        raise reader.fail(f"{where}'s sampler is not an object")
    interpolation = sampler.get("interpolation", "LINEAR")
    if interpolation not in INTERPOLATIONS:
        raise reader.fail(f"{where}'s interpolation {interpolation!r} is not one glTF defines")
    times = reader.accessor(sampler.get("input"), f"{where}'s input")
    values = reader.accessor(sampler.get("output"), f"{where}'s output")
    if times.shape[1] != 1 or not times.size:
        raise reader.fail(f"{where}'s input is not a list of times")
    times = times.reshape(-1).astype(np.float64)
    if not np.isfinite(times).all() or (np.diff(times) < 0).any():
        raise reader.fail(f"{where}'s key times are not finite and non-decreasing")
    per_key = 3 if interpolation == "CUBICSPLINE" else 1
    if path == "weights":  # scalars: one a morph target a key (three for cubic keys)
        if values.shape[1] != 1 or values.shape[0] % (per_key * times.size):
            raise reader.fail(f"{where}'s weights do not divide among its {times.size} keys")
        values = values.reshape(per_key * times.size, -1)
    width = WIDTHS[path] if path in WIDTHS else int(values.shape[1])
    if values.shape[1] != width:
        raise reader.fail(f"{where}'s {path} values are {values.shape[1]} wide, not {width}")
    if values.shape[0] != per_key * times.size:
        raise reader.fail(
            f"{where}: {times.size} key times need {per_key * times.size} values "
            f"({interpolation}), found {values.shape[0]}"
        )
    shaped = values.astype(np.float64)
    if per_key == 3:
        shaped = shaped.reshape(times.size, 3, width)
    return AnimationChannel(node, path, times, shaped, interpolation)
