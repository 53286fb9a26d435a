"""Read Wavefront OBJ with its MTL libraries into ModelData, vectorised with numpy.

Lines are sorted by their first word in one pass; then every ``v``, ``vt``, ``vn`` and
face corner is converted by numpy at once, polygons of any size are fanned into
triangles, and corners are welded into vertices with ``np.unique``. Each object (``o``,
or ``g`` where a file has no objects) becomes a node; each material it uses, a primitive.

Materials: ``Kd`` and ``d`` (or ``Tr``) give the colour, ``map_Kd`` the texture,
``map_Bump``, ``bump`` or ``norm`` a tangent-space normal map, ``Ns`` and ``Ks`` the
highlight. Texture names may hold spaces and Windows backslashes; options (``-bm 0.5``,
``-s 2 2 1``) before the name are skipped. OBJ's texture ``v`` grows up the image, as
the engine's does. Faces with no normals are flat unless a smoothing group (``s 1``)
is on, then smooth.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from engine.errors import ResourceError
from engine.resources.finder import AssetFinder
from engine.resources.input_policy import InputLimits, check_budget, default_limits
from engine.resources.meshes import MeshData
from engine.resources.models import geometry
from engine.resources.models.data import ModelData, ModelMaterial, ModelNode, ModelPrimitive
from engine.resources.models.files import IMAGE_SUFFIXES, read_model_file, resolve_relative
from engine.resources.models.gltf import build_mesh

# Texture statement options and how many values follow each (the MTL specification's list).
TEXTURE_OPTIONS = {
    "-blendu": 1,
    "-blendv": 1,
    "-bm": 1,
    "-boost": 1,
    "-cc": 1,
    "-clamp": 1,
    "-imfchan": 1,
    "-mm": 2,
    "-o": 3,
    "-s": 3,
    "-t": 3,
    "-texres": 1,
    "-type": 1,
}
NORMAL_MAPS = ("map_bump", "bump", "norm")
UNUSED_MAPS = ("map_ks", "map_ns", "map_d", "map_ka", "disp", "decal", "refl", "map_ke")


def load_obj(
    finder: AssetFinder,
    name: str,
    path: Path,
    data: bytes,
    limits: InputLimits | None = None,
) -> ModelData:
    """Read the OBJ file ``name`` (found at ``path``, its bytes ``data``)."""
    return _Reader(finder, name, path, limits).read(data)


@dataclass
class _State:
    """What applies to the face lines after it: their group, material, smoothing and how
    many v, vt and vn came before (relative indices count back from there)."""

    group: int
    material: str
    smooth: bool
    defined: tuple[int, int, int]


class _Reader:
    def __init__(
        self, finder: AssetFinder, name: str, path: Path, limits: InputLimits | None = None
    ) -> None:
        self.finder = finder
        self.name = name
        self.path = path
        self.limits = limits or default_limits()
        self.model = ModelData(source=name, files=[path])
        self.materials: dict[str, int] = {}
        self.notes: dict[str, None] = {}

    def fail(self, message: str, line: int | None = None) -> ResourceError:
        where = f"{self.path}:{line}" if line is not None else str(self.path)
        return ResourceError(f"{where}: {message}")

    # ---- the file --------------------------------------------------------------------

    def read(self, data: bytes) -> ModelData:
        self._check_counts(data)
        try:
            text = data.decode("utf-8-sig")
        except UnicodeDecodeError:
            text = data.decode("latin-1")  # old exporters: names in a Windows code page
        if "\x00" in text[:4096]:
            raise self.fail("not an OBJ text file (it holds NUL bytes: UTF-16 or binary)")
        v: list[str] = []
        vt: list[str] = []
        vn: list[str] = []
        faces: list[str] = []
        numbers: list[int] = []  # each face's line in the file
        states: list[int] = []  # each face's _State
        table: list[_State] = []
        groups: list[str] = []  # object (or group) names, in order of first use
        obj_name, group_name, material, smooth = "", "", "", False
        seen_o = False
        dirty = True  # something a face depends on changed since the last _State

        def state() -> _State:  # what the next face is drawn with, as of now
            name = obj_name if seen_o else group_name
            return self._state(groups, name, material, smooth, (len(v), len(vt), len(vn)))

        for number, line in enumerate(text.splitlines(), start=1):
            head = line[:2]
            if head == "v ":
                v.append(line[2:])
                dirty = True
                continue
            if head == "f ":
                if dirty:
                    table.append(state())
                    dirty = False
                faces.append(line[2:])
                numbers.append(number)
                states.append(len(table) - 1)
                continue
            if head == "vt":
                vt.append(line[3:])
                dirty = True
                continue
            if head == "vn":
                vn.append(line[3:])
                dirty = True
                continue
            stripped = line.strip()
            if not stripped or stripped[0] == "#":
                continue
            word, rest = keyword(stripped)
            dirty = True
            if word == "v":  # a tab after v
                v.append(rest)
            elif word == "vt":
                vt.append(rest)
            elif word == "vn":
                vn.append(rest)
            elif word == "f":  # a tab after f
                table.append(state())
                faces.append(rest)
                numbers.append(number)
                states.append(len(table) - 1)
            elif word == "o":
                obj_name, seen_o = rest, True
            elif word == "g":
                group_name = rest
            elif word == "usemtl":
                material = rest
            elif word == "mtllib":
                self._mtllib(rest, number)
            elif word == "s":
                smooth = rest.lower() not in ("off", "0", "")
            elif word in ("l", "p"):
                self.notes["lines and points (only faces are drawn)"] = None
            elif word in ("curv", "curv2", "surf", "cstype"):
                self.notes["free-form curves and surfaces"] = None
        if not faces:
            raise self.fail("no faces: nothing to draw")
        positions, colours = self._positions(v)
        texcoords = self._floats(vt, 2, "texture coordinate (vt)", pad=True)
        normals = self._floats(vn, 3, "normal (vn)")
        corners, counts = self._corners(faces, numbers)
        if (counts < 3).any():
            self.notes["faces with fewer than three corners"] = None
        state_of_face = np.array(states, dtype=np.int64)
        line_of_corner = np.repeat(np.arange(len(faces)), counts)
        # Relative (negative) indices count back from the vertices defined so far.
        before = np.array([s.defined for s in table], dtype=np.int64)[state_of_face]
        resolved = self._resolve(
            corners, before[line_of_corner], line_of_corner, numbers, (len(v), len(vt), len(vn))
        )
        smooth_face = np.array([s.smooth for s in table], dtype=bool)[state_of_face]
        keys = [(s.group, s.material) for s in table]
        pair_of_state = {key: i for i, key in enumerate(dict.fromkeys(keys))}
        pair_of_face = np.array([pair_of_state[k] for k in keys], dtype=np.int64)[state_of_face]
        pairs = list(pair_of_state)
        nodes = [ModelNode(name=name or "default") for name in groups]
        for pair_index in np.unique(pair_of_face).tolist():
            group, material_name = pairs[pair_index]
            picked = pair_of_face == pair_index
            mesh = self._mesh(
                resolved[picked[line_of_corner]],
                counts[picked],
                smooth_face[picked],
                positions,
                colours,
                texcoords,
                normals,
            )
            if mesh is None:
                continue
            nodes[group].primitives.append(len(self.model.primitives))
            self.model.primitives.append(
                ModelPrimitive(mesh, self._material(material_name), material_name)
            )
        for node in nodes:
            self.model.roots.append(len(self.model.nodes))
            self.model.nodes.append(node)
        if not self.model.primitives:
            raise self.fail("no face has three corners: nothing to draw")
        self.model.warnings = list(self.notes)
        return self.model

    def _state(
        self,
        groups: list[str],
        group: str,
        material: str,
        smooth: bool,
        defined: tuple[int, int, int],
    ) -> _State:
        if group not in groups:
            groups.append(group)
        return _State(groups.index(group), material, smooth, defined)

    # ---- vertex data -----------------------------------------------------------------

    def _positions(self, lines: list[str]) -> tuple[np.ndarray, np.ndarray | None]:
        """Positions, and vertex colours where lines say ``v x y z r g b``."""
        if not lines:
            raise self.fail("no vertices (v lines)")
        widths = {len(lines[0].split()), len(lines[-1].split())}
        if widths == {6}:
            values = self._table(lines, 6, "vertex (v)")
            if values is not None:
                return values[:, :3].astype(np.float32), values[:, 3:6].astype(np.float32)
        values = self._floats(lines, 3, "vertex (v)")
        return values, None

    def _floats(self, lines: list[str], width: int, what: str, pad: bool = False) -> np.ndarray:
        """The first ``width`` numbers of each line (vt may give 1 or 3: padded with 0)."""
        if not lines:
            return np.zeros((0, width), dtype=np.float32)
        table = self._table(lines, None, what)
        if table is not None and table.shape[1] >= width:
            return np.ascontiguousarray(table[:, :width], dtype=np.float32)
        out = np.zeros((len(lines), width), dtype=np.float32)
        for i, line in enumerate(lines):  # ragged lines: rare, done one by one
            parts = line.split()
            if len(parts) < (1 if pad else width):
                raise self.fail(f"a {what} needs {width} numbers, found {line.strip()!r}")
            try:
                numbers = [float(p) for p in parts[:width]]
            except ValueError:
                raise self.fail(f"a {what} is not numbers: {line.strip()!r}") from None
            out[i, : len(numbers)] = numbers
        self._finite(out, what)
        return out

    def _table(self, lines: list[str], width: int | None, what: str) -> np.ndarray | None:
        """All lines as one (n, k) float array if every line holds k numbers, else None."""
        k = width or len(lines[0].split())
        if k == 0:
            return None
        try:
            values = np.fromstring("\n".join(lines), dtype=np.float64, sep=" ")
        except ValueError:  # the line-by-line path finds and names the bad line
            return None
        if values.size != k * len(lines):
            return None
        values = values.reshape(len(lines), k)
        self._finite(values, what)
        return values

    def _finite(self, values: np.ndarray, what: str) -> None:
        if not np.isfinite(values).all():
            raise self.fail(f"a {what} holds a number that is not finite (nan or inf)")

    # ---- faces -----------------------------------------------------------------------

    def _check_counts(self, data: bytes) -> None:
        """Refuse a file whose ``v`` and ``f`` lines alone are over the model limits, from
        a byte count of line starts, before a line is split: an 80 MB file of 10^7 faces
        used to build 2.1 GB of lists and arrays first."""
        positions = data.count(b"\nv ") + data.count(b"\nv\t") + data.startswith(b"v ")
        faces = data.count(b"\nf ") + data.count(b"\nf\t") + data.startswith(b"f ")
        limits = self.limits
        check_budget(self.path, "its position (v) count", positions, "max_model_vertices", limits)
        what = f"its index count ({faces:,} faces of at least 3 corners)"
        check_budget(self.path, what, 3 * faces, "max_model_indices", limits)

    def _check_corners(self, counts: np.ndarray) -> None:
        """Refuse polygons that fan into more triangle corners than the limit allows."""
        corners = 3 * int(np.maximum(counts - 2, 0).sum())
        check_budget(self.path, "its index count", corners, "max_model_indices", self.limits)

    def _corners(self, faces: list[str], numbers: list[int]) -> tuple[np.ndarray, np.ndarray]:
        """Every face corner's (v, vt, vn) as written (0: absent) and corners per face.

        The usual file writes every corner the same way (``v/vt/vn``, ``v//vn``, ``v/vt``
        or ``v``): then all of them are parsed by numpy at once. Mixed forms go one by one.
        """
        text = "\n".join(faces)
        raw = np.frombuffer(text.encode("utf-8"), dtype=np.uint8)
        space = (raw == 32) | (raw == 9) | (raw == 10) | (raw == 13)
        starts = ~space & np.concatenate([[True], space[:-1]])
        line = np.cumsum(raw == 10, dtype=np.int32)  # half of int64's bytes a character
        counts = np.bincount(line[starts], minlength=len(faces)).astype(np.int64)
        del line, space
        self._check_corners(counts)
        total = int(counts.sum())
        slashes = text.count("/")
        doubles = text.count("//")
        out = np.zeros((total, 3), dtype=np.int64)
        try:
            if slashes == 0:
                out[:, 0] = _integers(text, total)
            elif doubles == total and slashes == 2 * total:
                pairs = _integers(text.replace("//", " "), 2 * total).reshape(-1, 2)
                out[:, 0], out[:, 2] = pairs[:, 0], pairs[:, 1]
            elif doubles == 0 and slashes == 2 * total:
                out[:] = _integers(text.replace("/", " "), 3 * total).reshape(-1, 3)
            elif doubles == 0 and slashes == total:
                out[:, :2] = _integers(text.replace("/", " "), 2 * total).reshape(-1, 2)
            else:
                raise ValueError("mixed corner forms")
        except ValueError:
            out = self._corners_one_by_one(faces, numbers, total)
        return out, counts

    def _corners_one_by_one(self, faces: list[str], numbers: list[int], total: int) -> np.ndarray:
        """Mixed corner forms (v/vt here, v//vn there), or a mistake to find and name."""
        out = np.zeros((total, 3), dtype=np.int64)
        i = 0
        for face, number in zip(faces, numbers, strict=True):
            for token in face.split():
                parts = token.split("/")
                if len(parts) > 3:
                    raise self.fail(f"face corner {token!r} is not v/vt/vn", number)
                for j, part in enumerate(parts):
                    if part:
                        try:
                            out[i, j] = int(part)
                        except ValueError:
                            message = f"face corner {token!r} is not v/vt/vn numbers"
                            raise self.fail(message, number) from None
                i += 1
        return out

    def _resolve(
        self,
        corners: np.ndarray,
        before: np.ndarray,
        line_of_corner: np.ndarray,
        numbers: list[int],
        totals: tuple[int, int, int],
    ) -> np.ndarray:
        """0-based indices (-1: absent), every one checked against what the file defines."""
        resolved = np.where(corners < 0, corners + before, corners - 1)
        resolved[corners == 0] = -1
        if (corners[:, 0] == 0).any():
            at = int(np.flatnonzero(corners[:, 0] == 0)[0])
            line = numbers[int(line_of_corner[at])]
            raise self.fail("a face corner has no vertex index", line)
        names = ("vertex", "texture coordinate", "normal")
        for axis in range(3):
            present = corners[:, axis] != 0
            column = resolved[:, axis]
            bad = present & ((column < 0) | (column >= totals[axis]))
            if bad.any():
                at = int(np.flatnonzero(bad)[0])
                raise self.fail(
                    f"a face uses {names[axis]} {int(corners[at, axis])}, but "
                    f"{totals[axis]} are defined",
                    numbers[int(line_of_corner[at])],
                )
        return resolved

    def _mesh(
        self,
        resolved: np.ndarray,
        counts: np.ndarray,
        smooth_face: np.ndarray,
        positions: np.ndarray,
        colours: np.ndarray | None,
        texcoords: np.ndarray,
        normals: np.ndarray,
    ) -> MeshData | None:
        """One primitive: its faces fanned into triangles, corners welded into vertices."""
        triangles = fan(counts)
        if triangles.size == 0:
            return None
        # A corner's vertex is its (v, vt, vn); corners of a flat face with no normal of
        # its own are never shared with another face, so its computed normal stays flat.
        sizes = np.array([positions.shape[0], texcoords.shape[0], normals.shape[0]]) + 1
        key = ((resolved[:, 0] + 1) * sizes[1] + resolved[:, 1] + 1) * sizes[2] + resolved[:, 2] + 1
        face_of_corner = np.repeat(np.arange(counts.size), counts)
        flat = (resolved[:, 2] < 0) & ~smooth_face[face_of_corner]
        if flat.any():
            key = np.where(flat, -1 - np.arange(key.size), key)
        unique_keys, first, inverse = np.unique(key, return_index=True, return_inverse=True)
        unique = resolved[first]
        indices = inverse.reshape(-1)[triangles].astype(np.uint32)
        weld = np.where(flat[first], -1 - face_of_corner[first], unique[:, 0])
        del unique_keys
        v_index = unique[:, 0]
        mesh_positions = positions[v_index]
        mesh_colours = None if colours is None else colours[v_index]
        has_uv = unique[:, 1] >= 0
        uv = np.zeros((unique.shape[0], 2), dtype=np.float32)
        if has_uv.any():
            uv[has_uv] = texcoords[unique[has_uv, 1]]
        has_normal = unique[:, 2] >= 0
        mesh_normals = np.zeros((unique.shape[0], 3), dtype=np.float32)
        if has_normal.any():
            mesh_normals[has_normal] = normals[unique[has_normal, 2]]
        if not has_normal.all():
            _, groups = np.unique(weld, return_inverse=True)
            computed = geometry.smooth_normals(mesh_positions, indices, groups=groups.reshape(-1))
            mesh_normals[~has_normal] = computed[~has_normal]
        return build_mesh(
            mesh_positions,
            mesh_normals,
            uv if has_uv.any() else None,
            mesh_colours,
            None,
            indices,
            flip_v=False,
            linear_colours=False,
        )

    # ---- materials -------------------------------------------------------------------

    def _material(self, name: str) -> int | None:
        if not name:
            return None
        index = self.materials.get(name)
        if index is None:
            self.notes[f"material {name!r}, which no MTL library defines"] = None
        return index

    def _mtllib(self, rest: str, line: int) -> None:
        """``mtllib a.mtl b.mtl``, or one name with spaces in it (common in the wild)."""
        if not rest:
            return
        candidates = [rest] if " " not in rest else [rest, *rest.split()]
        for candidate in candidates:
            key = resolve_relative(self.name, candidate, f"{self.path}:{line}: mtllib", uri=False)
            try:
                found = self.finder.find(key)
            except ResourceError:
                if candidate != rest or " " not in rest:
                    self.notes[f"MTL library {candidate!r} (not found: default materials)"] = None
                continue
            self._read_mtl(key, found)
            if candidate == rest:
                return

    def _read_mtl(self, key: str, path: Path) -> None:
        data = read_model_file(path)
        if path not in self.model.files:
            self.model.files.append(path)
        try:
            text = data.decode("utf-8-sig")
        except UnicodeDecodeError:
            text = data.decode("latin-1")
        current: ModelMaterial | None = None
        for number, raw in enumerate(text.splitlines(), start=1):
            stripped = raw.strip()
            if not stripped or stripped.startswith("#"):
                continue
            word, rest = keyword(stripped)
            word = word.lower()
            if word == "newmtl":
                current = ModelMaterial(name=rest, double_sided=True)
                current.uniforms = {"u_shininess": 32.0, "u_specular": 0.25}
                self.materials[rest] = len(self.model.materials)
                self.model.materials.append(current)
                continue
            if current is None:
                continue
            where = f"{path}:{number}"
            if word == "kd":
                r, g, b = _three(rest, where)
                current.colour = (r, g, b, current.colour[3])
            elif word in ("d", "tr"):
                value = _three(rest, where, count=1)[0]
                alpha = value if word == "d" else 1.0 - value
                if word == "tr" and alpha <= 0.0:
                    # "Tr 1" from MeshLab and others means opaque (they write opacity):
                    # read as transparency it would hide the whole material.
                    alpha = value
                alpha = float(np.clip(alpha, 0.0, 1.0))
                current.colour = (*current.colour[:3], alpha)
                current.blend = alpha < 1.0
            elif word == "ns":
                shininess = _three(rest, where, count=1)[0]
                current.uniforms["u_shininess"] = float(np.clip(shininess, 1.0, 256.0))
            elif word == "ks":
                mean = float(np.mean(_three(rest, where)))
                current.uniforms["u_specular"] = float(np.clip(mean, 0.0, 1.0))
            elif word == "map_kd" or word in NORMAL_MAPS:
                texture = self._texture(key, rest, where)
                if texture is not None:
                    current.textures["u_diffuse" if word == "map_kd" else "u_bump"] = texture
            elif word in UNUSED_MAPS:
                self.notes[f"{word} maps"] = None

    def _texture(self, mtl: str, statement: str, where: str) -> str | None:
        """The asset key of a texture statement's file, its options skipped; None if absent.

        Exporters often write the artist's own absolute path (``C:\\Users\\...\\wood.png``);
        such a path is never followed, but a file of the same name beside the MTL is used,
        as other loaders do. A texture found nowhere is named in the warnings.
        """
        parts = statement.split()
        i = 0
        while i < len(parts) and parts[i].lower() in TEXTURE_OPTIONS:
            i += 1 + TEXTURE_OPTIONS[parts[i].lower()]
        filename = " ".join(parts[i:])
        if not filename:
            raise ResourceError(f"{where}: a texture statement with no file name")
        if not filename.lower().endswith(IMAGE_SUFFIXES):
            self.notes[f"texture {filename!r} (not a PNG or JPEG file)"] = None
            return None
        candidates: list[str] = []
        try:
            candidates.append(resolve_relative(mtl, filename, "texture", uri=False))
        except ResourceError:
            pass  # absolute or climbing out: only the name beside the MTL is tried
        leaf = filename.replace("\\", "/").rsplit("/", 1)[-1]
        candidates.append(resolve_relative(mtl, leaf, "texture", uri=False))
        for key in dict.fromkeys(candidates):
            try:
                self.finder.find(key)
            except ResourceError:
                continue
            return key
        self.notes[f"texture {filename!r} (not found beside the MTL: drawn without it)"] = None
        return None


def fan(counts: np.ndarray) -> np.ndarray:
    """Triangle corner indices fanning each polygon of ``counts[i]`` corners from its first.

    Corners are numbered in file order, polygon after polygon; polygons with fewer than
    three corners give none. Convex polygons (what exporters write) come out right.
    """
    counts = np.asarray(counts, dtype=np.int64)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]) if counts.size else counts
    per = np.maximum(counts - 2, 0)
    total = int(per.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64)
    face = np.repeat(np.arange(counts.size), per)
    first = np.concatenate([[0], np.cumsum(per)[:-1]])
    k = np.arange(total) - first[face] + 1
    base = starts[face]
    return np.stack([base, base + k, base + k + 1], axis=1).reshape(-1)


def _integers(text: str, count: int) -> np.ndarray:
    """``count`` whitespace-separated integers, or ValueError (then corners go one by one)."""
    values = np.fromstring(text, dtype=np.int64, sep=" ")
    if values.size != count:
        raise ValueError("not one number per corner")
    return values


def _three(rest: str, where: str, count: int = 3) -> tuple[float, ...]:
    parts = rest.split()
    if parts and parts[0].lower() in ("spectral", "xyz"):
        raise ResourceError(f"{where}: {parts[0]} colours are not supported (give r g b)")
    try:
        values = [float(p) for p in parts[:count]]
    except ValueError:
        raise ResourceError(f"{where}: expected {count} numbers, found {rest!r}") from None
    if not values or not all(np.isfinite(values)):
        raise ResourceError(f"{where}: expected {count} numbers, found {rest!r}")
    while len(values) < count:  # "Kd 0.5" means grey
        values.append(values[-1])
    return tuple(values)


def keyword(statement: str) -> tuple[str, str]:
    """``(keyword, the rest)`` of a stripped line: any run of spaces or tabs separates them.

    MeshLab writes ``newmtl<TAB>name<TAB><TAB>``; the rest keeps its inner spaces, so a
    name with spaces in it stays whole.
    """
    parts = statement.split(None, 1)
    return parts[0], parts[1].strip() if len(parts) > 1 else ""
