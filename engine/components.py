"""Plain component dataclasses: CPU data and resource keys only, never GL objects.

Passes resolve the keys through the resource manager each frame (a dict look-up), so a
reloaded program or texture shows up at once and components stay serialisable.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Annotated, Any, ClassVar, Literal, TypeAlias, overload

import numpy as np

from engine import math3d
from engine.fields import (
    IDENTIFIER,
    Asset,
    AssetMap,
    Doc,
    Key,
    Matrix4,
    OptionalAsset,
    Params,
    Program,
    Range,
    SamplerMap,
    Settings,
    Text,
    Uniforms,
    Vector,
)

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    class ArrayField:
        """How a type checker sees a vector field: it reads as an array and is set from
        anything array-like (``Transform(position=(1, 2, 3))``, ``t.scale = [2, 2, 2]``),
        as the component converts what it is given."""

        @overload
        def __get__(self, instance: None, owner: type) -> ArrayField: ...
        @overload
        def __get__(self, instance: object, owner: type) -> np.ndarray: ...
        def __get__(self, instance: object | None, owner: type) -> Any: ...
        def __set__(self, instance: object, value: ArrayLike) -> None: ...

else:
    ArrayField = np.ndarray  # at run time the fields are arrays; the schema reads this

# What the scene format reads into the array fields (3 numbers, a 4x4 matrix).
Vec3 = Annotated[ArrayField, Vector(3)]
Colour4 = Annotated[tuple[float, float, float, float], Range(0.0, 1.0)]
Colour3 = Annotated[tuple[float, float, float], Range(0.0, 1.0)]
Degrees = Annotated[float, Range(-36000.0, 36000.0)]

# Mesh kinds a scene file may name; the engine also builds "model" meshes (a model's
# primitives) and "circles" (the light-radii view) itself.
SCENE_MESH_KINDS = ("quad", "cube", "sphere", "heightmap")
MeshKind: TypeAlias = Literal["quad", "cube", "sphere", "heightmap", "model", "circles"]


def _vec3(values: Any = (0.0, 0.0, 0.0)) -> np.ndarray:
    return np.array(values, dtype=np.float32).reshape(3)


def _zeros3() -> Any:  # Any: a vector field's default, set as the field is from arrays
    return _vec3()


def _ones3() -> Any:
    return _vec3((1.0, 1.0, 1.0))


def _behind() -> Any:  # a follow rig's eye: above and behind a target facing -Z
    return _vec3((0.0, 4.0, 10.0))


def _floats4(values: Any) -> tuple[float, float, float, float]:
    r, g, b, a = values
    return float(r), float(g), float(b), float(a)


def _identity() -> np.ndarray:
    return np.identity(4, dtype=np.float32)


class Watched:
    """A component whose field assignments the passes drawing it hear about.

    Passes that keep per-entity state between frames (instanced batches) register a
    change set in ``_watchers``; assigning any public field (``material.colour = c``,
    ``mesh.kind = "sphere"``) records the component there, so the next frame refreshes
    that entity alone instead of re-checking every entity. Editing a field's contents in
    place (``material.uniforms["u_x"] = 1``) is not an assignment: call :meth:`touch`
    after such an edit, or assign a new value.
    """

    def __setattr__(self, name: str, value: Any) -> None:
        object.__setattr__(self, name, value)
        if not name.startswith("_"):
            self.touch()

    def touch(self) -> None:
        """Tell the passes drawing this component that it changed."""
        state = self.__dict__
        state.pop("_key", None)  # any cached signature is stale
        for changes in state.get("_watchers", ()):
            changes[id(self)] = self


class PassMarker(Watched):
    """A component that hands its entity's mesh to one particular pass.

    The lit pass draws every entity with a transform, mesh and material and no marker;
    terrain, water and reflective entities (and a plugin's own kinds) carry one. A scene
    entity with a marker needs a transform, mesh and material too (``scene_requires``),
    and ``cube_samplers`` names the material cube maps its pass reads.
    """

    scene_requires: ClassVar[tuple[str, ...]] = ("transform", "mesh", "material")
    cube_samplers: ClassVar[tuple[str, ...]] = ()


@dataclass
class Name:
    """A human-readable entity name, unique within a scene file."""

    value: str


_TRS = ("position", "rotation", "scale")


@dataclass(eq=False)
class Transform:
    """Position, Euler rotation in degrees (X, then Y, then Z) and scale.

    Set a vector (``t.position = p``) or edit it in place (``t.position[1] += 5``): both
    are seen the next frame. Once the entity is in a world, the vectors are views into
    the world's :class:`~engine.transform_store.TransformStore`, which finds what changed
    by comparing its arrays with last frame's, and builds the matrices in bulk. (Keep the
    transform, not its vectors: a vector fetched before the entity joined a world is a
    copy the store never sees.)
    """

    position: Vec3 = field(default_factory=_zeros3)
    rotation: Annotated[ArrayField, Vector(3), Doc("degrees about X, then Y, then Z")] = field(
        default_factory=_zeros3
    )
    scale: Annotated[ArrayField, Vector(3, nonzero=True)] = field(default_factory=_ones3)

    def __setattr__(self, name: str, value: Any) -> None:
        if name in _TRS:
            current = self.__dict__.get(name)
            if current is not None and "_store" in self.__dict__:
                current[...] = np.asarray(value, dtype=np.float32).reshape(3)  # into the store
            else:
                object.__setattr__(self, name, _vec3(value))
            return
        object.__setattr__(self, name, value)

    def _local(self) -> tuple[np.ndarray, np.ndarray]:
        """Model and normal matrix of this transform alone, cached until its values change.

        Most entities never move, and building a matrix costs far more than comparing
        36 bytes; passes that draw one entity at a time ask for it every frame.
        """
        key = b"".join(self.__dict__[name].tobytes() for name in _TRS)
        cached = self.__dict__.get("_cached")
        if cached is not None and cached[0] == key:
            return cached[1], cached[2]
        rotation = math3d.rotation_xyz(self.rotation)[:3, :3].astype(np.float64)
        scale = self.scale.astype(np.float64)
        model = np.identity(4, dtype=np.float32)
        model[:3, :3] = rotation * scale
        model[:3, 3] = self.position
        # (R S)^-T = R S^-1: no inverse needed for a transform of its own.
        with np.errstate(divide="ignore"):
            normal = (rotation / scale).astype(np.float32)
        model.flags.writeable = False
        normal.flags.writeable = False
        self.__dict__["_cached"] = (key, model, normal)
        return model, normal

    def matrix(self) -> np.ndarray:
        """Model matrix (read-only): scale, then rotate, then translate."""
        return self._local()[0]

    def normal_matrix(self) -> np.ndarray:
        """Inverse transpose of the model matrix's 3x3 part, for normals (read-only)."""
        return self._local()[1]


@dataclass(eq=False)
class Mesh(Watched):
    """Which geometry to draw: a builder kind, an optional source file and its parameters.

    ``kind`` is one of the resource manager's mesh builders (``quad``, ``heightmap``,
    ``sphere``, ``cube``); the GPU buffers live in the resource manager under :meth:`key`.
    """

    kind: Annotated[MeshKind, Text(choices=SCENE_MESH_KINDS)]
    source: Annotated[str | None, OptionalAsset("heightmap")] = None
    params: Annotated[dict[str, float], Params()] = field(default_factory=dict)

    def key(self) -> str:
        parts = [self.kind, self.source or ""]
        parts += [f"{k}={self.params[k]!r}" for k in sorted(self.params)]
        return "|".join(parts)


@dataclass(eq=False)
class Material(Watched):
    """How to shade a mesh: program name, textures by sampler name, uniforms and GL state.

    ``textures`` maps a sampler uniform to a 2D texture path, ``cubemaps`` maps a sampler
    uniform to a cube-map folder; both are relative to the asset roots. ``colour``
    multiplies the base colour (glTF's base-colour factor) and may differ between
    entities that are still drawn as one instanced batch; everything else is shared by a
    batch. ``double_sided`` False culls back faces; ``alpha_cutoff`` above 0 cuts out
    what is more transparent (glTF's alpha mode "mask"). ``mirrored`` says the mesh is
    drawn under a mirroring transform (a negative scale in a model file): its triangles
    wind the other way, so culling removes the other side (glTF: flip, keep culling).
    ``samplers`` chooses wrap and filter modes per sampler uniform (a model file's
    samplers), without changing the shared texture.
    """

    program: Annotated[str, Program()]
    textures: Annotated[dict[str, str], AssetMap("texture")] = field(default_factory=dict)
    cubemaps: Annotated[dict[str, str], AssetMap("cubemap")] = field(default_factory=dict)
    uniforms: Annotated[dict[str, Any], Uniforms()] = field(default_factory=dict)
    blend: bool = False
    depth_write: bool = True
    texture_matrix: Annotated[np.ndarray, Matrix4()] = field(default_factory=_identity)
    colour: Annotated[
        Colour4, Doc("multiplies the base colour; may differ within an instanced batch")
    ] = (1.0, 1.0, 1.0, 1.0)
    double_sided: Annotated[bool, Doc("false culls back faces")] = True
    alpha_cutoff: Annotated[
        float, Range(0.0, 1.0), Doc("above 0, cut out what is more transparent than this")
    ] = 0.0
    mirrored: Annotated[
        bool, Doc("drawn under a mirroring transform: cull the other side's faces")
    ] = False
    samplers: Annotated[
        dict[str, str], SamplerMap(), Doc("wrap and filter per sampler, e.g. 'clamp mirror'")
    ] = field(default_factory=dict)
    cast_shadows: Annotated[bool, Doc("false: the sun's shadow maps leave it out")] = True
    receive_shadows: Annotated[
        bool, Doc("false: the sun lights it as if nothing were in the way")
    ] = True

    def __post_init__(self) -> None:
        self.colour = _floats4(self.colour)


@dataclass
class Camera:
    """A perspective camera; yaw turns about +Y, pitch about +X, (0, 0) looks down -Z."""

    position: Vec3 = field(default_factory=_zeros3)
    yaw: Annotated[Degrees, Doc("degrees; positive turns left")] = 0.0
    pitch: Annotated[float, Range(-90.0, 90.0), Doc("degrees; positive looks up")] = 0.0
    fov: Annotated[float, Range(1.0, 179.0), Doc("vertical field of view, degrees")] = 45.0
    near: Annotated[float, Range(above=0.0)] = 1.0
    far: Annotated[float, Range(above=0.0), Doc("beyond near")] = 15000.0
    active: bool = True
    controller: Annotated[
        Literal["fly", "walk", "none"],
        Doc("who moves it: the fly camera, walking on the ground, or only the game"),
    ] = "fly"
    mouse: Annotated[
        Literal["look", "pointer"],
        Doc("look captures the mouse for mouse-look; pointer leaves it free to click"),
    ] = "look"

    def __setattr__(self, name: str, value: Any) -> None:
        if name == "position":  # (x, y, z) or a list: stored as the array the math reads
            value = _vec3(value)
        object.__setattr__(self, name, value)

    def view(self) -> np.ndarray:
        return math3d.view_matrix(self.position, self.yaw, self.pitch)

    def projection(self, aspect: float) -> np.ndarray:
        """Perspective matrix (read-only), rebuilt only when fov, aspect or clip planes change."""
        key = (self.fov, aspect, self.near, self.far)
        cached = self.__dict__.get("_projection")
        if cached is None or cached[0] != key:
            matrix = math3d.perspective(self.fov, aspect, self.near, self.far)
            matrix.flags.writeable = False
            cached = self.__dict__["_projection"] = (key, matrix)
        return cached[1]


@dataclass
class Follow:
    """A camera rig that trails an entity: behind it, smoothed, never under the ground.

    ``offset`` is where the eye sits from the target, in the target's own frame (its yaw
    turns it) unless ``world_offset``; the eye looks at the target's origin raised by
    ``look_height``. ``smoothing`` is the seconds the eye takes to close most (63%) of
    the way (0: rigidly attached); the eye stays ``clearance`` above the terrain.
    """

    scene_requires: ClassVar[tuple[str, ...]] = ("camera",)
    scene_shorthand: ClassVar[str] = "target"  # follow = "player"

    target: Annotated[
        str,
        Text(pattern=re.compile(r".*\S", re.S), pattern_words="an entity's name"),
        Doc("the entity to follow"),
    ]
    offset: Annotated[ArrayField, Vector(3)] = field(default_factory=_behind)
    look_height: Annotated[float, Range(-1e6, 1e6)] = 1.5
    smoothing: Annotated[float, Range(0.0, 60.0), Doc("seconds; 0 is rigid")] = 0.15
    clearance: Annotated[float, Range(0.0, 1e6), Doc("above the ground")] = 1.0
    world_offset: Annotated[bool, Doc("the offset ignores the target's turn")] = False


@dataclass
class Light:
    """A point light whose contribution falls to zero at ``radius``."""

    position: Vec3 = field(default_factory=_zeros3)
    colour: Colour4 = (1.0, 1.0, 1.0, 1.0)
    radius: Annotated[float, Range(above=0.0), Doc("the light fades to nothing here")] = 1000.0

    def __post_init__(self) -> None:
        self.colour = _floats4(self.colour)

    def __setattr__(self, name: str, value: Any) -> None:
        if name == "position":  # (x, y, z) or a list: stored as the array the lights pack
            value = _vec3(value)
        object.__setattr__(self, name, value)


def _sun_direction() -> Any:
    return _vec3((-0.5, -0.8, -0.35))


@dataclass
class Sun:
    """A directional light (the sun) with cascaded shadow maps.

    ``direction`` is the way the light travels (down, for a sun above). The view from the
    camera up to ``shadow_distance`` is cut into ``cascades`` slices by the practical split
    scheme (``split_lambda`` 0: even slices, 1: logarithmic); each slice gets a square map
    of ``shadow_resolution`` texels (engine/render/shadow_maths.py). Biases are in texels
    of the cascade a point falls in, so one setting suits every cascade.
    """

    direction: Vec3 = field(default_factory=_sun_direction)
    colour: Colour3 = (1.0, 0.96, 0.88)
    intensity: Annotated[float, Range(0.0, 1000.0), Doc("multiplies the colour")] = 1.0
    shadows: Annotated[bool, Doc("false: the sun lights everything, nothing casts")] = True
    shadow_resolution: Annotated[int, Range(16, 4096), Doc("texels a side of each cascade")] = 1024
    cascades: Annotated[int, Range(1, 4), Doc("slices of the view, each with its own map")] = 3
    shadow_distance: Annotated[
        float, Range(above=0.0), Doc("how far from the camera shadows reach (capped at far)")
    ] = 400.0
    split_lambda: Annotated[
        float, Range(0.0, 1.0), Doc("0: even slices, 1: logarithmic; between: a mix")
    ] = 0.75
    shadow_filter: Annotated[
        Literal["auto", "hard", "soft"],
        Doc("soft: four filter taps; hard: one; auto: soft on a GPU, hard on a CPU renderer"),
    ] = "auto"
    cascade_blend: Annotated[
        float, Range(0.0, 0.5), Doc("the share of each slice blended into the next")
    ] = 0.15
    depth_bias: Annotated[float, Range(0.0, 100.0), Doc("texels of constant depth bias")] = 0.6
    slope_bias: Annotated[
        float, Range(0.0, 100.0), Doc("texels of depth bias per unit of slope to the light")
    ] = 1.0
    normal_bias: Annotated[
        float, Range(0.0, 100.0), Doc("texels the look-up moves out along the surface normal")
    ] = 1.0

    def __setattr__(self, name: str, value: Any) -> None:
        if name == "direction":  # (x, y, z) or a list: stored as the array the maths reads
            value = _vec3(value)
        object.__setattr__(self, name, value)


@dataclass
class Skybox:
    """The background: a cube-map folder of six faces (``engine.resources.cube_faces``).

    ``rotation`` turns the sky about +Y in degrees (to line a pack's sun up with a scene).
    """

    cubemap: Annotated[str, Asset("cubemap")]
    rotation: Annotated[Degrees, Doc("degrees about +Y")] = 0.0


@dataclass(eq=False)
class Terrain(PassMarker):
    """Marks a mesh the lit terrain pass draws (per-pixel lighting with a bump map).

    A heightmap mesh is drawn in chunks: those outside the view are skipped and distant
    ones use coarser levels of detail, as long as the surface moves by at most
    ``max_pixel_error`` pixels on screen (0 draws every visible chunk at full detail).
    """

    max_pixel_error: Annotated[
        float,
        Range(0.0, 1000.0),
        Doc("how far, in pixels, level of detail may move the surface; 0 = full detail"),
    ] = 1.0


@dataclass(eq=False)
class Water(PassMarker):
    """Marks a reflective, translucent surface; its texture flows through a texture matrix.

    The texture matrix scales coordinates by ``repeat`` and rotates them by
    ``flow_degrees_per_second`` times the scene time.

    Each of the rest switches one feature on; all off, the water is the tutorial's
    (the material's cube map along ``reflect()``, mixed by ``u_reflectivity``):

    - ``planar_reflection``: the scene itself mirrored in the water's plane (the
      planar_reflection pass draws it at ``reflection_scale`` of the screen size), read
      at each pixel's screen position moved by the bump map (``distortion``, a fraction
      of the screen); the cube map shows where the mirrored view holds nothing.
    - ``fresnel``: the reflection's share and the water's opacity follow Schlick's
      Fresnel term for a surface of index ``ior`` (1.333 is water): a lake seen at a
      grazing angle is a mirror, seen from above it shows the ground below.
    - ``shore_depth`` above 0: soft shores; the water fades in over this depth along the
      view ray, read from the opaque scene's depth (the scene_depth pass copies it).
    """

    cube_samplers: ClassVar[tuple[str, ...]] = ("u_cube",)

    repeat: Annotated[float, Range(above=0.0), Doc("texture repeats across the surface")] = 10.0
    flow_degrees_per_second: Annotated[float, Range(-3600.0, 3600.0)] = 1.0
    planar_reflection: Annotated[
        bool, Doc("reflect the scene itself, mirrored in the water's plane")
    ] = False
    reflection_scale: Annotated[
        float, Range(0.05, 1.0), Doc("the mirrored view's size, a fraction of the screen's")
    ] = 0.5
    distortion: Annotated[
        float,
        Range(0.0, 0.5),
        Doc("how far the bump map moves the reflection, a fraction of the screen"),
    ] = 0.02
    fresnel: Annotated[
        bool, Doc("mix reflection and water by Schlick's Fresnel term (mirror at grazing)")
    ] = False
    ior: Annotated[float, Range(1.0, 3.0), Doc("index of refraction for the Fresnel term")] = 1.333
    shore_depth: Annotated[
        float,
        Range(0.0, 1e6),
        Doc("soft shores: the water fades in over this depth along the view; 0 = off"),
    ] = 0.0


@dataclass(eq=False)
class PbrSurface(PassMarker):
    """Marks a model part the pbr pass draws: glTF's metallic-roughness material, in linear
    light, lit by the sky's (or ``environment``'s probe) image-based light.

    The model system adds it to the parts of a model whose ``shading`` is ``"pbr"``.
    """

    environment: Annotated[str, Doc("a cube map (probe:<entity>) to light it; empty: the sky")] = ""


@dataclass(eq=False)
class Reflective(PassMarker):
    """Marks a mesh drawn as a pure cube-map mirror (or a portal) by the reflective pass.

    The cube map is the material's ``u_cube``, so a mirror can show a different sky than
    the background. ``mode`` is ``reflect`` (look along reflect(), a mirror or chrome) or
    ``portal`` (look straight through, a window into another sky). ``tint`` multiplies it.
    """

    cube_samplers: ClassVar[tuple[str, ...]] = ("u_cube",)

    mode: Literal["reflect", "portal"] = "reflect"
    tint: Colour3 = (1.0, 1.0, 1.0)

    def __post_init__(self) -> None:
        r, g, b = self.tint
        self.tint = (float(r), float(g), float(b))


@dataclass(eq=False)
class ReflectionProbe:
    """Draws the scene around its entity's position into a cube map, ``probe:<entity>``.

    A material names it like any cube map (``cubemaps = { u_cube = "probe:globe" }``);
    the entity carrying the probe (a chrome sphere reflecting its surroundings, say) is
    left out of its own cube map. ``resolution`` is texels a face side; ``near`` and
    ``far`` clip the faces' cameras. ``update`` says when it is drawn again:

    - ``once``: the first frame (and again when the probe moves or changes);
    - ``every``: all six faces every ``interval`` frames;
    - ``face``: one face a frame, round the six: a full refresh every six frames for a
      sixth of the cost per frame.
    """

    scene_requires: ClassVar[tuple[str, ...]] = ("transform",)

    resolution: Annotated[int, Range(4, 2048), Doc("texels a face side")] = 128
    update: Annotated[
        Literal["once", "every", "face"],
        Doc("once; every: all faces every interval frames; face: one face a frame"),
    ] = "once"
    interval: Annotated[int, Range(1, 100000), Doc("frames between updates")] = 1
    near: Annotated[float, Range(above=0.0)] = 1.0
    far: Annotated[float, Range(above=0.0), Doc("beyond near")] = 15000.0


@dataclass
class Antialiasing:
    """The scene's multisample anti-aliasing: ``samples`` per pixel (1 = off).

    ``--msaa N`` on the command line overrides it; a scene without one gets the
    engine's default (:func:`engine.render.target.default_samples`).
    """

    samples: Annotated[int, Range(1, 16), Doc("samples a pixel; 1 = off")] = 4


@dataclass(eq=False)
class Model(Watched):
    """Instantiate a model file's node tree (glTF 2.0 or OBJ) under this entity's transform.

    ``source`` is the file, relative to the asset roots. Each mesh primitive becomes an
    entity drawn by the lit pass with a material built from the file; ``program`` (empty:
    ``lit``), ``textures`` (sampler -> texture, e.g. ``u_diffuse``) and ``uniforms``
    override those of every part. Two entities naming the same file share its GPU meshes
    and textures and are drawn as instances of the same batches. Assigning a field (or a
    hot reload of the file) rebuilds the parts.
    """

    scene_requires: ClassVar[tuple[str, ...]] = ("transform",)

    source: Annotated[str, Asset("model"), Doc("a .gltf, .glb or .obj file")]
    program: Annotated[
        str,
        Program(
            pattern=re.compile(r"^$|" + IDENTIFIER.pattern),
            pattern_words="a shader program name (letters, digits, _, -), or empty for lit",
        ),
        Doc("overrides the parts' program (lit)"),
    ] = ""
    textures: Annotated[
        dict[str, str], AssetMap("texture"), Doc("override the file's, by sampler")
    ] = field(default_factory=dict)
    uniforms: Annotated[dict[str, Any], Uniforms(), Doc("added to (or replacing) the file's")] = (
        field(default_factory=dict)
    )
    cast_shadows: Annotated[bool, Doc("false: its parts cast no sun shadow")] = True
    receive_shadows: Annotated[bool, Doc("false: no sun shadow falls on its parts")] = True
    shading: Annotated[
        Literal["lit", "pbr"],
        Doc("lit: the tutorial's Blinn-Phong; pbr: glTF's metallic-roughness, lit by the sky"),
    ] = "lit"
    environment: Annotated[
        str, Doc("pbr: the cube map that lights it (probe:<name>); empty: the sky")
    ] = ""


@dataclass(eq=False)
class Parent(Watched):
    """Compose this entity's transform under the entity named ``name`` (scene syntax
    ``parent = "boat"``): moving, turning or scaling the parent carries it along.

    Deleting the parent deletes this entity too (and its own children). Under an entity
    with a model, a child hangs from the model's root, so it sways with it.
    """

    scene_requires: ClassVar[tuple[str, ...]] = ("transform",)
    scene_shorthand: ClassVar[str] = "name"  # parent = "boat" is parent = { name = "boat" }

    name: Annotated[
        str,
        Text(pattern=re.compile(r".*\S", re.S), pattern_words="an entity's name"),
        Doc("the entity this one hangs from"),
    ]


@dataclass
class Sway:
    """Rock the entity's model on the water about its origin, as a pure function of time.

    Degrees of amplitude about X (``pitch``) and Z (``roll``, a quarter period ahead),
    ``heave`` units up and down at twice the frequency, one cycle every ``period``
    seconds, shifted by ``phase`` seconds. The entity's own transform is its rest pose and
    is never changed (so a saved scene never holds a rocked pose); what rocks is its
    model and the children hanging from it.
    """

    scene_requires: ClassVar[tuple[str, ...]] = ("transform", "model")

    pitch: Annotated[float, Range(-90.0, 90.0), Doc("degrees about X")] = 3.0
    roll: Annotated[float, Range(-90.0, 90.0), Doc("degrees about Z, a quarter period on")] = 6.0
    heave: Annotated[float, Range(-1e6, 1e6), Doc("units up and down, twice as often")] = 0.3
    period: Annotated[float, Range(above=0.0), Doc("seconds per rocking cycle")] = 5.0
    phase: Annotated[float, Range(-1e6, 1e6), Doc("seconds added to the scene time")] = 0.0


@dataclass(eq=False)
class MorphWeights:
    """A model part's morph target weights as animated (runtime only, never saved).

    The animation system writes ``weights`` in place; the morph system reshapes the part's
    own copy of its mesh when they change.
    """

    weights: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.float32))


@dataclass
class Animation:
    """Play one of the entity's model's animation clips, as a pure function of scene time.

    ``clip`` names it (by name, or by number as text; empty: the file's first); the clip
    is at ``time + speed * scene time``, wrapped when ``loop``, else held at its ends. The
    model's node entities are posed; the entity's own transform is never changed.
    """

    scene_requires: ClassVar[tuple[str, ...]] = ("transform", "model")

    clip: Annotated[str, Doc("the clip's name or number; empty plays the first")] = ""
    speed: Annotated[float, Range(-1e3, 1e3), Doc("clip seconds per scene second")] = 1.0
    loop: Annotated[bool, Doc("wrap at the end; false holds the last pose")] = True
    time: Annotated[float, Range(-1e6, 1e6), Doc("clip seconds at scene time 0")] = 0.0


@dataclass(eq=False)
class Sound:
    """A sound the entity makes, played by :class:`~engine.audio.SoundSystem`.

    ``source`` is a .wav or .ogg file, relative to the asset roots. ``autoplay`` starts it
    when the entity appears (otherwise a system starts it: ``SoundSystem.start``);
    ``loop`` repeats it until the entity or the component goes. ``positional`` places it
    at the entity's transform, heard from the active camera: full volume within
    ``min_distance`` world units, fainter beyond. ``stream`` reads the file as it plays
    (music) instead of decoding it whole (effects).
    """

    source: Annotated[str, Asset("sound"), Doc("a .wav or .ogg file")]
    volume: Annotated[float, Range(0.0, 4.0), Doc("1 is the file's own loudness")] = 1.0
    loop: Annotated[bool, Doc("repeat until the entity or component goes")] = False
    positional: Annotated[bool, Doc("heard from the entity's transform")] = False
    autoplay: Annotated[bool, Doc("start when the entity appears")] = True
    stream: Annotated[bool, Doc("read as it plays (music), not decoded whole")] = False
    min_distance: Annotated[
        float, Range(above=0.0), Doc("positional: full volume within this distance")
    ] = 1.0


@dataclass(frozen=True)
class ModelPart:
    """Marks an entity the model system made for a node or primitive of a model.

    ``owner`` is the entity with the :class:`Model`, ``parent`` the entity it hangs from,
    ``node`` the file's node index. Parts are the engine's, not the scene's: they are
    never saved, and they go when their owner does.
    """

    owner: int
    parent: int
    node: int


@dataclass(frozen=True)
class ModelRoot:
    """The pivot a model's nodes (and its owner's children) hang from, under ``owner``;
    the sway system turns it, the owner's own transform stays the rest pose."""

    owner: int


@dataclass
class PassSettings:
    """Settings a scene gives one render pass by name (a plugin's knobs, for instance).

    A pass reads the first entity whose ``pass_name`` is its own; values are plain numbers,
    booleans, strings or lists of numbers, so scene files can carry them.
    """

    pass_name: Annotated[str, Key("pass"), Text(pattern=IDENTIFIER, pattern_words="a pass name")]
    values: Annotated[dict[str, Any], Settings()] = field(default_factory=dict)


@dataclass
class Prefab:
    """The scene template an entity was made from; saving writes only what differs."""

    name: str


# Where a HUD block sits on the screen, and how its lines line up inside it.
Anchor: TypeAlias = Literal[
    "top_left",
    "top",
    "top_right",
    "left",
    "centre",
    "right",
    "bottom_left",
    "bottom",
    "bottom_right",
]
Align: TypeAlias = Literal["left", "centre", "right"]
Points = Annotated[float, Range(0.0, 100000.0)]
Offset2 = Annotated[
    tuple[float, float],
    Range(-100000.0, 100000.0),
    Doc("points from the anchor: +x right, +y down"),
]


_TEXT_TUPLES = ("offset", "colour")  # stored as tuples: the hud pass compares them


@dataclass
class ScreenText:
    """A string drawn over the picture by the ``hud`` pass (a score, a timer, a prompt).

    Sizes are in points (window points; the pass multiplies by the overlay's pixel
    ratio), so text keeps its size on HiDPI screens; the block sits at ``anchor`` of the
    screen, moved by ``offset``, and follows a resize. ``font`` None is a system sans
    font found by fontconfig; otherwise a .ttf/.otf file under the asset roots. Set
    ``value`` every frame if you like: glyphs are baked once per font and pixel size.
    """

    value: Annotated[str, Doc("the text; a newline starts a new line")] = ""
    anchor: Annotated[Anchor, Doc("the screen point the block is placed against")] = "top_left"
    offset: Offset2 = (0.0, 0.0)
    size: Annotated[float, Range(1.0, 1000.0), Doc("line height of the font, in points")] = 16.0
    colour: Colour4 = (1.0, 1.0, 1.0, 1.0)
    font: Annotated[str | None, OptionalAsset("font"), Doc("a .ttf/.otf file; none: system")] = None
    align: Annotated[Align, Doc("how lines of different widths line up in the block")] = "left"
    wrap: Annotated[Points, Doc("wrap lines at this width in points; 0 = never")] = 0.0
    visible: bool = True

    def __post_init__(self) -> None:
        self.colour = _floats4(self.colour)
        self.offset = (float(self.offset[0]), float(self.offset[1]))

    def __setattr__(self, name: str, value: Any) -> None:
        if name == "value" and value.__class__ is not str:
            value = str(value)  # text.value = score shows the number, as print would
        elif name in _TEXT_TUPLES and value.__class__ is not tuple:
            value = tuple(float(v) for v in value)  # an array compares as one value
        object.__setattr__(self, name, value)


@dataclass
class ScreenImage:
    """An image (an icon, a crosshair) drawn over the picture by the ``hud`` pass.

    ``texture`` goes through the resource manager like a material's; ``size`` is in
    points, ``(0, 0)`` meaning the image's own size in pixels as points; ``tint``
    multiplies its colours. Images are drawn under the HUD's text.
    """

    texture: Annotated[str, Asset("texture")]
    anchor: Annotated[Anchor, Doc("the screen point the image is placed against")] = "top_left"
    offset: Offset2 = (0.0, 0.0)
    size: Annotated[
        tuple[float, float],
        Range(0.0, 100000.0),
        Doc("width and height in points; 0, 0: the image's own size"),
    ] = (0.0, 0.0)
    tint: Colour4 = (1.0, 1.0, 1.0, 1.0)
    visible: bool = True

    def __post_init__(self) -> None:
        self.tint = _floats4(self.tint)
        self.offset = (float(self.offset[0]), float(self.offset[1]))
        self.size = (float(self.size[0]), float(self.size[1]))


@dataclass
class FlyCamera:
    """Lets the fly-camera controller drive this entity's Camera.

    ``speed`` is in world units per second (the mouse wheel scales it within
    ``min_speed``..``max_speed``); ``fast_multiplier`` applies while Shift is held;
    ``sensitivity`` is degrees of turn per pixel of mouse motion.

    ``mode`` is ``"fly"`` or ``"walk"`` (G switches). Flying, the eye never goes lower than
    ``clearance`` above a terrain. Walking, world units read as metres: the eye stays
    ``eye_height`` above the ground, moving level at ``walk_speed`` (``run_multiplier``
    with Shift), falling with ``gravity`` and jumping (Space) at ``jump_speed``;
    ``vertical_speed`` and ``grounded`` are the walk's state. Both heights exceed the
    largest gap between the drawn terrain and its bilinear heights (1.25 on the demo) plus
    the near plane (1), so the ground is never cut open under the eye.
    """

    speed: float = 400.0
    fast_multiplier: float = 4.0
    sensitivity: float = 0.15
    min_speed: float = 10.0
    max_speed: float = 20000.0
    mode: str = "fly"
    clearance: float = 2.5
    eye_height: float = 2.5
    walk_speed: float = 5.0
    run_multiplier: float = 2.0
    jump_speed: float = 5.0
    gravity: float = 9.81
    vertical_speed: float = 0.0
    grounded: bool = False


@dataclass
class OverlayState:
    """Which overlays show (F1 help, F3 stats) and what the help overlay says.

    The app owns the entity that carries it; ``pixel_ratio`` is framebuffer pixels per
    window point, so text keeps its size on HiDPI screens.
    """

    help: bool = False
    stats: bool = False
    help_lines: list[str] = field(default_factory=list)
    pixel_ratio: float = 1.0


@dataclass
class FrameStats:
    """The numbers the stats overlay shows, refreshed by the app a few times a second.

    ``passes`` holds ``(key, name, enabled, cpu_ms, gpu_ms)`` in pipeline order, where
    ``key`` is the number key that toggles the pass ("" for none); ``resources`` is
    :meth:`ResourceManager.stats`. ``revision`` grows on every refresh, so a pass can
    skip re-formatting numbers that have not changed.
    """

    fps: float = 0.0
    frame_ms: float = 0.0
    update_ms: float = 0.0
    passes: list[tuple[str, str, bool, float, float]] = field(default_factory=list)
    entities: int = 0  # the scene's
    engine_entities: int = 0  # the engine's own (overlay state, error banners)
    resources: dict[str, dict[str, int]] = field(default_factory=dict)
    draw_calls: int = 0
    batches: int = 0
    instances_drawn: int = 0
    instances_culled: int = 0
    scene_time: float = 0.0
    paused: bool = False
    revision: int = 0


@dataclass
class ReloadErrors:
    """Hot-reload errors the window shows in a red banner until the files are fixed.

    ``messages`` are ``file:line: message`` lines, paths relative to the shader or asset
    roots; the last good version of each resource is still drawing meanwhile. ``revision``
    grows on every change, so the banner re-lays out its text only then.
    """

    messages: list[str] = field(default_factory=list)
    revision: int = 0


# ---- colliders, characters and bodies (engine.physics) ----------------------------------

ColliderShape: TypeAlias = Literal["sphere", "box", "capsule", "mesh"]
LayerName = Annotated[str, Text(pattern=IDENTIFIER, pattern_words="a layer name")]
Length = Annotated[float, Range(0.0, 1e9)]


@dataclass(eq=False)
class Collider(Watched):
    """A shape that touches others: contact events, or a trigger's enter and exit events.

    Sizes are in the entity's own units, so its transform's scale applies; a size left at
    0 is fitted to the entity's mesh bounds (a box its bounds, a sphere their largest
    half-extent, a capsule stands along its Y), and the shape then centres on the bounds.
    ``offset`` moves the shape from there (or from the origin) in the entity's space. A
    ``mesh`` collider is the mesh's own triangles (a heightmap's too). Two colliders meet
    only where each one's ``mask`` holds the other's ``layer`` (an empty mask: every layer).
    """

    scene_requires: ClassVar[tuple[str, ...]] = ("transform",)

    shape: Annotated[ColliderShape, Doc("sphere, box, capsule or mesh")] = "box"
    size: Annotated[
        ArrayField, Vector(3, 0.0, 1e9), Doc("box: edge lengths; [0, 0, 0] fits the mesh")
    ] = field(default_factory=_zeros3)
    radius: Annotated[Length, Doc("sphere, capsule; 0 fits the mesh")] = 0.0
    height: Annotated[Length, Doc("capsule: end to end along its Y, caps included; 0 fits")] = 0.0
    offset: Annotated[ArrayField, Vector(3), Doc("from the entity (or the bounds' centre)")] = (
        field(default_factory=_zeros3)
    )
    trigger: Annotated[bool, Doc("reports enter and exit, never blocks")] = False
    layer: LayerName = "default"
    mask: Annotated[list[LayerName], Doc("the layers it meets; empty: all")] = field(
        default_factory=list
    )

    def __setattr__(self, name: str, value: Any) -> None:
        if name in ("size", "offset"):
            value = _vec3(value)
        super().__setattr__(name, value)


@dataclass
class Character:
    """A capsule a game walks by a desired direction: it slides along walls, climbs
    steps up to ``step_height``, will not walk up slopes steeper than ``max_slope``
    degrees, falls by ``gravity`` and jumps at ``jump_speed``; with ``water = "shore"`` it
    walks into water no deeper than ``wade_depth``. The entity's transform position is
    the character's feet; what to do is :class:`CharacterMotion`."""

    scene_requires: ClassVar[tuple[str, ...]] = ("transform",)

    radius: Annotated[float, Range(above=0.0)] = 0.5
    height: Annotated[float, Range(above=0.0), Doc("feet to head, at least 2 radii")] = 1.8
    step_height: Annotated[Length, Doc("the highest ledge it walks up")] = 0.4
    max_slope: Annotated[float, Range(0.0, 90.0), Doc("degrees; steeper ground blocks")] = 45.0
    speed: Annotated[Length, Doc("units a second at a full move")] = 5.0
    jump_speed: Annotated[Length, Doc("units a second upwards at a jump")] = 6.0
    gravity: Annotated[float, Range(-1e9, 1e9), Doc("units a second squared, downwards")] = 20.0
    water: Annotated[
        Literal["wade", "shore"],
        Doc("wade: walks into water of any depth; shore: no deeper than wade_depth"),
    ] = "wade"
    wade_depth: Annotated[Length, Doc("shore: the deepest water it walks into")] = 1.0


@dataclass
class CharacterMotion:
    """What a game asks of its character this step, and what the controller found.

    ``move`` is a direction in the ground plane (its y is ignored) whose length, up to 1,
    scales the character's speed; ``jump`` jumps once if it stands on the ground. The
    controller writes ``velocity`` (what it moved at), ``grounded`` and ``ground_normal``.
    Not part of the scene format: the engine adds one to every character.
    """

    move: np.ndarray = field(default_factory=_zeros3)
    jump: bool = False
    velocity: np.ndarray = field(default_factory=_zeros3)
    grounded: bool = False
    ground_normal: np.ndarray = field(default_factory=lambda: _vec3((0.0, 1.0, 0.0)))


@dataclass
class RigidBody:
    """A body the physics engine (pybullet, the ``physics`` extra) moves: it falls,
    bounces and rests on the colliders and the terrain. ``mass`` 0 never moves;
    ``kinematic`` follows the entity's transform and pushes others."""

    scene_requires: ClassVar[tuple[str, ...]] = ("transform", "collider")

    mass: Annotated[Length, Doc("0: static")] = 1.0
    friction: Annotated[float, Range(0.0, 100.0)] = 0.5
    restitution: Annotated[float, Range(0.0, 1.0), Doc("bounciness")] = 0.0
    kinematic: Annotated[bool, Doc("moved by the game, not by forces")] = False
