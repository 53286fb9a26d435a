"""Read glTF 2.0 (``.gltf`` with side files or embedded data, and ``.glb``) into ModelData.

The standard library's ``json`` and numpy do the work: accessors become numpy views of
their buffers (any component type, stride, normalisation, sparse substitution), checked
against the bytes that really exist before anything is allocated, so a tiny file that
claims a billion vertices is refused instead of exhausting memory. Each feature beyond
the container and accessors has its own module (materials and textures, compression,
morph targets, points and lines, instancing, skins, animation); what Tarn does not draw
(cameras, KTX2 images, other extensions) is named in the model's warnings and the rest
loads; what makes the file unreadable is one :class:`~engine.errors.ResourceError`
naming the file and the part.

glTF is right-handed, +Y up, in metres, like the engine's world; its texture ``v`` runs
down the image, the engine's up, so ``v`` is flipped here. Tangents given by the file are
kept (their bitangent already points up the image); missing ones are computed.
"""

from __future__ import annotations

import json
import struct
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from engine.errors import ResourceError
from engine.resources.finder import AssetFinder
from engine.resources.input_policy import (
    InputLimits,
    check_budget,
    default_limits,
    limit_hint,
)
from engine.resources.meshes import MeshData
from engine.resources.models import geometry
from engine.resources.models.data import (
    ModelData,
    ModelImage,
    ModelNode,
    ModelPrimitive,
    embedded_image_key,
)
from engine.resources.models.files import (
    IMAGE_SUFFIXES,
    check_image_bytes,
    decode_data_uri,
    read_model_file,
    resolve_relative,
)
from engine.resources.models.gltf_animation import read_animations
from engine.resources.models.gltf_cameras import read_cameras
from engine.resources.models.gltf_compression import (
    DRACO,
    MESHOPT,
    draco_primitive,
    meshopt_view,
    missing,
)
from engine.resources.models.gltf_instancing import node_instances
from engine.resources.models.gltf_materials import MATERIAL_EXTENSIONS, read_material
from engine.resources.models.gltf_morph import (
    default_weights,
    morph_targets,
    morphed,
    target_deltas,
)
from engine.resources.models.gltf_points import MODES as POINT_MODES
from engine.resources.models.gltf_points import point_line_mesh
from engine.resources.models.gltf_skin import read_skins, vertex_skin

GLB_MAGIC = b"glTF"
CHUNK_JSON = 0x4E4F534A
CHUNK_BIN = 0x004E4942
COMPONENTS = {  # componentType -> numpy type
    5120: np.int8,
    5121: np.uint8,
    5122: np.int16,
    5123: np.uint16,
    5125: np.uint32,
    5126: np.float32,
}
NORMALISED = {np.int8: 127.0, np.uint8: 255.0, np.int16: 32767.0, np.uint16: 65535.0}
WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
MODES = {4: "triangles", 5: "triangle_strip", 6: "triangle_fan"}
# Extensions whose content is read (quantised attributes are plain normalised accessors).
SUPPORTED = frozenset(
    {"KHR_mesh_quantization", "KHR_texture_transform", "EXT_mesh_gpu_instancing"}
    | MATERIAL_EXTENSIONS
)
COMPRESSION = {
    "KHR_draco_mesh_compression": "Draco-compressed meshes",
    "EXT_meshopt_compression": "meshopt-compressed buffers",
}
# The most decoded array data one model may make: far beyond any file the cap admits
# honestly, and a bound on what a lying header can ask for.
MAX_DECODED_BYTES = 1024 * 1024 * 1024


def load_gltf(
    finder: AssetFinder,
    name: str,
    path: Path,
    data: bytes,
    limits: InputLimits | None = None,
) -> ModelData:
    """Read the glTF file ``name`` (found at ``path``, its bytes ``data``)."""
    return _Reader(finder, name, path, data, limits).read()


class _TooManyObjects(Exception):
    """Raised from inside ``json.loads`` to stop a parse that passed the object budget."""


class _Reader:
    def __init__(
        self,
        finder: AssetFinder,
        name: str,
        path: Path,
        data: bytes,
        limits: InputLimits | None = None,
    ) -> None:
        self.finder = finder
        self.name = name
        self.path = path
        self.limits = limits or default_limits()
        self._vertices = 0  # POSITION elements so far, against max_model_vertices
        self._indices = 0  # triangle corners so far, against max_model_indices
        self.model = ModelData(source=name, files=[path])
        self.binary: bytes | None = None
        self.doc: dict[str, Any] = {}
        self._buffers: dict[int, bytes] = {}
        self._decoded_views: dict[int, bytes] = {}  # meshopt-compressed views, decoded
        self._accessors: dict[tuple[int, bool], np.ndarray] = {}
        self._decoded = 0
        self._notes: dict[str, None] = {}
        self._skipped: list[str] = []  # primitives not drawn, and why
        self._parse(data)

    # ---- the container ---------------------------------------------------------------

    def fail(self, message: str) -> ResourceError:
        return ResourceError(f"{self.path}: {message}")

    def note(self, message: str) -> None:
        self._notes[message] = None

    def _parse(self, data: bytes) -> None:
        if data[:4] == GLB_MAGIC:
            text = self._glb(data)
        else:
            text = data
        try:
            doc = self._json(text.decode("utf-8-sig") if isinstance(text, bytes) else text)
        except UnicodeDecodeError as exc:
            raise self.fail(f"not UTF-8 JSON (byte {exc.start})") from None
        except json.JSONDecodeError as exc:
            raise self.fail(
                f"not valid JSON: {exc.msg} at line {exc.lineno}, column {exc.colno}"
            ) from None
        except RecursionError:
            raise self.fail("JSON nested too deeply to read") from None
        if not isinstance(doc, dict):
            raise self.fail("not a glTF document (the JSON is not an object)")
        asset = doc.get("asset")
        version = asset.get("version") if isinstance(asset, dict) else None
        if not isinstance(version, str):
            raise self.fail("no asset.version: not a glTF 2.0 file")
        if not version.startswith("2."):
            raise self.fail(f"glTF {version} is not supported (only glTF 2.0)")
        self.doc = doc

    def _json(self, text: str) -> Any:
        """``json.loads``, stopped early when the document holds more objects than the
        limit: a 35 MB file of 10^6 nodes took seconds and 300 MB to parse before its node
        count could be looked at.

        Counting every object costs a Python call each, so it is only done when the text
        holds more ``{`` than the budget (never fewer than its objects: a brace in a string
        only over-counts).
        """
        budget = self.limits.max_model_objects
        if text.count("{") <= budget:
            return json.loads(text)
        seen = 0

        def count(item: dict[str, Any]) -> dict[str, Any]:
            nonlocal seen
            seen += 1
            if seen > budget:
                raise _TooManyObjects
            return item

        try:
            return json.loads(text, object_hook=count)
        except _TooManyObjects:
            raise self.fail(
                f"its JSON holds more than {budget:,} objects (nodes, meshes, accessors, "
                f"animation channels...), the limit ({limit_hint('max_model_objects')} "
                "raises it)"
            ) from None

    def _glb(self, data: bytes) -> bytes:
        """The JSON chunk of a .glb; the BIN chunk is kept for buffer 0."""
        if len(data) < 20:
            raise self.fail(f"truncated .glb: {len(data)} bytes, less than its 20-byte header")
        _, version, length = struct.unpack_from("<4sII", data, 0)
        if version != 2:
            raise self.fail(f".glb container version {version} (only 2 is read)")
        if length != len(data):
            which = "truncated .glb" if length > len(data) else ".glb with trailing bytes"
            raise self.fail(f"{which}: the header says {length} bytes, the file has {len(data)}")
        chunks: list[tuple[int, bytes]] = []
        offset = 12
        while offset < length:
            if offset + 8 > length:
                raise self.fail(f"truncated .glb: a chunk header at byte {offset} is cut off")
            size, kind = struct.unpack_from("<II", data, offset)
            start = offset + 8
            if start + size > length:
                raise self.fail(
                    f"truncated .glb: chunk {len(chunks)} says {size} bytes, "
                    f"only {length - start} remain"
                )
            chunks.append((kind, data[start : start + size]))
            offset = start + size + (-size % 4)
        if not chunks or chunks[0][0] != CHUNK_JSON:
            raise self.fail(".glb whose first chunk is not JSON")
        if len(chunks) > 1 and chunks[1][0] == CHUNK_BIN:
            self.binary = chunks[1][1]
        return chunks[0][1]

    # ---- the document ----------------------------------------------------------------

    def read(self) -> ModelData:
        self._extensions()
        self._images()
        self._materials()
        mesh_primitives = self._meshes()
        self._nodes(mesh_primitives)
        self.model.cameras = read_cameras(self, self._list("cameras"))
        self._check_cameras()
        self.model.skins = read_skins(self, self._list("skins"), len(self.model.nodes))
        self._check_skins()
        self.model.animations = read_animations(
            self, self._list("animations"), len(self.model.nodes)
        )
        if not self.model.primitives and self._skipped:
            reasons = ", ".join(f"{n} {why}" for why, n in Counter(self._skipped).items())
            raise self.fail(f"nothing Tarn can draw: its primitives are {reasons}")
        if not self.model.primitives:
            self.note("no meshes (nothing to draw)")
        self.model.warnings = list(self._notes)
        return self.model

    def _list(self, key: str) -> list[Any]:
        items = self.doc.get(key, [])
        if not isinstance(items, list):
            raise self.fail(f"{key} is not an array")
        return items

    def _item(self, key: str, index: Any, where: str) -> dict[str, Any]:
        items = self._list(key)
        if not isinstance(index, int) or isinstance(index, bool) or not 0 <= index < len(items):
            raise self.fail(f"{where} names {key[:-1]} {index!r}, but the file has {len(items)}")
        item = items[index]
        if not isinstance(item, dict):
            raise self.fail(f"{key[:-1]} {index} is not an object")
        return item

    def _extensions(self) -> None:
        used = self.doc.get("extensionsUsed", [])
        required = self.doc.get("extensionsRequired", [])
        if not isinstance(used, list) or not isinstance(required, list):
            raise self.fail("extensionsUsed and extensionsRequired must be arrays")
        for name in dict.fromkeys([*required, *used]):
            if not isinstance(name, str) or name in SUPPORTED:
                continue
            if name in COMPRESSION:
                continue  # decoded where a view or primitive uses it, or a named error
            elif name == "KHR_texture_basisu":
                self.note("KTX2 (Basis Universal) images (KHR_texture_basisu: not decoded)")
            else:
                self.note(f"extension {name}")

    # ---- buffers and accessors -------------------------------------------------------

    def buffer(self, index: Any, where: str) -> bytes:
        """Buffer ``index`` (as the file gives it: checked here) with its bytes loaded."""
        cached = self._buffers.get(index)
        if cached is not None:
            return cached
        item = self._item("buffers", index, where)
        length = _count(item.get("byteLength"), f"buffer {index}'s byteLength", self.fail, 1)
        uri = item.get("uri")
        what = f"buffer {index}"
        if uri is None and (item.get("extensions") or {}).get(MESHOPT, {}).get("fallback"):
            raise missing(MESHOPT, self.path)  # only compressed views name its bytes
        if uri is None:
            if self.binary is None:
                raise self.fail(f"{what} has no uri and the file has no binary chunk")
            data = self.binary
        elif not isinstance(uri, str):
            raise self.fail(f"{what}'s uri is not text")
        elif uri.startswith("data:"):
            mime, data = decode_data_uri(uri, f"{self.path}: {what}")
            if mime not in ("application/octet-stream", "application/gltf-buffer"):
                raise self.fail(f"{what}: a data: URI of type {mime}, not a buffer")
        else:
            data = self._side_file(uri, what)
        if len(data) < length:
            raise self.fail(f"{what} holds {len(data)} bytes but says byteLength {length}")
        self._buffers[index] = data[:length]
        return self._buffers[index]

    def _side_file(self, uri: str, what: str) -> bytes:
        key = resolve_relative(self.name, uri, f"{self.path}: {what}")
        try:
            found = self.finder.find(key)
        except ResourceError as exc:
            raise self.fail(f"{what} ({uri!r}): {exc}") from None
        data = read_model_file(found)
        if found not in self.model.files:
            self.model.files.append(found)
        return data

    def buffer_view(self, index: Any, where: str) -> tuple[bytes, int, int, int | None]:
        """``(buffer, start, length, stride)`` of a buffer view, bounds checked."""
        view = self._item("bufferViews", index, where)
        what = f"bufferView {index}"
        compressed = (view.get("extensions") or {}).get(MESHOPT)
        if compressed is not None:
            decoded = self._decoded_views.get(index)
            if decoded is None:
                decoded = meshopt_view(self, compressed, what, self.path)
                self._decoded_views[index] = decoded
            return decoded, 0, len(decoded), view.get("byteStride")
        data = self.buffer(view.get("buffer"), what)
        start = _count(view.get("byteOffset", 0), f"{what}'s byteOffset", self.fail, 0)
        length = _count(view.get("byteLength"), f"{what}'s byteLength", self.fail, 1)
        if start + length > len(data):
            raise self.fail(
                f"{what} (bytes {start} to {start + length}) runs past the end of its "
                f"{len(data)}-byte buffer"
            )
        stride = view.get("byteStride")
        if stride is not None:
            stride = _count(stride, f"{what}'s byteStride", self.fail, 4)
            if stride > 252:
                raise self.fail(f"{what}'s byteStride {stride} is over glTF's 252")
        return data, start, length, stride

    def accessor(self, index: Any, where: str, normalise: bool = True) -> np.ndarray:
        """An accessor's elements as a (count, width) array: floats (or raw integers).

        ``normalise`` False returns integer components as they are (indices).
        """
        key = (index, normalise)
        cached = self._accessors.get(key)
        if cached is not None:
            return cached
        item = self._item("accessors", index, where)
        what = f"accessor {index}"
        ctype = item.get("componentType")
        if ctype not in COMPONENTS:
            raise self.fail(f"{what} has componentType {ctype!r}, not one glTF defines")
        kind = item.get("type")
        if kind not in WIDTHS or kind.startswith("MAT"):
            raise self.fail(f"{what} has type {kind!r}; vertex data is SCALAR or VEC2-4")
        dtype = np.dtype(COMPONENTS[ctype])
        width = WIDTHS[kind]
        count = _count(item.get("count"), f"{what}'s count", self.fail, 1)
        self._budget(count * width * max(dtype.itemsize, 4), what)
        if "bufferView" in item:
            values = self._strided(item, what, dtype, width, count)
        else:
            values = np.zeros((count, width), dtype=dtype)
        sparse = item.get("sparse")
        if sparse is not None:
            values = self._sparse(sparse, values, what, dtype, width, count)
        if normalise:
            out = values.astype(np.float32)
            if item.get("normalized") and dtype.type in NORMALISED:
                out = out / np.float32(NORMALISED[dtype.type])
                if dtype.kind == "i":
                    out = np.maximum(out, -1.0)
            if dtype.kind == "f" and not np.isfinite(out).all():
                raise self.fail(f"{what} holds numbers that are not finite (NaN or infinity)")
        else:
            out = np.ascontiguousarray(values)
        self._accessors[key] = out
        return out

    def _budget(self, nbytes: int, what: str) -> None:
        self._decoded += nbytes
        if self._decoded > MAX_DECODED_BYTES:
            raise self.fail(
                f"{what} would take the model's decoded data past "
                f"{MAX_DECODED_BYTES // (1024 * 1024)} MiB; the file's counts are not believable"
            )

    def _strided(
        self, item: dict[str, Any], what: str, dtype: np.dtype, width: int, count: int
    ) -> np.ndarray:
        data, start, length, stride = self.buffer_view(item.get("bufferView"), what)
        offset = _count(item.get("byteOffset", 0), f"{what}'s byteOffset", self.fail, 0)
        element = dtype.itemsize * width
        step = stride or element
        if step < element:
            raise self.fail(f"{what}: its bufferView's stride {step} is less than one element")
        needed = offset + (count - 1) * step + element
        if needed > length:
            raise self.fail(
                f"{what} ({count} x {element} bytes from byte {offset}) runs past the end of "
                f"its {length}-byte bufferView"
            )
        return np.ndarray(
            (count, width),
            dtype=dtype,
            buffer=data,
            offset=start + offset,
            strides=(step, dtype.itemsize),
        )

    def _sparse(
        self,
        sparse: Any,
        values: np.ndarray,
        what: str,
        dtype: np.dtype,
        width: int,
        count: int,
    ) -> np.ndarray:
        if not isinstance(sparse, dict):
            raise self.fail(f"{what}'s sparse is not an object")
        number = _count(sparse.get("count"), f"{what}'s sparse count", self.fail, 1)
        if number > count:
            raise self.fail(f"{what} replaces {number} of its {count} elements")
        indices_def, values_def = sparse.get("indices"), sparse.get("values")
        if not isinstance(indices_def, dict) or not isinstance(values_def, dict):
            raise self.fail(f"{what}'s sparse needs indices and values")
        itype = indices_def.get("componentType")
        if itype not in (5121, 5123, 5125):
            raise self.fail(f"{what}'s sparse indices have componentType {itype!r}")
        indices = self._strided(
            {
                "bufferView": indices_def.get("bufferView"),
                "byteOffset": indices_def.get("byteOffset", 0),
            },
            f"{what}'s sparse indices",
            np.dtype(COMPONENTS[itype]),
            1,
            number,
        ).reshape(-1)
        replacements = self._strided(
            {
                "bufferView": values_def.get("bufferView"),
                "byteOffset": values_def.get("byteOffset", 0),
            },
            f"{what}'s sparse values",
            dtype,
            width,
            number,
        )
        if indices.size and int(indices.max()) >= count:
            raise self.fail(f"{what}'s sparse index {int(indices.max())} is past its {count}")
        out = np.array(values, dtype=dtype)
        out[indices.astype(np.int64)] = replacements
        return out

    # ---- images and materials --------------------------------------------------------

    def _images(self) -> None:
        for index, image in enumerate(self._list("images")):
            what = f"{self.path}: image {index}"
            if not isinstance(image, dict):
                raise self.fail(f"image {index} is not an object")
            uri = image.get("uri")
            mime = image.get("mimeType", "")
            if mime == "image/ktx2" or (isinstance(uri, str) and uri.lower().endswith(".ktx2")):
                self.model.images.append(ModelImage("", None, "image/ktx2"))
                continue
            if isinstance(uri, str) and uri.startswith("data:"):
                mime, data = decode_data_uri(uri, what)
                check_image_bytes(data, mime, what)
                key = embedded_image_key(self.name, index)
                self.model.images.append(ModelImage(key, data, mime))
            elif isinstance(uri, str):
                key = resolve_relative(self.name, uri, what)
                if not key.lower().endswith(IMAGE_SUFFIXES):
                    raise ResourceError(f"{what} ({uri!r}): not a PNG or JPEG file name")
                try:
                    self.finder.find(key)
                except ResourceError as exc:
                    raise ResourceError(f"{what} ({uri!r}): {exc}") from None
                self.model.images.append(ModelImage(key))
            elif "bufferView" in image:
                data, start, length, _ = self.buffer_view(image["bufferView"], f"image {index}")
                payload = bytes(data[start : start + length])
                check_image_bytes(payload, str(mime), what)
                key = embedded_image_key(self.name, index)
                self.model.images.append(ModelImage(key, payload, str(mime)))
            else:
                raise self.fail(f"image {index} has neither a uri nor a bufferView")

    @property
    def images(self) -> list[ModelImage]:
        return self.model.images

    def _materials(self) -> None:
        for index, item in enumerate(self._list("materials")):
            self.model.materials.append(read_material(self, item, index))

    # ---- meshes ----------------------------------------------------------------------

    def _meshes(self) -> list[list[int]]:
        out: list[list[int]] = []
        for index, mesh in enumerate(self._list("meshes")):
            if not isinstance(mesh, dict) or not isinstance(mesh.get("primitives"), list):
                raise self.fail(f"mesh {index} has no primitives array")
            flat: list[int] = []
            weights = default_weights(self, mesh, f"mesh {index}")
            for p, primitive in enumerate(mesh["primitives"]):
                where = f"mesh {index} primitive {p}"
                built = self._primitive(primitive, where, weights)
                if built is not None:
                    built.name = str(mesh.get("name", "")) or f"mesh{index}"
                    flat.append(len(self.model.primitives))
                    self.model.primitives.append(built)
            out.append(flat)
        return out

    def _primitive(self, primitive: Any, where: str, weights: list[float]) -> ModelPrimitive | None:
        if not isinstance(primitive, dict):
            raise self.fail(f"{where} is not an object")
        mode = primitive.get("mode", 4)
        if mode not in MODES and mode not in POINT_MODES:
            raise self.fail(f"{where} has mode {mode!r}, not one glTF defines")
        extensions = primitive.get("extensions") or {}
        decoded: dict[str, np.ndarray] = {}
        draco_indices = None
        if DRACO in extensions:
            decoded, draco_indices = draco_primitive(self, extensions[DRACO], where, self.path)
        attributes = primitive.get("attributes")
        if not isinstance(attributes, dict) or "POSITION" not in attributes:
            self.note("primitives without positions")
            self._skipped.append("without positions")
            return None
        self._count_vertices(attributes["POSITION"], where, decoded)
        positions = self.attribute(attributes, "POSITION", (3,), where, decoded)
        count = positions.shape[0]

        def optional(name: str, widths: tuple[int, ...]) -> np.ndarray | None:
            if name not in attributes:
                return None
            values = self.attribute(attributes, name, widths, where, decoded)
            if values.shape[0] != count:
                raise self.fail(
                    f"{where}: {name} has {values.shape[0]} elements but POSITION has {count}"
                )
            return values

        normals = optional("NORMAL", (3,))
        texcoords = optional("TEXCOORD_0", (2,))
        texcoords1 = optional("TEXCOORD_1", (2,))
        colours = optional("COLOR_0", (3, 4))
        given_tangents = optional("TANGENT", (4,))
        joints, joint_weights = optional("JOINTS_0", (4,)), optional("WEIGHTS_0", (4,))
        skin = None
        if joints is not None and joint_weights is not None:
            skin = vertex_skin(self, joints, joint_weights, where)
        deltas: list[dict[str, np.ndarray]] = []
        rest_positions, rest_normals = positions, normals
        if primitive.get("targets"):
            deltas = target_deltas(self, primitive["targets"], count, where)
            base = {"POSITION": positions, "NORMAL": normals, "TANGENT": given_tangents}
            shaped = morphed(self, deltas, weights, base, where)
            positions, normals, given_tangents = (shaped[k] for k in base)  # type: ignore[assignment]
        indices = draco_indices
        if indices is not None:
            if indices.size and int(indices.max()) >= count:
                raise self.fail(f"{where}: a Draco index is past its {count} vertices")
        elif "indices" in primitive:
            raw = self.accessor(primitive["indices"], where, normalise=False)
            if raw.shape[1] != 1 or raw.dtype.kind != "u":
                raise self.fail(f"{where}'s indices are not unsigned integer scalars")
            indices = raw.reshape(-1)
            if indices.size and int(indices.max()) >= count:
                raise self.fail(f"{where}: index {int(indices.max())} is past its {count} vertices")
        self._count_indices(indices, count, mode, where)
        material = self._material_index(primitive, where)
        if mode in POINT_MODES:
            mesh = point_line_mesh(mode, positions, normals, texcoords, colours, indices)
            return ModelPrimitive(mesh, material, unlit=normals is None)
        triangles = geometry.triangle_list(indices, count, MODES[mode])
        mesh = build_mesh(
            positions,
            normals,
            texcoords,
            colours,
            given_tangents,
            triangles,
            uv1=texcoords1,
            skin=skin,
        )
        built = ModelPrimitive(mesh, material)
        if deltas:  # kept for animated weights, in the order build_mesh left the vertices
            flat = rest_normals is None  # build_mesh split the triangles apart
            normals_rest = (
                mesh.normals if rest_normals is None else geometry.normalised(rest_normals)
            )
            corners = triangles.astype(np.int64) if flat else None
            built.morph = morph_targets(deltas, rest_positions, normals_rest, corners)
        return built

    def _count_vertices(self, accessor: Any, where: str, decoded: dict[str, np.ndarray]) -> None:
        """Add a primitive's vertices to the model's total, from the accessor's count,
        before its arrays are read or any built from them."""
        if "POSITION" in decoded:
            count = decoded["POSITION"].shape[0]
        else:
            item = self._item("accessors", accessor, f"{where}'s POSITION")
            count = _count(item.get("count"), f"accessor {accessor}'s count", self.fail, 1)
        self._vertices += count
        what = f"its vertex count (at {where})"
        check_budget(self.path, what, self._vertices, "max_model_vertices", self.limits)

    def _count_indices(self, indices: np.ndarray | None, count: int, mode: int, where: str) -> None:
        """Add a primitive's triangle corners to the model's total before they are built
        (strips and fans become about three corners an index)."""
        size = count if indices is None else int(indices.size)
        corners = size if mode in (4, *POINT_MODES) else 3 * max(size - 2, 0)
        self._indices += corners
        what = f"its index count (at {where})"
        check_budget(self.path, what, self._indices, "max_model_indices", self.limits)

    def _material_index(self, primitive: dict[str, Any], where: str) -> int | None:
        material = primitive.get("material")
        if material is not None:
            if not isinstance(material, int) or not 0 <= material < len(self.model.materials):
                raise self.fail(
                    f"{where} names material {material!r}, but the file has "
                    f"{len(self.model.materials)}"
                )
        return material

    def attribute(
        self,
        attributes: dict[str, Any],
        name: str,
        widths: tuple[int, ...],
        where: str,
        decoded: dict[str, np.ndarray] | None = None,
    ) -> np.ndarray:
        """A vertex attribute from its accessor, or from ``decoded`` (a Draco primitive)."""
        if decoded and name in decoded:
            values = decoded[name]
        else:
            values = self.accessor(attributes[name], f"{where}'s {name}")
        if values.shape[1] not in widths:
            expected = " or ".join(f"VEC{w}" for w in widths)
            raise self.fail(f"{where}: {name} is {values.shape[1]} wide, expected {expected}")
        return values

    # ---- nodes -----------------------------------------------------------------------

    def _nodes(self, mesh_primitives: list[list[int]]) -> None:
        items = self._list("nodes")
        check_budget(self.path, "its node count", len(items), "max_model_nodes", self.limits)
        parent: dict[int, int] = {}
        for index, item in enumerate(items):
            if not isinstance(item, dict):
                raise self.fail(f"node {index} is not an object")
            node = ModelNode(name=str(item.get("name", "")) or f"node{index}")
            self._node_transform(item, node, f"node {index}")
            if "mesh" in item:
                mesh = item["mesh"]
                if not isinstance(mesh, int) or not 0 <= mesh < len(mesh_primitives):
                    raise self.fail(
                        f"node {index} names mesh {mesh!r}, but the file has {len(mesh_primitives)}"
                    )
                node.primitives = list(mesh_primitives[mesh])
            children = item.get("children", [])
            if not isinstance(children, list):
                raise self.fail(f"node {index}'s children is not an array")
            for child in children:
                if not isinstance(child, int) or not 0 <= child < len(items):
                    raise self.fail(
                        f"node {index} has child {child!r}, but the file has {len(items)} nodes"
                    )
                if child in parent or child == index:
                    raise self.fail(f"node {child} has two parents (or is its own): not a tree")
                parent[child] = index
            node.children = list(children)
            node.instances = node_instances(self, item, f"node {index}")
            node.skin = item.get("skin")
            node.camera = item.get("camera")
            if "weights" in item and "mesh" in item:
                own = default_weights(self, item, f"node {index}")
                mesh_item = self._item("meshes", item["mesh"], f"node {index}")
                if own != default_weights(self, mesh_item, f"mesh {item['mesh']}"):
                    self.note("node morph weights other than the mesh's (the mesh's are drawn)")
            self.model.nodes.append(node)
        self.model.roots = self._roots(items, parent)
        self._check_tree()

    def _node_transform(self, item: dict[str, Any], node: ModelNode, where: str) -> None:
        if "matrix" in item:
            matrix = np.array(_numbers(item["matrix"], 16, where, self.fail)).reshape(4, 4).T
            translation, rotation, scale, error = geometry.decompose(matrix)
            if error > 1e-4 * max(1.0, float(np.abs(matrix[:3, :3]).max())):
                self.note("node matrices with shear (drawn without it)")
        else:
            fail = self.fail
            translation = np.array(_numbers(item.get("translation", [0, 0, 0]), 3, where, fail))
            quaternion = np.array(_numbers(item.get("rotation", [0, 0, 0, 1]), 4, where, fail))
            if np.linalg.norm(quaternion) < 1e-12:
                raise self.fail(f"{where}'s rotation is a zero quaternion")
            rotation = geometry.quaternion_matrix(quaternion)
            scale = np.array(_numbers(item.get("scale", [1, 1, 1]), 3, where, fail))
        node.position = _floats3(translation)
        node.rotation = geometry.euler_xyz(rotation)
        node.scale = _floats3(scale)

    def _check_cameras(self) -> None:
        count = len(self.model.cameras)
        for index, node in enumerate(self.model.nodes):
            camera = node.camera
            if camera is not None and (not isinstance(camera, int) or not 0 <= camera < count):
                raise self.fail(f"node {index} names camera {camera!r}, but the file has {count}")

    def _check_skins(self) -> None:
        for index, node in enumerate(self.model.nodes):
            skin = node.skin
            if skin is None:
                continue
            if not isinstance(skin, int) or not 0 <= skin < len(self.model.skins):
                raise self.fail(
                    f"node {index} names skin {skin!r}, but the file has {len(self.model.skins)}"
                )
            joints = len(self.model.skins[skin].joints)
            for p in node.primitives:
                mesh = self.model.primitives[p].mesh
                if mesh.joints is not None and mesh.joints.size and mesh.joints.max() >= joints:
                    raise self.fail(
                        f"node {index}: a vertex names a joint past skin {skin}'s {joints}"
                    )

    def _roots(self, items: list[Any], parent: dict[int, int]) -> list[int]:
        scenes = self._list("scenes")
        if not scenes:
            return [i for i in range(len(items)) if i not in parent]
        chosen = self.doc.get("scene", 0)
        scene = self._item("scenes", chosen, "the document's scene")
        roots = scene.get("nodes", [])
        if not isinstance(roots, list):
            raise self.fail(f"scene {chosen}'s nodes is not an array")
        for root in roots:
            if not isinstance(root, int) or not 0 <= root < len(items):
                count = len(items)
                raise self.fail(f"scene {chosen} names node {root!r}, but the file has {count}")
            if root in parent:
                raise self.fail(f"scene {chosen} names node {root}, which is another's child")
        return list(dict.fromkeys(roots))

    def _check_tree(self) -> None:
        """Every node reachable once from the roots (a cycle would never end), none deeper
        than the depth limit: what walks the tree after this (the model system, the
        transform store's parent links) pays for every level of it."""
        seen: set[int] = set()
        stack = [(root, 1) for root in self.model.roots]
        while stack:
            index, depth = stack.pop()
            if index in seen:
                raise self.fail(f"node {index} is reached twice: the nodes form a cycle")
            where = f"its node tree's depth at node {index}"
            check_budget(self.path, where, depth, "max_model_depth", self.limits, "levels")
            seen.add(index)
            stack.extend((child, depth + 1) for child in self.model.nodes[index].children)


def build_mesh(
    positions: np.ndarray,
    normals: np.ndarray | None,
    texcoords: np.ndarray | None,
    colours: np.ndarray | None,
    given_tangents: np.ndarray | None,
    triangles: np.ndarray,
    *,
    flip_v: bool = True,
    linear_colours: bool = True,
    uv1: np.ndarray | None = None,
    skin: tuple[np.ndarray, np.ndarray] | None = None,
) -> MeshData:
    """A MeshData in the engine's conventions from a primitive's (checked) arrays.

    With no normals the triangles are split apart and get flat normals (what glTF asks
    for); tangents are computed where the file gives none; ``flip_v`` turns glTF's
    top-down ``v`` into the engine's bottom-up one.
    """
    count = positions.shape[0]
    if normals is None:
        # Flat shading needs a vertex per corner: expand everything along the triangles.
        corners = triangles.astype(np.int64)
        positions = positions[corners]
        texcoords = None if texcoords is None else texcoords[corners]
        colours = None if colours is None else colours[corners]
        uv1 = None if uv1 is None else uv1[corners]
        skin = None if skin is None else (skin[0][corners], skin[1][corners])
        given_tangents = None
        per_face = geometry.normalised(geometry.face_normals(positions, np.arange(corners.size)))
        normals = np.repeat(per_face, 3, axis=0).astype(np.float32)
        triangles = np.arange(corners.size, dtype=np.uint32)
        count = corners.size
    else:
        normals = geometry.normalised(normals, (0.0, 1.0, 0.0)).astype(np.float32)
    if texcoords is None:
        uv = np.zeros((count, 2), dtype=np.float32)
    else:
        uv = np.array(texcoords, dtype=np.float32)
        if flip_v:
            uv[:, 1] = 1.0 - uv[:, 1]
    if uv1 is not None:
        uv1 = np.array(uv1, dtype=np.float32)
        if flip_v:
            uv1[:, 1] = 1.0 - uv1[:, 1]
    if colours is None:
        rgba = np.ones((count, 4), dtype=np.float32)
    else:
        rgba = np.ones((count, 4), dtype=np.float32)
        rgb = colours[:, :3]
        rgba[:, :3] = geometry.linear_to_srgb(rgb) if linear_colours else np.clip(rgb, 0, 1)
        if colours.shape[1] == 4:
            rgba[:, 3] = np.clip(colours[:, 3], 0.0, 1.0)
    if given_tangents is not None:
        tangents = np.array(given_tangents, dtype=np.float32)
        tangents[:, :3] = geometry.normalised(tangents[:, :3], (1.0, 0.0, 0.0))
        tangents[:, 3] = np.where(tangents[:, 3] < 0.0, -1.0, 1.0)
    elif texcoords is not None and triangles.size:
        tangents = geometry.tangents(positions, normals, uv, triangles)
    else:
        tangents = np.hstack([geometry.any_orthogonal(normals), np.ones((count, 1))])
    return MeshData(
        np.ascontiguousarray(positions, dtype=np.float32),
        np.ascontiguousarray(normals, dtype=np.float32),
        np.ascontiguousarray(tangents, dtype=np.float32),
        np.ascontiguousarray(uv, dtype=np.float32),
        np.ascontiguousarray(rgba, dtype=np.float32),
        np.ascontiguousarray(triangles, dtype=np.uint32),
        texcoords1=uv1,
        joints=None if skin is None else np.ascontiguousarray(skin[0], dtype=np.float32),
        weights=None if skin is None else np.ascontiguousarray(skin[1], dtype=np.float32),
    )


def _count(value: Any, what: str, fail: Callable[[str], ResourceError], minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise fail(f"{what} is {value!r}; expected a whole number of at least {minimum}")
    return value


def _number(value: Any, where: str, fail: Callable[[str], ResourceError]) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise fail(f"{where}: {value!r} is not a finite number")
    return float(value)


def _numbers(
    value: Any, size: int, where: str, fail: Callable[[str], ResourceError]
) -> list[float]:
    if not isinstance(value, list) or len(value) != size:
        raise fail(f"{where}: expected an array of {size} numbers, found {_brief(value)}")
    return [_number(v, where, fail) for v in value]


def _brief(value: Any) -> str:
    if isinstance(value, list):
        return f"an array of {len(value)}"
    return type(value).__name__


def _floats3(values: np.ndarray) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in values)
    return x, y, z
