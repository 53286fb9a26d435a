"""How a glTF material uses a texture: the image, its sampler, its UV set and transform.

Kept apart from the reader's container and accessor code: a ``textureInfo`` names a
texture (an image and a sampler), a ``texCoord`` set, and optionally a
``KHR_texture_transform`` (offset, rotation, scale, its own texCoord). The engine flips
``v`` (glTF's runs down the image), so a transform made for glTF's UVs is conjugated by
that flip to act on the engine's.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from engine.errors import ResourceError
from engine.render.samplers import sampler_spec

WRAP = {33071: "clamp", 33648: "mirror", 10497: "repeat"}
FILTER = {
    9728: "nearest",
    9729: "linear",
    9984: "nearest_mipmap_nearest",
    9985: "linear_mipmap_nearest",
    9986: "nearest_mipmap_linear",
    9987: "linear_mipmap_linear",
}
DEFAULT_SAMPLER = sampler_spec("repeat", "repeat", "linear_mipmap_linear", "linear")
# glTF v down -> engine v up, and back: the same matrix both ways.
FLIP_V = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 1.0], [0.0, 0.0, 1.0]])

Fail = Callable[[str], ResourceError]


@dataclass
class TextureUse:
    """One use of a texture by a material slot."""

    key: str  # the texture key (asset path or embedded image key)
    sampler: str  # a sampler spec (engine.render.samplers)
    texcoord: int = 0  # which UV set: 0 or 1
    transform: np.ndarray | None = None  # 3x3, on the engine's UVs; None: identity


def sampler_of(doc: dict[str, Any], texture: dict[str, Any], fail: Fail) -> str:
    """The sampler spec a texture names (glTF's defaults: repeat, trilinear)."""
    index = texture.get("sampler")
    if index is None:
        return DEFAULT_SAMPLER
    samplers = doc.get("samplers", [])
    if (
        not isinstance(index, int)
        or not isinstance(samplers, list)
        or not 0 <= index < len(samplers)
    ):
        raise fail(f"a texture names sampler {index!r}, but the file has {len(samplers)}")
    sampler = samplers[index]
    if not isinstance(sampler, dict):
        raise fail(f"sampler {index} is not an object")
    words = []
    for key, table, default in (
        ("wrapS", WRAP, "repeat"),
        ("wrapT", WRAP, "repeat"),
        ("minFilter", FILTER, "linear_mipmap_linear"),
        ("magFilter", FILTER, "linear"),
    ):
        value = sampler.get(key)
        if value is None:
            words.append(default)
        elif value in table:
            words.append(table[value])
        else:
            raise fail(f"sampler {index}'s {key} is {value!r}, not one glTF defines")
    if words[3] not in ("nearest", "linear"):
        raise fail(f"sampler {index}'s magFilter is {words[3]}; only nearest or linear")
    return sampler_spec(*words)


def texture_transform(info: dict[str, Any], fail: Fail) -> tuple[np.ndarray | None, int | None]:
    """``(matrix on the engine's UVs, texCoord override)`` of a KHR_texture_transform."""
    extension = (info.get("extensions") or {}).get("KHR_texture_transform")
    if extension is None:
        return None, None
    if not isinstance(extension, dict):
        raise fail("a KHR_texture_transform that is not an object")
    offset = _floats(extension.get("offset", [0.0, 0.0]), 2, fail)
    scale = _floats(extension.get("scale", [1.0, 1.0]), 2, fail)
    (rotation,) = _floats([extension.get("rotation", 0.0)], 1, fail)
    cos, sin = np.cos(rotation), np.sin(rotation)
    # T * R * S on glTF's UVs; R as three.js and the sample screenshots turn it.
    translate = np.array([[1.0, 0.0, offset[0]], [0.0, 1.0, offset[1]], [0.0, 0.0, 1.0]])
    rotate = np.array([[cos, sin, 0.0], [-sin, cos, 0.0], [0.0, 0.0, 1.0]])
    stretch = np.diag([scale[0], scale[1], 1.0])
    matrix = FLIP_V @ translate @ rotate @ stretch @ FLIP_V
    texcoord = extension.get("texCoord")
    if texcoord is not None and texcoord not in (0, 1):
        raise fail(f"a KHR_texture_transform's texCoord {texcoord!r} (0 or 1 are read)")
    return matrix, texcoord


def uv_matrix4(matrix: np.ndarray | None) -> np.ndarray:
    """The 4x4 form the shaders' ``u_texture_matrix`` takes (u, v, 0, 1)."""
    out = np.eye(4, dtype=np.float32)
    if matrix is not None:
        out[:2, :2] = matrix[:2, :2]
        out[:2, 3] = matrix[:2, 2]
    return out


def _floats(value: Any, size: int, fail: Fail) -> list[float]:
    if not isinstance(value, list) or len(value) != size:
        raise fail(f"a KHR_texture_transform field is {value!r}, expected {size} numbers")
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v):
            raise fail(f"a KHR_texture_transform field holds {v!r}, not a finite number")
        out.append(float(v))
    return out
