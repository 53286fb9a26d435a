"""The resource manager: one per GL context, caching by key, owning every GL object it made.

Passes ask for resources by key every frame (a dict look-up), so whatever the manager
swaps in (a reloaded program or texture) is what the next frame draws with.
"""

from __future__ import annotations

import logging
import re
import weakref
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Generic, TypeVar

import moderngl
import numpy as np

from engine.components import Mesh
from engine.errors import InputError, ResourceError, ShaderError
from engine.render.samplers import make_sampler
from engine.render.target import OffscreenTarget
from engine.resources import glsl, images, meshes
from engine.resources.cube_faces import CubeFaces, find_cube_faces
from engine.resources.finder import AssetFinder, inside, relative_path
from engine.resources.ibl import BAKE_PROGRAMS, LUT_BYTES, EnvironmentMaps, IblBaker
from engine.resources.input_policy import InputLimits, MiB, limit_hint
from engine.resources.models import ModelData, load_model, split_embedded_key
from engine.resources.models.files import decode_image
from engine.resources.shader_check import StageCompiler
from engine.resources.terrain_chunks import TerrainChunks, build_chunks
from engine.resources.usage import ResourceKeys
from engine.resources.vertex_arrays import make_vertex_array
from engine.signal_safety import signals_deferred

log = logging.getLogger(__name__)

GL_TEXTURE_CUBE_MAP_SEAMLESS = 0x884F
PRIMITIVE_MODES = {
    "triangles": moderngl.TRIANGLES,
    "triangle_strip": moderngl.TRIANGLE_STRIP,
    "lines": moderngl.LINES,
    "points": moderngl.POINTS,
    "line_strip": moderngl.LINE_STRIP,
    "line_loop": moderngl.LINE_LOOP,
}
CHUNKS_PREFIX = "chunks|"  # the cache key of a terrain's chunked mesh: prefix + Mesh.key()
SHADER_STAGES: tuple[tuple[str, str], ...] = (
    ("vertex_shader", ".vert"),
    ("geometry_shader", ".geom"),
    ("fragment_shader", ".frag"),
)
_STAGE_HEADER = re.compile(r"^(vertex_shader|geometry_shader|fragment_shader)\s*$")
# Keys of textures the engine draws at run time rather than loads (``probe:<entity>``, a
# probe's cube map; ``reflection:<entity>``, a water plane's mirrored view; ``depth:<view>``,
# a view's opaque depth). A material names a probe's cube map like a file's: the manager
# hands out whatever the probe pass last drew into it.
DYNAMIC_PREFIXES = ("probe:", "reflection:", "depth:")
PALETTE_PREFIX = "skin:"  # a skinned part's joint palette, written by engine.skinning
MAX_PALETTE = 256  # joints a palette holds before its first write (engine.resources.models)


@dataclass
class GpuMesh:
    """Uploaded geometry; vertex arrays are made per program and dropped when it changes.

    ``centre`` and ``radius`` bound every vertex (a sphere in the mesh's own space), for
    culling; ``low`` and ``high`` are its axis-aligned box.
    """

    vbo: moderngl.Buffer
    ibo: moderngl.Buffer | None
    vertex_count: int
    index_count: int
    mode: int
    vertex_arrays: dict[str, moderngl.VertexArray] = field(default_factory=dict)
    centre: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius: float = 0.0
    low: tuple[float, float, float] = (0.0, 0.0, 0.0)
    high: tuple[float, float, float] = (0.0, 0.0, 0.0)
    # A second UV set (a model's TEXCOORD_1), its own buffer: most meshes have none.
    uv1: moderngl.Buffer | None = None
    # A skinned mesh's joint numbers and weights (8 floats a vertex), its own buffer too.
    skin: moderngl.Buffer | None = None


@dataclass
class TerrainMesh:
    """A heightmap mesh cut into chunks (:mod:`engine.resources.terrain_chunks`).

    ``gpu.vbo`` is the full-detail mesh's vertices, shared by every level of detail. With
    ``indirect`` (OpenGL 4.3+) ``gpu.ibo`` holds every chunk pattern and a frame draws its
    chunks with one indirect multi-draw; without, ``gpu.ibo`` is a buffer the pass rewrites
    with the frame's indices (full detail fits) and draws once.
    """

    chunks: TerrainChunks
    gpu: GpuMesh
    indirect: bool
    serial: int = 0  # which build of this manager it is: a reloaded heightmap's is new


@dataclass
class ProgramEntry:
    program: moderngl.Program
    files: list[Path]
    generation: int = 0


@dataclass
class ModelEntry:
    """A model file's CPU data, the files it was read from, and how often it was reloaded."""

    data: ModelData
    files: list[Path]
    generation: int = 0


TextureT = TypeVar("TextureT", moderngl.Texture, moderngl.TextureCube)


@dataclass
class TextureEntry(Generic[TextureT]):
    texture: TextureT
    files: list[Path]
    nbytes: int


@dataclass
class DynamicEntry:
    """A target or cube map drawn at run time, and the frame it was last drawn for."""

    value: OffscreenTarget | moderngl.TextureCube
    size: tuple[int, int]
    depth_texture: bool = False
    drawn_for: weakref.ref | None = None  # the frame (any object) that drew it last

    @property
    def nbytes(self) -> int:
        width, height = self.size
        if isinstance(self.value, moderngl.TextureCube):
            return width * height * 4 * 6 * 4 // 3  # RGBA8, six faces, mipmaps
        return width * height * 8  # RGBA8 colour and a 24+8-bit depth buffer


def is_dynamic(name: str) -> bool:
    """True for a key of a texture drawn at run time (see ``DYNAMIC_PREFIXES``)."""
    return name.startswith(DYNAMIC_PREFIXES)


class ResourceManager:
    """Load, cache, reload and release textures, cube maps, meshes and shader programs.

    It also owns what passes draw at run time and other passes read (a probe's cube map,
    a reflection's target, a view's depth): :meth:`render_target` and
    :meth:`dynamic_cubemap` make them by key, and a material names a probe's cube map as
    it would a folder of faces, so passes meet through these keys and never import
    each other.
    """

    def __init__(
        self,
        ctx: moderngl.Context,
        assets: AssetFinder,
        shader_roots: Sequence[str | Path],
        anisotropy: float | None = None,
        limits: InputLimits | None = None,
    ) -> None:
        self.ctx = ctx
        self.assets = assets
        # What one file may hold and decode to, with the driver's texture size limits.
        self.limits = InputLimits.for_context(ctx) if limits is None else limits
        self.anisotropy = default_anisotropy(ctx) if anisotropy is None else float(anisotropy)
        self.shader_roots = [Path(r).resolve() for r in shader_roots]
        self._textures: dict[tuple[str, bool], TextureEntry[moderngl.Texture]] = {}
        self._cubemaps: dict[str, TextureEntry[moderngl.TextureCube]] = {}
        self._heightmaps: dict[str, np.ndarray] = {}
        self._heightmap_files: dict[str, Path] = {}  # what each was read from, to watch
        self._meshes: dict[str, GpuMesh] = {}
        self._terrains: dict[str, TerrainMesh] = {}
        self._terrain_builds = 0
        self._samplers: dict[tuple[Any, ...], moderngl.Sampler] = {}
        self._dynamic: dict[str, DynamicEntry] = {}
        self._palettes: dict[str, moderngl.Texture] = {}  # skin:<key> -> joint matrices
        self._placeholder: moderngl.TextureCube | None = None
        self._undrawn_warned: set[str] = set()
        # Image-based light by cube-map key (engine.resources.ibl), the BRDF table, the baker.
        self._environments: dict[str, EnvironmentMaps] = {}
        self._brdf_lut: moderngl.Texture | None = None
        self._baker: IblBaker | None = None
        self.ibl_bakes = 0  # environments baked so far (tests see a probe's rebake)
        # glMultiDrawElementsIndirect is core in OpenGL 4.3; older drivers rewrite indices.
        self.indirect_draws = ctx.version_code >= 430
        self._programs: dict[str, ProgramEntry] = {}
        self._buffers: dict[str, tuple[moderngl.Buffer, bytes]] = {}
        self._models: dict[str, ModelEntry] = {}
        # Grows on every model reload: the model system rebuilds parts when it changes.
        self.model_revision = 0
        self._stage_compiler = StageCompiler.for_context(ctx)
        self._closed = False
        # Bilinear filtering across cube faces; without it face edges show as seams.
        ctx.enable_direct(GL_TEXTURE_CUBE_MAP_SEAMLESS)

    # ---- textures -------------------------------------------------------------------

    def texture(self, name: str, repeat: bool = True) -> moderngl.Texture:
        """A mipmapped 2D texture from PNG/JPG/TGA, bottom row first as GL expects.

        A ``skin:`` key is a joint palette (:meth:`joint_palette`); identity joints until
        the skinning system has written it.
        """
        if name.startswith(PALETTE_PREFIX):
            palette = self._palettes.get(name)
            if palette is None:
                identity = np.tile(np.eye(4, dtype=np.float32)[:3], (MAX_PALETTE, 1, 1))
                palette = self.joint_palette(name, identity)
            return palette
        key = (name, repeat)
        entry = self._textures.get(key)
        if entry is None:
            self._check_open()
            if split_embedded_key(name) is not None:
                entry = TextureEntry(self._embedded_texture(name, repeat), [], 0)
            else:
                path = self.assets.find(name)
                entry = TextureEntry(self._upload_texture(path, repeat), [path], 0)
            entry.nbytes = _texture_bytes(entry.texture, mipmapped=True)
            self._textures[key] = entry
        return entry.texture

    def _embedded_texture(self, name: str, repeat: bool) -> moderngl.Texture:
        """An image held inside a model file (``models/crate.glb#image/0``).

        It has no file of its own: it is re-read when its model is reloaded.
        """
        found = split_embedded_key(name)
        assert found is not None
        model, index = found
        data = self.model(model)
        image = data.images[index].data if 0 <= index < len(data.images) else None
        if image is None:
            raise ResourceError(f"model {model!r} has no embedded image {index}")
        pixels = decode_image(image, f"{data.files[0]}: image {index}")
        height, width, components = pixels.shape
        texture = self.ctx.texture((width, height), components, np.flipud(pixels).tobytes())
        texture.repeat_x = texture.repeat_y = repeat
        texture.build_mipmaps()
        texture.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
        texture.anisotropy = self.anisotropy
        return texture

    def _upload_texture(self, path: Path, repeat: bool) -> moderngl.Texture:
        pixels = images.load_image(path, limits=self.limits)
        height, width, components = pixels.shape
        self._clear_gl_errors()
        texture = self.ctx.texture((width, height), components, np.flipud(pixels).tobytes())
        texture.repeat_x = texture.repeat_y = repeat
        texture.build_mipmaps()
        texture.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
        texture.anisotropy = self.anisotropy
        self._check_gl(f"{path}: uploading a {width}x{height} texture", texture)
        return texture

    def cube_faces(self, name: str) -> CubeFaces:
        """Where the six faces of the cube-map folder ``name`` are, and how to turn each.

        The folder's ``cubemap.toml`` says which file is which face; without one, the
        naming schemes of published packs are recognised (``engine.resources.cube_faces``).
        """
        return find_cube_faces(self.assets, name)

    def cube_face_paths(self, name: str) -> list[Path]:
        """The six face files of the cube-map folder ``name``, in GL order."""
        return list(self.cube_faces(name).paths)

    def cubemap(self, name: str) -> moderngl.TextureCube:
        """A cube map from a folder of six faces, uploaded in GL order with no flip.

        A dynamic key (``probe:<entity>``) gives the cube map that probe draws; until it
        has drawn one (its pass is off, say), a black placeholder, with one warning.
        """
        if is_dynamic(name):
            return self._dynamic_cube(name)
        entry = self._cubemaps.get(name)
        if entry is None:
            self._check_open()
            faces = self.cube_faces(name)
            texture = self._upload_cubemap(faces)
            entry = TextureEntry(texture, faces.files(), _texture_bytes(texture, mipmapped=True))
            self._cubemaps[name] = entry
        return entry.texture

    def _upload_cubemap(self, faces: CubeFaces) -> moderngl.TextureCube:
        pixels = images.load_cube_faces(faces.paths, self.limits)
        # A scheme made for another convention (Quake's up and dn) turns faces into GL's.
        pixels = [np.rot90(p, k) if k else p for p, k in zip(pixels, faces.turns, strict=True)]
        size = pixels[0].shape[0]
        # Top row first, no vertical flip: row 0 of each image lands at t = 0, as the
        # specification's face table (and every OpenGL skybox pack) expects.
        data = b"".join(face.tobytes() for face in pixels)
        del pixels  # the joined copy is all the upload needs
        self._clear_gl_errors()
        texture = self.ctx.texture_cube((size, size), 3, data)
        texture.build_mipmaps()
        texture.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
        self.ctx.enable_direct(GL_TEXTURE_CUBE_MAP_SEAMLESS)
        folder = faces.paths[0].parent
        self._check_gl(f"{folder}: uploading a {size}x{size} cube map", texture)
        return texture

    # ---- what passes draw at run time ------------------------------------------------

    def render_target(
        self, key: str, size: tuple[int, int], depth_texture: bool = False
    ) -> OffscreenTarget:
        """The target registered as ``key``, made (or remade at a new size) on demand.

        Owned by the manager, counted in :meth:`stats` and released by :meth:`close` or
        :meth:`release_dynamic`.
        """
        size = (max(1, int(size[0])), max(1, int(size[1])))
        entry = self._dynamic.get(key)
        if entry is not None and isinstance(entry.value, OffscreenTarget):
            if entry.size == size and entry.depth_texture == depth_texture:
                return entry.value
        self._check_open()
        self.release_dynamic(key)
        target = OffscreenTarget(self.ctx, size, depth_texture=depth_texture)
        self._dynamic[key] = DynamicEntry(target, size, depth_texture)
        return target

    def dynamic_cubemap(self, key: str, size: int) -> moderngl.TextureCube:
        """The cube map registered as ``key`` (``probe:<entity>``), ``size`` texels a side.

        RGBA8 with a mipmap chain (the drawer rebuilds it after each update), filtered
        trilinearly and seamlessly like the cube maps loaded from files.
        """
        entry = self._dynamic.get(key)
        if entry is not None and isinstance(entry.value, moderngl.TextureCube):
            if entry.size == (size, size):
                return entry.value
        self._check_open()
        limit = int(self.ctx.info.get("GL_MAX_CUBE_MAP_TEXTURE_SIZE", 2048))
        if not 1 <= size <= limit:
            raise ResourceError(f"cube map {key!r}: size {size} is outside 1..{limit}")
        self.release_dynamic(key)
        cube = self.ctx.texture_cube((size, size), 4)
        black = bytes(size * size * 4)
        for face in range(6):  # black, not whatever the driver's memory held
            cube.write(face, black)
        cube.build_mipmaps()  # allocates the chain; the drawer fills and rebuilds it
        cube.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
        self._dynamic[key] = DynamicEntry(cube, (size, size))
        self._undrawn_warned.discard(key)
        return cube

    def mark_drawn(self, key: str, frame: object) -> None:
        """Say that ``key`` now holds what ``frame`` needs (a reflection of its view)."""
        entry = self._dynamic.get(key)
        if entry is None:
            raise ResourceError(f"no dynamic texture {key!r} to mark; known: {self.dynamic_keys()}")
        entry.drawn_for = weakref.ref(frame)

    def drawn_for(self, key: str, frame: object) -> OffscreenTarget | None:
        """The target ``key`` if it was drawn for ``frame``, else None (stale or absent).

        A reflection drawn for the last frame, or for another view, would show the wrong
        picture: the reader falls back to what it draws without it.
        """
        entry = self._dynamic.get(key)
        if entry is None or entry.drawn_for is None or entry.drawn_for() is not frame:
            return None
        return entry.value if isinstance(entry.value, OffscreenTarget) else None

    def dynamic_keys(self) -> list[str]:
        return list(self._dynamic)

    def release_dynamic(self, key: str) -> None:
        """Release what is registered as ``key`` (nothing if there is none)."""
        entry = self._dynamic.pop(key, None)
        if entry is not None:
            entry.value.release()
        self.release_environment(key)

    def _dynamic_cube(self, name: str) -> moderngl.TextureCube:
        entry = self._dynamic.get(name)
        if entry is not None and isinstance(entry.value, moderngl.TextureCube):
            return entry.value
        if name not in self._undrawn_warned:
            self._undrawn_warned.add(name)
            log.warning(
                "cube map %r has not been drawn yet (is the reflection_probes pass on?): "
                "black until it is",
                name,
            )
        if self._placeholder is None:
            self._check_open()
            self._placeholder = self.ctx.texture_cube((1, 1), 4, bytes(4 * 6))
        return self._placeholder

    def sampler(
        self,
        filter: tuple[int, int] = (moderngl.LINEAR, moderngl.LINEAR),
        repeat: bool = True,
        anisotropy: float = 1.0,
    ) -> moderngl.Sampler:
        """A shared sampler object: filtering chosen per use, not per texture.

        Bound to a texture unit (``sampler.use(unit)``) after the texture, it overrides the
        texture's own filter for the draws that follow, until ``sampler.clear(unit)``. One
        cube map can so be sampled bilinearly from level 0 where the sky magnifies it and
        trilinearly where the water minifies it (on llvmpipe a full-screen sky costs 7.4
        instead of 18 ms at 1280 x 720 that way; tools/bench_shading.py).
        """
        minify, magnify = filter
        key = ((minify, magnify), bool(repeat), float(anisotropy))
        sampler = self._samplers.get(key)
        if sampler is None:
            self._check_open()
            sampler = self.ctx.sampler(
                filter=(minify, magnify), repeat_x=repeat, repeat_y=repeat, anisotropy=key[2]
            )
            self._samplers[key] = sampler
        return sampler

    def joint_palette(self, key: str, rows: np.ndarray) -> moderngl.Texture:
        """Write a skinned mesh's joint matrices (n, 3, 4: the top rows) to its palette.

        One RGBA32F texel a matrix row, three a joint, in one row of texels; read with
        ``texelFetch`` by ``shaders/include/skinning.vert.glsl``. Made once a key (at the
        size of the first write), then rewritten in place each frame.
        """
        data = np.ascontiguousarray(rows, dtype=np.float32).reshape(-1, 4)
        palette = self._palettes.get(key)
        if palette is None or palette.width < data.shape[0]:
            self._check_open()
            if palette is not None:
                palette.release()
            palette = self.ctx.texture((data.shape[0], 1), 4, dtype="f4")
            palette.filter = (moderngl.NEAREST, moderngl.NEAREST)
            self._palettes[key] = palette
        palette.write(data.tobytes(), viewport=(0, 0, data.shape[0], 1))
        return palette

    def release_palette(self, key: str) -> None:
        palette = self._palettes.pop(key, None)
        if palette is not None:
            palette.release()

    def texture_sampler(self, spec: str) -> moderngl.Sampler:
        """A shared sampler object for a wrap and filter spec (:mod:`engine.render.samplers`).

        A model file's samplers are per use of a texture, so they are bound beside the
        shared texture for a draw, never written into it.
        """
        key = ("spec", spec)
        sampler = self._samplers.get(key)
        if sampler is None:
            self._check_open()
            sampler = self._samplers[key] = make_sampler(self.ctx, spec, self.anisotropy)
        return sampler

    def texture_keys(self) -> list[tuple[str, bool]]:
        """The ``(name, repeat)`` keys of every cached 2D texture."""
        return list(self._textures)

    def texture_files(self, name: str, repeat: bool = True) -> list[Path]:
        return list(_cached(self._textures, (name, repeat), "texture").files)

    def cubemap_names(self) -> list[str]:
        return list(self._cubemaps)

    def cubemap_files(self, name: str) -> list[Path]:
        return list(_cached(self._cubemaps, name, "cube map").files)

    def reload_texture(self, name: str, repeat: bool = True) -> moderngl.Texture:
        """Re-read a cached texture from disk and swap it in; on error keep the old one.

        Raises ResourceError naming the file when the image is missing or unreadable (for
        example half-written); the cache then still holds the last good texture.
        """
        key = (name, repeat)
        old = _cached(self._textures, key, "texture")
        if split_embedded_key(name) is not None:
            texture, files = self._embedded_texture(name, repeat), []
        else:
            path = self.assets.find(name)
            texture, files = self._upload_texture(path, repeat), [path]
        self._textures[key] = TextureEntry(texture, files, _texture_bytes(texture, mipmapped=True))
        old.texture.release()
        return texture

    def reload_cubemap(self, name: str) -> moderngl.TextureCube:
        """Re-read a cached cube map's six faces and swap it in; on error keep the old one."""
        old = _cached(self._cubemaps, name, "cube map")
        faces = self.cube_faces(name)
        texture = self._upload_cubemap(faces)
        nbytes = _texture_bytes(texture, mipmapped=True)
        self._cubemaps[name] = TextureEntry(texture, faces.files(), nbytes)
        old.texture.release()
        self.release_environment(name)  # its light is baked again from the new faces
        return texture

    # ---- image-based light -------------------------------------------------------------

    def environment(self, name: str) -> EnvironmentMaps:
        """The irradiance and prefiltered cubes of cube map ``name`` (a folder or a probe's
        ``probe:<entity>``), baked on the GPU on first use."""
        maps = self._environments.get(name)
        if maps is None:
            maps = self._environments[name] = self._bake(name, None)
        elif maps.programs != self._bake_programs():
            self._bake(name, maps)  # a bake shader was saved while playing: bake again
        return maps

    def environment_changed(self, name: str) -> None:
        """Cube map ``name`` was drawn again (a probe): bake its light again now, into the
        same cubes (draws already prepared this frame hold them), if anything uses it."""
        maps = self._environments.get(name)
        if maps is not None:
            self._bake(name, maps)

    def _bake(self, name: str, into: EnvironmentMaps | None) -> EnvironmentMaps:
        self._check_open()
        source = self.cubemap(name)
        self._clear_gl_errors()
        maps = self._ibl_baker().bake(source, srgb=True, into=into)  # 8-bit skies hold sRGB
        self._check_gl(f"baking the image-based light of cube map {name!r}")
        maps.programs = self._bake_programs()
        self.ibl_bakes += 1
        return maps

    def release_environment(self, name: str) -> None:
        """Release ``name``'s baked light (its cube map was reloaded or went away)."""
        maps = self._environments.pop(name, None)
        if maps is not None:
            maps.release()

    @property
    def has_brdf_lut(self) -> bool:
        return self._brdf_lut is not None

    def brdf_lut(self) -> moderngl.Texture:
        """The split-sum BRDF table, made once on the GPU."""
        if self._brdf_lut is None:
            self._check_open()
            self._brdf_lut = self._ibl_baker().brdf_lut()
        return self._brdf_lut

    def _bake_programs(self) -> tuple[int, ...]:
        """The bake programs' generations: a hot reload of one changes them."""
        return tuple(self.program_generation(name) for name in BAKE_PROGRAMS)

    def _ibl_baker(self) -> IblBaker:
        if self._baker is None:
            self._baker = IblBaker(self.ctx, self.program)
        return self._baker

    # ---- heightmaps and meshes --------------------------------------------------------

    def heightmap(self, name: str) -> np.ndarray:
        """Heights (rows = z, columns = x) in 8-bit units, from ``.raw`` or grayscale PNG."""
        heights = self._heightmaps.get(name)
        if heights is None:
            path = self.assets.find(name)
            heights = images.load_heightmap(path, self.limits)
            self._heightmaps[name] = heights
            self._heightmap_files[name] = path
        return heights

    def heightmap_names(self) -> list[str]:
        return list(self._heightmaps)

    def heightmap_files(self, name: str) -> list[Path]:
        _cached(self._heightmaps, name, "heightmap")
        return [self._heightmap_files[name]]

    def reload_heightmap(self, name: str) -> np.ndarray:
        """Re-read a cached heightmap and swap it in; on error keep the old one and raise.

        The meshes and terrains built from the old heights are released here, before the
        next frame: the terrain pass looks its terrain up every frame, so it is cut into
        chunks again from the new heights on first use, as at start-up.
        """
        _cached(self._heightmaps, name, "heightmap")
        path = self.assets.find(name)
        heights = images.load_heightmap(path, self.limits)  # raises: the old one stays
        built = [k for k in self._meshes if _heightmap_source(k) == name]
        if built:  # its meshes are rebuilt from these heights: over budget, keep the old
            self._heightmap_files[name] = path
            self._check_heightmap_budget(name, heights.shape)
        self._heightmaps[name] = heights
        self._heightmap_files[name] = path
        for key in built:
            _release_mesh(self._meshes.pop(key))
            self._terrains.pop(key, None)
        return heights

    # ---- models -----------------------------------------------------------------------

    def model(self, name: str) -> ModelData:
        """A model file's node tree, primitives and materials (CPU data, read once).

        What the file uses that Tarn does not draw is logged once, as one warning.
        """
        entry = self._models.get(name)
        if entry is None:
            self._check_open()
            data = load_model(self.assets, name, self.limits)
            if data.warnings:
                log.warning("%s: not drawn: %s", data.files[0], "; ".join(data.warnings))
            entry = ModelEntry(data, list(data.files))
            self._models[name] = entry
        return entry.data

    def model_names(self) -> list[str]:
        return list(self._models)

    def model_files(self, name: str) -> list[Path]:
        return list(_cached(self._models, name, "model").files)

    def model_generation(self, name: str) -> int:
        return _cached(self._models, name, "model").generation

    def reload_model(self, name: str) -> ModelData:
        """Re-read a cached model and swap it in; on error keep the old one and raise."""
        return self.replace_model(name, self.read_model(name))

    def read_model(self, name: str) -> ModelData:
        """Read a cached model's file again without touching the cache or GL.

        Safe on a worker thread (the hot reloader parses there, so a big file never
        holds up a frame); :meth:`replace_model` then swaps the result in, between frames.
        """
        _cached(self._models, name, "model")
        return load_model(self.assets, name, self.limits)

    def replace_model(self, name: str, data: ModelData) -> ModelData:
        """Swap in a model read by :meth:`read_model` (on the GL thread, between frames).

        Its GPU meshes and embedded textures are released and rebuilt from the new data on
        first use; :attr:`model_revision` grows, so the model system rebuilds the parts.
        """
        old = _cached(self._models, name, "model")
        if data.warnings and data.warnings != old.data.warnings:
            log.warning("%s: not drawn: %s", data.files[0], "; ".join(data.warnings))
        self._models[name] = ModelEntry(data, list(data.files), old.generation + 1)
        prefix = f"model|{name}|"
        for key in [k for k in self._meshes if k.startswith(prefix)]:
            _release_mesh(self._meshes.pop(key))
        embedded = [k for k in self._textures if (split_embedded_key(k[0]) or ("",))[0] == name]
        for texture_key in embedded:
            self._textures.pop(texture_key).texture.release()
        self.model_revision += 1
        return data

    def mesh(self, mesh: Mesh) -> GpuMesh:
        """Upload (once) the geometry a :class:`Mesh` component describes."""
        key = mesh.key()
        gpu = self._meshes.get(key)
        if gpu is None:
            self._check_open()
            data = self.build_mesh_data(mesh)
            self._clear_gl_errors()
            gpu = self._upload_mesh(data)
            del data
            self._check_gl(f"{_mesh_name(mesh)}: uploading the mesh buffers", gpu.vbo, gpu.ibo)
            self._meshes[key] = gpu
        return gpu

    def rewrite_vertices(self, mesh: Mesh, data: meshes.MeshData) -> None:
        """Write new vertices (same count, same layout) over ``mesh``'s uploaded ones.

        For geometry that changes shape each frame (a model part's animated morph
        targets): the buffer is kept, only its bytes change.
        """
        gpu = self.mesh(mesh)
        if data.vertex_count != gpu.vertex_count:
            raise ResourceError(
                f"{_mesh_name(mesh)}: {data.vertex_count} vertices for a mesh of {gpu.vertex_count}"
            )
        gpu.vbo.write(data.interleaved().tobytes())

    def build_mesh_data(self, mesh: Mesh) -> meshes.MeshData:
        params = dict(mesh.params)
        try:
            if mesh.kind == "quad":
                return meshes.quad()
            if mesh.kind == "cube":
                return meshes.cube()
            if mesh.kind == "circles":  # the light-radii debug view's three great circles
                return meshes.circles(int(params.get("segments", 64)))
            if mesh.kind == "sphere":
                return meshes.sphere(int(params.get("segments", 48)), int(params.get("rings", 24)))
            if mesh.kind == "model":
                return self._model_primitive(mesh)
            if mesh.kind == "heightmap":
                heights, cell, scale, uv = self._heightmap_params(mesh)
                return meshes.heightmap(heights, cell, scale, uv)
        except (TypeError, ValueError) as exc:
            raise ResourceError(f"mesh {mesh.kind!r}: bad parameter ({exc})") from exc
        raise ResourceError(
            f"unknown mesh kind {mesh.kind!r}; expected one of: quad, cube, sphere, heightmap, "
            "model"
        )

    def _model_primitive(self, mesh: Mesh) -> meshes.MeshData:
        if not mesh.source:
            raise ResourceError("a model mesh needs a source file")
        primitives = self.model(mesh.source).primitives
        index = int(mesh.params.get("primitive", 0))
        if not 0 <= index < len(primitives):
            raise ResourceError(
                f"model {mesh.source!r} has {len(primitives)} primitives, not one numbered {index}"
            )
        return primitives[index].mesh

    def _heightmap_params(self, mesh: Mesh) -> tuple[np.ndarray, float, float, float]:
        """Heights, cell size, height scale and texture scale of a heightmap mesh."""
        if not mesh.source:
            raise ResourceError("a heightmap mesh needs a source file")
        params = mesh.params
        heights = self.heightmap(mesh.source)
        self._check_heightmap_budget(mesh.source, heights.shape)
        return (
            heights,
            float(params.get("cell_size", 16.0)),
            float(params.get("height_scale", 1.25)),
            float(params.get("uv_scale", 1.0 / 16.0)),
        )

    def _check_heightmap_budget(self, name: str, shape: tuple[int, ...]) -> None:
        """Refuse a heightmap whose mesh would pass the GPU budget, before it is built: the
        4097 x 4097 maximum peaked at 2.2 GB building 1.5 GiB of buffers, then the upload
        failed with GL_OUT_OF_MEMORY. A vertex is VERTEX_FLOATS floats; a cell two
        triangles of 32-bit indices (the terrain's full-detail index buffer)."""
        rows, cols = shape[0], shape[1]
        nbytes = rows * cols * meshes.VERTEX_FLOATS * 4 + (rows - 1) * (cols - 1) * 6 * 4
        budget = self.limits.heightmap_gpu_bytes
        if nbytes > budget:
            raise InputError(
                self._heightmap_files.get(name, Path(name)),
                f"a {cols}x{rows} heightmap makes {nbytes / MiB:,.0f} MiB of vertex and index "
                f"buffers, over the {budget / MiB:,.0f} MiB GPU budget for one heightmap "
                f"({limit_hint('heightmap_gpu_bytes')} raises it)",
            )

    def terrain(self, mesh: Mesh) -> TerrainMesh:
        """The heightmap ``mesh`` cut into chunks with levels of detail, uploaded once.

        One vertex buffer (the full mesh: every level uses its normals and tangents) and
        one index buffer for all chunks; see :class:`TerrainMesh`.
        """
        key = CHUNKS_PREFIX + mesh.key()
        terrain = self._terrains.get(key)
        if terrain is not None:
            return terrain
        self._check_open()
        if mesh.kind != "heightmap":
            raise ResourceError(f"only a heightmap mesh can be cut into chunks, not {mesh.kind!r}")
        try:
            heights, cell, scale, uv = self._heightmap_params(mesh)
            data = meshes.heightmap(heights, cell, scale, uv, with_indices=False)
            chunks = build_chunks(heights * np.float32(scale), cell)
        except (TypeError, ValueError) as exc:
            raise ResourceError(f"mesh {mesh.kind!r} {mesh.source}: bad parameter ({exc})") from exc
        self._clear_gl_errors()
        vbo = self.ctx.buffer(data.interleaved().tobytes())
        if self.indirect_draws:
            ibo = self.ctx.buffer(chunks.indices.tobytes())
        else:
            ibo = self.ctx.buffer(reserve=3 * 4 * chunks.full_detail_triangles())
        self._check_gl(f"{_mesh_name(mesh)}: uploading the terrain's buffers", vbo, ibo)
        centre, radius, low, high = data.bounds()
        gpu = GpuMesh(
            vbo,
            ibo,
            data.vertex_count,
            chunks.indices.size,
            moderngl.TRIANGLES,
            {},
            centre,
            radius,
            low,
            high,
        )
        self._meshes[key] = gpu  # counted, released and re-bound to new programs as any mesh
        self._terrain_builds += 1
        terrain = TerrainMesh(chunks, gpu, self.indirect_draws, self._terrain_builds)
        self._terrains[key] = terrain
        return terrain

    def _upload_mesh(self, data: meshes.MeshData) -> GpuMesh:
        vbo = self.ctx.buffer(data.interleaved().tobytes())
        ibo = self.ctx.buffer(data.indices.tobytes()) if data.indices is not None else None
        mode = PRIMITIVE_MODES[data.primitive]
        count = int(data.indices.size) if data.indices is not None else data.vertex_count
        centre, radius, low, high = data.bounds()
        gpu = GpuMesh(vbo, ibo, data.vertex_count, count, mode, {}, centre, radius, low, high)
        if data.texcoords1 is not None:
            gpu.uv1 = self.ctx.buffer(np.ascontiguousarray(data.texcoords1, np.float32).tobytes())
        if data.joints is not None and data.weights is not None:
            skin = np.hstack([data.joints, data.weights]).astype(np.float32)
            gpu.skin = self.ctx.buffer(skin.tobytes())
        return gpu

    def vertex_array(self, mesh: Mesh, program_name: str) -> moderngl.VertexArray:
        """The vertex array binding ``mesh`` to the current program called ``program_name``.

        Its ``mode`` is the mesh's primitive, so ``vao.render()`` needs no argument.

        Cached per (mesh, program); rebuilt when the program was swapped by a reload, so the
        geometry itself survives every shader change.
        """
        return self.mesh_vertex_array(self.mesh(mesh), program_name)

    def mesh_vertex_array(self, gpu: GpuMesh, program_name: str) -> moderngl.VertexArray:
        """:meth:`vertex_array` for geometry already uploaded (a :class:`TerrainMesh`'s)."""
        program = self.program(program_name)
        vao = gpu.vertex_arrays.get(program_name)
        if vao is not None and vao.program is program:
            return vao
        if vao is not None:
            vao.release()
            del gpu.vertex_arrays[program_name]
        self._clear_gl_errors()
        # Its mode is the mesh's own primitive, so vao.render() needs no argument.
        content: list[tuple[Any, ...]] = [(gpu.vbo, *_vertex_format(program))]
        if gpu.uv1 is not None and "in_texcoord1" in program:
            content.append((gpu.uv1, "2f", "in_texcoord1"))
        if gpu.skin is not None and "in_joints" in program:
            content.append((gpu.skin, "4f 4f", "in_joints", "in_weights"))
        vao = make_vertex_array(self.ctx, program, content, gpu.ibo, gpu.mode)
        self._check_gl(
            lambda: f"{self._gpu_name(gpu)}: vertex array for program {program_name!r}", vao
        )
        gpu.vertex_arrays[program_name] = vao
        return vao

    # ---- programs --------------------------------------------------------------------

    def program(self, name: str) -> moderngl.Program:
        """The program ``name`` built from ``name.vert`` + ``name.frag`` (+ ``name.geom``).

        ``vertex@fragment`` names a program whose fragment stage comes from another file
        (``lit@debug/normals``: ``lit.vert`` with ``debug/normals.frag``), as the debug
        views draw any pass's geometry with their own shading. ``name#A,B`` is ``name``
        compiled with ``#define A`` and ``#define B`` in every stage: a variant with only
        the optional code it uses (the water's features), so code switched off costs
        nothing, as it would not if a uniform chose it (a CPU renderer runs both sides).
        """
        entry = self._programs.get(name)
        if entry is None:
            self._check_open()
            program, files = self.compile_program(name)
            entry = ProgramEntry(program, files)
            self._programs[name] = entry
        return entry.program

    def add_shader_roots(self, roots: Sequence[str | Path]) -> None:
        """Search these folders too, after the current ones (a plugin's own shaders)."""
        for root in roots:
            resolved = Path(root).resolve()
            if resolved not in self.shader_roots:
                self.shader_roots.append(resolved)

    def shader_path(self, filename: str) -> Path | None:
        """The first ``filename`` in the shader roots; never a file outside them.

        Program names come from scene files, so the same rules as asset paths apply: no
        absolute path, no ``..``, no symlink leading out of the roots.
        """
        try:
            relative = relative_path(filename, "shader", "shader roots")
        except ResourceError as exc:
            raise ShaderError(str(exc)) from None
        for root in self.shader_roots:
            candidate = root / relative
            if candidate.exists():  # a FIFO is found here and refused by the input policy
                if not inside(candidate, self.shader_roots):
                    raise ShaderError(
                        f"{candidate}: shader {filename!r} resolves to {candidate.resolve()}, "
                        "outside the shader roots"
                    )
                return candidate
        return None

    def compile_program(self, name: str) -> tuple[moderngl.Program, list[Path]]:
        """Compile a program from disk without caching it; raise ShaderError naming file:line."""
        sources: dict[str, glsl.ShaderSource] = {}
        base, _, defined = name.partition("#")
        defines = [d for d in defined.split(",") if d]
        for define in defines:
            if not _DEFINE.match(define):
                raise ShaderError(f"program {name!r}: {define!r} is not a GLSL macro name")
        vertex_name, _, fragment_name = base.partition("@")

        def stem(stage: str) -> str:
            return fragment_name if stage == "fragment_shader" and fragment_name else vertex_name

        for stage, suffix in SHADER_STAGES:
            path = self.shader_path(stem(stage) + suffix)
            if path is not None:
                sources[stage] = glsl.preprocess(path, self.shader_roots, self.limits)
        for required in ("vertex_shader", "fragment_shader"):
            if required not in sources:
                suffix = dict(SHADER_STAGES)[required]
                roots = ", ".join(str(r) for r in self.shader_roots)
                raise ShaderError(f"shader {stem(required)}{suffix} not found; searched: {roots}")
        if defines:
            sources = {stage: _with_defines(src, defines) for stage, src in sources.items()}
        texts = {stage: src.text for stage, src in sources.items()}
        with signals_deferred():  # a signal mid-compile can crash the driver: after it
            program = self._build_program(texts, sources)
        error = self._gl_error()
        if error is not None:
            program.release()
            names = ", ".join(str(s.files[0]) for s in sources.values() if s.files)
            first = next(iter(sources.values()))
            raise ShaderError(
                f"{names}: {error} building program {name!r}", [(str(first.files[0]), 0)]
            )
        files: list[Path] = []
        for src in sources.values():
            files += [f for f in src.files if f not in files]
        return program, files

    def _build_program(
        self, texts: dict[str, str], sources: dict[str, glsl.ShaderSource]
    ) -> moderngl.Program:
        """Compile and link; a compile or link error is a ShaderError naming file:line."""
        # Compile errors found first, stage by stage: moderngl leaks GL objects on them.
        stage_logs = self._stage_compiler.errors(texts) if self._stage_compiler else {}
        if stage_logs:
            message, locations = _map_stage_logs(stage_logs, sources)
            raise ShaderError(message, locations)
        self._clear_gl_errors()
        try:
            return self.ctx.program(
                vertex_shader=texts["vertex_shader"],
                geometry_shader=texts.get("geometry_shader"),
                fragment_shader=texts["fragment_shader"],
            )
        except moderngl.Error as exc:
            message, locations = _map_program_error(str(exc), sources)
            raise ShaderError(message, locations) from None

    def replace_program(
        self,
        name: str,
        program: moderngl.Program,
        files: list[Path],
        release_old: bool = True,
    ) -> moderngl.Program | None:
        """Swap in a new program for ``name`` and release the old one (hot reload).

        With ``release_old=False`` the old program is returned instead, and the caller owns
        it: a hot reloader keeps it until a frame has drawn with the new one, to swap it back
        if that frame fails.
        """
        old = self._programs.get(name)
        generation = old.generation + 1 if old else 0
        self._programs[name] = ProgramEntry(program, files, generation)
        if old is None:
            return None
        for gpu in self._meshes.values():
            vao = gpu.vertex_arrays.pop(name, None)
            if vao is not None:
                vao.release()
        if release_old:
            old.program.release()
            return None
        return old.program

    def program_generation(self, name: str) -> int:
        """How many times ``name`` was replaced: lets a caller see that a swap happened."""
        return _cached(self._programs, name, "program").generation

    def program_names(self) -> list[str]:
        return list(self._programs)

    def program_files(self, name: str) -> list[Path]:
        return list(_cached(self._programs, name, "program").files)

    # ---- uniform buffers ---------------------------------------------------------------

    def uniform_buffer(self, name: str, data: bytes) -> moderngl.Buffer:
        """The uniform buffer ``name`` holding ``data``; written only when ``data`` changed.

        For data every program shares (the frame's lights): one buffer per context,
        owned and released here like every other GL object.
        """
        entry = self._buffers.get(name)
        if entry is not None and entry[1] == data:
            return entry[0]
        if entry is None or entry[0].size != len(data):
            self._check_open()
            if entry is not None:
                entry[0].release()
            buffer = self.ctx.buffer(data, dynamic=True)
        else:
            buffer = entry[0]
            buffer.write(data)
        self._buffers[name] = (buffer, data)
        return buffer

    # ---- releasing what nothing uses ----------------------------------------------------

    def sweep(self, keep: ResourceKeys, among: ResourceKeys | None = None) -> ResourceKeys:
        """Release the meshes (with their vertex arrays), textures, cube maps and heightmaps
        that ``keep`` does not name; return the keys released.

        ``among`` limits the sweep to those keys (say, what the scene before a reload used,
        so resources a pass made for itself stay); ``None`` sweeps every cached one. Call it
        between frames: a pass resolves keys every frame, so nothing holds a released object.
        """

        scope = among or ResourceKeys()

        def dropped(cached: Iterable[str], kept: frozenset[str], within: frozenset[str]):
            return frozenset(k for k in cached if k not in kept and (among is None or k in within))

        def unused_mesh(key: str) -> bool:
            # A terrain's chunked mesh is cached as "chunks|<mesh key>": it goes with its mesh.
            mesh_key = key.removeprefix(CHUNKS_PREFIX)
            return mesh_key not in keep.meshes and (among is None or mesh_key in scope.meshes)

        meshes = frozenset(key for key in self._meshes if unused_mesh(key))
        textures = dropped({n for n, _ in self._textures}, keep.textures, scope.textures)
        cubes = dropped(self._cubemaps, keep.cubemaps, scope.cubemaps)
        heights = dropped(self._heightmaps, keep.heightmaps, scope.heightmaps)
        for key in meshes:
            _release_mesh(self._meshes.pop(key))
            self._terrains.pop(key, None)
        for texture_key in [k for k in self._textures if k[0] in textures]:
            self._textures.pop(texture_key).texture.release()
        for key in cubes:
            self._cubemaps.pop(key).texture.release()
        for key in heights:
            del self._heightmaps[key]
            self._heightmap_files.pop(key, None)
        released = ResourceKeys(meshes, textures, cubes, heights)
        if released:
            log.debug(
                "released %d meshes, %d textures, %d cube maps, %d heightmaps no longer used",
                len(meshes),
                len(textures),
                len(cubes),
                len(heights),
            )
        return released

    # ---- GL errors -------------------------------------------------------------------

    def _gl_error(self) -> str | None:
        """The first pending GL error (moderngl does not raise on most), clearing them all."""
        first: str | None = None
        for _ in range(8):  # each call clears one flag; a driver has a few at most
            error = self.ctx.error
            if error == "GL_NO_ERROR":
                break
            first = first or error
        return first

    def _clear_gl_errors(self) -> None:
        """Forget errors left by earlier GL calls, so an upload is not blamed for them."""
        stale = self._gl_error()
        if stale is not None:
            log.debug("a GL error was pending before an upload: %s", stale)

    def _check_gl(self, what: str | Callable[[], str], *made: Any) -> None:
        """Raise ResourceError naming ``what`` if the GL calls since the clear failed.

        ``made`` (what those calls created) is released first: a failed upload keeps nothing.
        ``what`` may be a function, so naming costs nothing unless there is an error.
        """
        error = self._gl_error()
        if error is None:
            return
        for obj in made:
            if obj is not None:
                obj.release()
        raise ResourceError(f"{what() if callable(what) else what} failed with {error}")

    def _gpu_name(self, gpu: GpuMesh) -> str:
        """How an error names uploaded geometry: the mesh key it is cached under."""
        key = next((k for k, g in self._meshes.items() if g is gpu), None)
        return f"mesh {key!r}" if key is not None else "a mesh"

    # ---- bookkeeping -----------------------------------------------------------------

    def _check_open(self) -> None:
        """After close() nothing may be made: it would never be released."""
        if self._closed:
            raise ResourceError("the resource manager was closed; nothing more can be loaded")

    def stats(self) -> dict[str, dict[str, int]]:
        """Counts and GPU bytes by kind: proof that nothing leaked."""
        textures = list(self._textures.values())
        cubes = list(self._cubemaps.values())
        vaos = sum(len(g.vertex_arrays) for g in self._meshes.values())
        mesh_bytes = sum(
            g.vbo.size + sum(b.size for b in (g.ibo, g.uv1, g.skin) if b is not None)
            for g in self._meshes.values()
        )
        return {
            "textures": {"count": len(textures), "bytes": sum(t.nbytes for t in textures)},
            "cubemaps": {"count": len(cubes), "bytes": sum(t.nbytes for t in cubes)},
            "meshes": {"count": len(self._meshes), "bytes": mesh_bytes},
            "vertex_arrays": {"count": vaos, "bytes": 0},
            "programs": {"count": len(self._programs), "bytes": 0},
            "uniform_buffers": {
                "count": len(self._buffers),
                "bytes": sum(b.size for b, _ in self._buffers.values()),
            },
            "samplers": {"count": len(self._samplers), "bytes": 0},
            "joint_palettes": {
                "count": len(self._palettes),
                "bytes": sum(p.width * 16 for p in self._palettes.values()),
            },
            "drawn_textures": {
                "count": len(self._dynamic) + (self._placeholder is not None),
                "bytes": sum(e.nbytes for e in self._dynamic.values()),
            },
            "environments": {
                "count": len(self._environments) + (self._brdf_lut is not None),
                "bytes": sum(m.nbytes for m in self._environments.values())
                + (LUT_BYTES if self._brdf_lut is not None else 0),
            },
            "heightmaps": {
                "count": len(self._heightmaps),
                "bytes": sum(h.nbytes for h in self._heightmaps.values()),
            },
            "models": {  # CPU data: vertex arrays and embedded image bytes
                "count": len(self._models),
                "bytes": sum(m.data.nbytes for m in self._models.values()),
            },
        }

    def gpu_bytes(self) -> int:
        cpu = ("heightmaps", "models")
        return sum(v["bytes"] for k, v in self.stats().items() if k not in cpu)

    def close(self) -> None:
        """Release every GL object this manager made; safe to call twice."""
        if self._closed:
            return
        for gpu in self._meshes.values():
            _release_mesh(gpu)
        for entry in self._textures.values():
            entry.texture.release()
        for cube_entry in self._cubemaps.values():
            cube_entry.texture.release()
        for program_entry in self._programs.values():
            program_entry.program.release()
        for buffer, _ in self._buffers.values():
            buffer.release()
        self._buffers.clear()
        for sampler in self._samplers.values():
            sampler.release()
        for key in list(self._dynamic):
            self.release_dynamic(key)
        for palette in self._palettes.values():
            palette.release()
        self._palettes.clear()
        if self._placeholder is not None:
            self._placeholder.release()
            self._placeholder = None
        self._release_ibl()
        self._meshes.clear()
        self._terrains.clear()
        self._samplers.clear()
        self._textures.clear()
        self._cubemaps.clear()
        self._programs.clear()
        self._heightmaps.clear()
        self._heightmap_files.clear()
        self._models.clear()
        self._closed = True

    def _release_ibl(self) -> None:
        for maps in self._environments.values():
            maps.release()
        self._environments.clear()
        if self._brdf_lut is not None:
            self._brdf_lut.release()
            self._brdf_lut = None
        if self._baker is not None:
            self._baker.release()
            self._baker = None

    def __enter__(self) -> ResourceManager:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


SOFTWARE_RENDERERS = ("llvmpipe", "softpipe", "swrast", "swiftshader")


def default_anisotropy(ctx: moderngl.Context) -> float:
    """8x anisotropic filtering on a GPU, where it is nearly free; off on a CPU renderer.

    Measured on llvmpipe at 1280x720: the demo takes about 185 ms a frame with 8x and
    about 78 ms without, while a GPU pays next to nothing for it.
    """
    renderer = str(ctx.info.get("GL_RENDERER", "")).lower()
    if any(name in renderer for name in SOFTWARE_RENDERERS):
        return 1.0
    return float(min(8.0, ctx.max_anisotropy))


_DEFINE = re.compile(r"^[A-Z_][A-Z0-9_]*$")


def _with_defines(source: glsl.ShaderSource, defines: list[str]) -> glsl.ShaderSource:
    """``source`` with ``#define`` lines after its ``#version`` line, which must stay first;
    they map to the version line, so a driver's log still names the right lines."""
    lines = source.text.split("\n")
    at = 1 if lines and lines[0].lstrip().startswith("#version") else 0
    origin = source.origins[at - 1] if at and source.origins else (Path("?"), 0)
    added = [f"#define {define} 1" for define in defines]
    return glsl.ShaderSource(
        text="\n".join([*lines[:at], *added, *lines[at:]]),
        origins=[*source.origins[:at], *[origin] * len(added), *source.origins[at:]],
        files=list(source.files),
    )


def _cached(table: dict, key: Any, kind: str) -> Any:
    """The cache entry for ``key``, or a ResourceError saying it was never loaded."""
    entry = table.get(key)
    if entry is None:
        raise ResourceError(f"no {kind} {key!r} is loaded; known: {sorted(map(str, table))}")
    return entry


def _release_mesh(gpu: GpuMesh) -> None:
    for vao in gpu.vertex_arrays.values():
        vao.release()
    gpu.vertex_arrays.clear()
    gpu.vbo.release()
    for extra in (gpu.uv1, gpu.skin):
        if extra is not None:
            extra.release()
    if gpu.ibo is not None:
        gpu.ibo.release()


def _heightmap_source(key: str) -> str | None:
    """The heightmap a mesh or terrain cache key was built from (``heightmap|<source>|...``)."""
    kind, _, rest = key.removeprefix(CHUNKS_PREFIX).partition("|")
    return rest.partition("|")[0] if kind == "heightmap" else None


def _mesh_name(mesh: Mesh) -> str:
    """How an error names a mesh: its source file if it has one, else its kind and key."""
    return mesh.source if mesh.source else f"mesh {mesh.key()!r}"


def _texture_bytes(texture: moderngl.Texture | moderngl.TextureCube, mipmapped: bool) -> int:
    width, height = texture.size
    faces = 6 if isinstance(texture, moderngl.TextureCube) else 1
    base = width * height * texture.components * faces
    return base * 4 // 3 if mipmapped else base


def _vertex_format(program: moderngl.Program) -> list[str]:
    """Buffer format naming only the attributes ``program`` uses; skip the others' bytes."""
    parts: list[str] = []
    names: list[str] = []
    for name, size in meshes.VERTEX_ATTRIBUTES:
        if name in program:
            parts.append(f"{size}f")
            names.append(name)
        else:
            parts.append(f"{size * 4}x")
    return [" ".join(parts), *names]


def _map_program_error(
    error: str, sources: dict[str, glsl.ShaderSource]
) -> tuple[str, list[tuple[str, int]]]:
    """Split moderngl's error text by stage and map each stage's log to file:line."""
    logs: dict[str, list[str]] = {}
    current: str | None = None
    for line in error.splitlines():
        header = _STAGE_HEADER.match(line.strip())
        if header:
            current = header.group(1)
            continue
        if current is not None and not line.startswith("==="):
            logs.setdefault(current, []).append(line)
    if not logs:  # a link error: no stage or line to point at
        names = ", ".join(str(s.files[0]) for s in sources.values() if s.files)
        detail = " ".join(
            ln.strip() for ln in error.splitlines()[1:] if ln.strip() and "===" not in ln
        )
        detail = detail.removeprefix("Program ").strip()
        first = next(iter(sources.values()))
        return f"{names}: link error: {detail}", [(str(first.files[0]), 0)]
    return _map_stage_logs({stage: "\n".join(lines) for stage, lines in logs.items()}, sources)


def _map_stage_logs(
    logs: dict[str, str], sources: dict[str, glsl.ShaderSource]
) -> tuple[str, list[tuple[str, int]]]:
    """Map each stage's compile log to ``file:line`` lines, stage by stage."""
    messages: list[str] = []
    locations: list[tuple[str, int]] = []
    for stage, log_text in logs.items():
        text, where = glsl.map_log(log_text, sources[stage])
        messages.append(text)
        locations += where
    return "\n".join(messages), locations
