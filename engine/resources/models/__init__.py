"""Model files (glTF 2.0, Wavefront OBJ) read into :class:`ModelData`.

*What* to load is an asset key (``models/boat.glb``); *how* is chosen here by the file's
suffix from :data:`READERS`; *where* is the asset finder, which keeps every path inside
the asset roots. Readers are pure: bytes in, CPU data out, no GL.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from engine.errors import ResourceError
from engine.resources.finder import AssetFinder
from engine.resources.input_policy import InputLimits
from engine.resources.models.data import (
    EMBEDDED_IMAGE,
    ModelData,
    ModelImage,
    ModelMaterial,
    ModelNode,
    ModelPrimitive,
    embedded_image_key,
    split_embedded_key,
)
from engine.resources.models.files import read_model_file
from engine.resources.models.gltf import load_gltf
from engine.resources.models.obj import load_obj

# (finder, asset name, path, bytes, limits) -> the model; limits None: the defaults.
Reader = Callable[[AssetFinder, str, Path, bytes, InputLimits | None], ModelData]

READERS: dict[str, Reader] = {".gltf": load_gltf, ".glb": load_gltf, ".obj": load_obj}
MODEL_SUFFIXES = tuple(READERS)

__all__ = [
    "EMBEDDED_IMAGE",
    "MODEL_SUFFIXES",
    "READERS",
    "ModelData",
    "ModelImage",
    "ModelMaterial",
    "ModelNode",
    "ModelPrimitive",
    "embedded_image_key",
    "load_model",
    "split_embedded_key",
]


def load_model(finder: AssetFinder, name: str, limits: InputLimits | None = None) -> ModelData:
    """Find and read the model ``name``; any problem is one ResourceError naming the file.

    ``limits`` bound the work its counts ask for (nodes, depth, vertices, indices).
    """
    suffix = Path(name).suffix.lower()
    reader = READERS.get(suffix)
    if reader is None:
        known = ", ".join(MODEL_SUFFIXES)
        raise ResourceError(f"model {name!r}: unknown model format {suffix!r} (known: {known})")
    path = finder.find(name)
    if not path.is_file():
        raise ResourceError(f"model {name!r}: {path} is a folder, not a file")
    data = read_model_file(path)
    try:
        return reader(finder, name, path, data, limits)
    except ResourceError:
        raise
    except (RecursionError, MemoryError) as exc:
        raise ResourceError(f"{path}: too large or too deeply nested to read ({exc!r})") from None
    except (ValueError, TypeError, KeyError, IndexError, OverflowError) as exc:
        # A shape no check foresaw: still this file's problem, named, never a traceback.
        raise ResourceError(f"{path}: malformed model ({type(exc).__name__}: {exc})") from None
