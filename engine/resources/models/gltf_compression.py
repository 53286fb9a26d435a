"""Compressed glTF geometry: EXT_meshopt_compression buffer views, KHR_draco primitives.

The decoders are optional packages (``pip install meshoptimizer DracoPy``, the
``compression`` extra). Without one, a file that needs it is one error naming the
extension and the package; a file that only *uses* it (with an uncompressed fallback)
loads from the fallback. Decoded sizes are checked against the file's counts before any
decoder runs, so a lying header cannot ask for unbounded memory.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from engine.errors import ResourceError

MESHOPT = "EXT_meshopt_compression"
DRACO = "KHR_draco_mesh_compression"
PACKAGES = {MESHOPT: "meshoptimizer", DRACO: "DracoPy"}
MAX_DECODED = 1024 * 1024 * 1024


class Reader(Protocol):
    def fail(self, message: str) -> ResourceError: ...

    def buffer(self, index: Any, where: str) -> bytes: ...

    def buffer_view(self, index: Any, where: str) -> tuple[bytes, int, int, int | None]: ...


def missing(extension: str, path: object) -> ResourceError:
    """The error for a file that needs a decoder this installation lacks."""
    package = PACKAGES[extension]
    return ResourceError(
        f"{path}: its geometry is compressed with {extension}, which needs the {package} "
        f"package to decode (pip install {package}, or tarn-engine[compression])"
    )


def _module(extension: str, path: object) -> Any:
    try:
        if extension == MESHOPT:
            import meshoptimizer

            return meshoptimizer
        import DracoPy

        return DracoPy
    except ImportError:
        raise missing(extension, path) from None


def meshopt_view(reader: Reader, extension: Any, what: str, path: object) -> bytes:
    """The decoded bytes of a meshopt-compressed buffer view (``count * byteStride``)."""
    if not isinstance(extension, dict):
        raise reader.fail(f"{what}'s {MESHOPT} is not an object")
    meshopt = _module(MESHOPT, path)
    data = reader.buffer(extension.get("buffer"), f"{what}'s {MESHOPT}")
    start = _whole(reader, extension.get("byteOffset", 0), f"{what}'s byteOffset", 0)
    length = _whole(reader, extension.get("byteLength"), f"{what}'s byteLength", 1)
    stride = _whole(reader, extension.get("byteStride"), f"{what}'s byteStride", 1)
    count = _whole(reader, extension.get("count"), f"{what}'s count", 1)
    if start + length > len(data):
        raise reader.fail(f"{what}: its compressed bytes run past the end of their buffer")
    if count * stride > MAX_DECODED:
        raise reader.fail(f"{what}: {count} x {stride} decoded bytes is not believable")
    source = np.frombuffer(data, dtype=np.uint8, count=length, offset=start)
    mode = extension.get("mode")
    try:
        if mode == "ATTRIBUTES":
            # Its default output (float32 over count * stride bytes): the package's raw
            # ``dtype`` mode allocates one element a vertex and overruns it.
            out = meshopt.decode_vertex_buffer(count, stride, source)
        elif mode in ("TRIANGLES", "INDICES"):
            if stride not in (2, 4):
                raise reader.fail(f"{what}: {mode} with byteStride {stride} (2 or 4)")
            decode = meshopt.decode_index_buffer if mode == "TRIANGLES" else None
            decode = decode or meshopt.decode_index_sequence
            out = decode(count, stride, source)
        else:
            raise reader.fail(f"{what}: {MESHOPT} mode {mode!r} (ATTRIBUTES, TRIANGLES, INDICES)")
        out = _filtered(meshopt, reader, np.ascontiguousarray(out), extension, count, stride, what)
    except (ValueError, RuntimeError) as exc:
        raise reader.fail(f"{what}: the {MESHOPT} data does not decode ({exc})") from None
    # Index decoders write ``stride`` bytes an index at the start of a uint32 array.
    raw = np.ascontiguousarray(out).view(np.uint8).reshape(-1)[: count * stride]
    if raw.size != count * stride:
        raise reader.fail(f"{what}: decoded to {raw.size} bytes, not {count} x {stride}")
    return raw.tobytes()


def _filtered(
    meshopt: Any,
    reader: Reader,
    data: np.ndarray,
    extension: dict[str, Any],
    count: int,
    stride: int,
    what: str,
) -> np.ndarray:
    kind = extension.get("filter", "NONE")
    if kind == "NONE":
        return data
    filters = {
        "OCTAHEDRAL": meshopt.decode_filter_oct,
        "QUATERNION": meshopt.decode_filter_quat,
        "EXPONENTIAL": meshopt.decode_filter_exp,
    }
    if kind not in filters:
        raise reader.fail(f"{what}: {MESHOPT} filter {kind!r} is not one the extension defines")
    return np.asarray(filters[kind](data.view(np.uint8).reshape(-1), count, stride))


def draco_primitive(
    reader: Reader, extension: Any, where: str, path: object
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """``(attribute name -> (n, width) float array, triangle indices)`` of a Draco primitive."""
    if not isinstance(extension, dict) or not isinstance(extension.get("attributes"), dict):
        raise reader.fail(f"{where}'s {DRACO} needs a bufferView and attributes")
    draco = _module(DRACO, path)
    data, start, length, _ = reader.buffer_view(extension.get("bufferView"), f"{where}'s {DRACO}")
    try:
        mesh = draco.decode(bytes(data[start : start + length]))
    except Exception as exc:  # the decoder's own failure types: this file's problem, named
        raise reader.fail(f"{where}: the {DRACO} data does not decode ({exc})") from None
    attributes: dict[str, np.ndarray] = {}
    for name, unique in extension["attributes"].items():
        found = mesh.get_attribute_by_unique_id(unique)
        if found is None:
            raise reader.fail(f"{where}: {DRACO} has no attribute {unique} for {name}")
        values = np.asarray(found["data"])
        attributes[str(name)] = values.reshape(values.shape[0], -1).astype(np.float32)
    faces = getattr(mesh, "faces", None)
    indices = np.zeros(0, np.uint32) if faces is None else np.asarray(faces, np.uint32).ravel()
    return attributes, indices


def _whole(reader: Reader, value: Any, what: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise reader.fail(f"{what} is {value!r}; expected a whole number of at least {minimum}")
    return value
