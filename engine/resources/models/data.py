"""What a model file holds once read: a node tree, mesh primitives, materials and images.

Plain CPU data, the same whichever format it came from (glTF, OBJ). The resource manager
keeps one per file and builds GPU meshes and textures from it; the model system turns the
node tree into entities. Nothing here touches GL or the world.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from engine.resources.meshes import MeshData

# A texture key naming an image embedded in a model file: "models/boat.glb#image/0". A real
# file path never holds it: "boat.glb#image" would have to be a folder beside the model.
EMBEDDED_IMAGE = "#image/"


def embedded_image_key(model: str, index: int) -> str:
    return f"{model}{EMBEDDED_IMAGE}{index}"


def split_embedded_key(key: str) -> tuple[str, int] | None:
    """``(model, image index)`` for an embedded image's texture key, else None."""
    model, sep, index = key.rpartition(EMBEDDED_IMAGE)
    if not sep or not model or not index.isdigit():
        return None
    return model, int(index)


@dataclass
class ModelMaterial:
    """A material as the file describes it, in the engine's terms.

    ``colour`` is in the engine's colour space (the values a texture holds: glTF's linear
    factors are converted); ``textures`` maps the lit shader's samplers (``u_diffuse``,
    ``u_bump``) to texture keys: asset paths, or :func:`embedded_image_key` names.
    """

    name: str = ""
    colour: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    textures: dict[str, str] = field(default_factory=dict)
    uniforms: dict[str, Any] = field(default_factory=dict)  # numbers, tuples, 4x4 arrays
    blend: bool = False
    alpha_cutoff: float = 0.0
    double_sided: bool = False
    # Per sampler uniform: wrap and filter (engine.render.samplers specs), from the file.
    samplers: dict[str, str] = field(default_factory=dict)
    # 4x4 transform of UV set 0 (KHR_texture_transform; set 1's is u_texture_matrix1).
    texture_matrix: np.ndarray | None = None
    # The lit shader's optional code this material needs (MODEL_UV1, MODEL_EMISSIVE,
    # MODEL_EMISSIVE_MAP, MODEL_UNLIT): its program is the variant with just those.
    features: set[str] = field(default_factory=set)
    # What only the pbr pass reads (shaders/pbr.frag): factors in linear light (u_metallic,
    # u_roughness, u_normal_scale, u_occlusion_strength, u_emissive_linear), its data maps
    # by sampler (u_metal_rough, u_occlusion, with samplers in ``samplers``) and defines.
    pbr_uniforms: dict[str, Any] = field(default_factory=dict)
    pbr_textures: dict[str, str] = field(default_factory=dict)
    pbr_features: set[str] = field(default_factory=set)
    metallic_roughness: bool = False  # a glTF material: the pbr pass can draw it as made


@dataclass
class MorphTargets:
    """A primitive's morph targets in its drawn vertex order, for weights that animate.

    ``rest_*`` are the shape at all weights 0; ``positions`` and ``normals`` are each
    target's displacements, (targets, vertices, 3).
    """

    rest_positions: np.ndarray
    rest_normals: np.ndarray
    positions: np.ndarray
    normals: np.ndarray | None

    def shape(self, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions and (unit) normals at ``weights`` (one a target; missing ones 0)."""
        w = np.zeros(self.positions.shape[0], dtype=np.float32)
        given = np.asarray(weights, dtype=np.float32).reshape(-1)[: w.size]
        w[: given.size] = given
        positions = self.rest_positions + np.tensordot(w, self.positions, axes=1)
        normals = self.rest_normals
        if self.normals is not None:
            normals = normals + np.tensordot(w, self.normals, axes=1)
            length = np.linalg.norm(normals, axis=1, keepdims=True)
            normals = normals / np.maximum(length, 1e-12)
        return positions.astype(np.float32), normals.astype(np.float32)


@dataclass
class ModelPrimitive:
    """One drawable piece: triangles, lines or points with one material (an index)."""

    mesh: MeshData
    material: int | None = None
    name: str = ""
    unlit: bool = False  # points or lines without normals: nothing to light them by
    morph: MorphTargets | None = None  # kept for animated weights; None: no targets


@dataclass
class ModelNode:
    """A node of the tree: its transform relative to its parent, what it draws, its children.

    The transform is already in the engine's form: position, Euler degrees applied X then
    Y then Z, scale (a glTF quaternion or matrix is converted when the file is read).
    """

    name: str = ""
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    primitives: list[int] = field(default_factory=list)
    children: list[int] = field(default_factory=list)
    # EXT_mesh_gpu_instancing: (n, 9) position, Euler degrees and scale of each instance
    # of the node's mesh, relative to the node; None: the mesh is drawn once, at the node.
    instances: np.ndarray | None = None
    skin: int | None = None  # the skin its mesh is deformed by (an index into skins)
    camera: int | None = None  # the camera it carries (an index into cameras)


@dataclass
class ModelCamera:
    """A camera a file places on a node: vertical field of view in degrees, clip planes."""

    name: str
    fov: float
    near: float
    far: float


@dataclass
class ModelSkin:
    """A skeleton: the joint nodes and each joint's inverse bind matrix (4x4, column vectors)."""

    joints: list[int]
    inverse_binds: np.ndarray  # (joints, 4, 4)
    name: str = ""


@dataclass
class AnimationChannel:
    """One animated property of one node: key times and the values at them.

    ``path`` is ``translation``, ``rotation`` (quaternions x, y, z, w), ``scale`` or
    ``weights`` (one value a morph target);
    ``values`` is (keys, width), or (keys, 3, width) for ``CUBICSPLINE`` (in-tangent,
    value, out-tangent); ``interpolation`` is ``STEP``, ``LINEAR`` or ``CUBICSPLINE``.
    """

    node: int
    path: str
    times: np.ndarray  # (keys,) seconds, non-decreasing
    values: np.ndarray
    interpolation: str = "LINEAR"


@dataclass
class ModelAnimation:
    """A clip: channels played together; it lasts until its last key."""

    name: str
    channels: list[AnimationChannel] = field(default_factory=list)

    @property
    def duration(self) -> float:
        return max((float(c.times[-1]) for c in self.channels if c.times.size), default=0.0)


@dataclass
class ModelImage:
    """An image the materials use: a file in the asset roots, or bytes inside the model."""

    key: str  # the texture key materials name it by
    data: bytes | None = None  # encoded PNG or JPEG bytes, for an embedded image
    mime: str = ""


@dataclass
class ModelData:
    """A whole model file. ``roots`` are the nodes of the scene it shows, in order.

    ``warnings`` name what the file uses that Tarn does not draw (skins, animation, an
    unknown extension): the manager logs them once when it loads the file. ``files`` are
    every file read (the model, its buffers, its MTL libraries): what hot reload watches.
    """

    source: str
    nodes: list[ModelNode] = field(default_factory=list)
    roots: list[int] = field(default_factory=list)
    primitives: list[ModelPrimitive] = field(default_factory=list)
    materials: list[ModelMaterial] = field(default_factory=list)
    images: list[ModelImage] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    files: list = field(default_factory=list)  # list[Path]
    animations: list[ModelAnimation] = field(default_factory=list)
    skins: list[ModelSkin] = field(default_factory=list)
    cameras: list[ModelCamera] = field(default_factory=list)

    def animation(self, clip: str) -> ModelAnimation | None:
        """The clip named ``clip`` (or numbered, as text); the first when ``clip`` is empty."""
        if not self.animations:
            return None
        if not clip:
            return self.animations[0]
        for animation in self.animations:
            if animation.name == clip:
                return animation
        if clip.isdigit() and int(clip) < len(self.animations):
            return self.animations[int(clip)]
        return None

    @property
    def nbytes(self) -> int:
        """CPU bytes held: vertex arrays and embedded image bytes."""
        total = 0
        for primitive in self.primitives:
            mesh = primitive.mesh
            for array in (mesh.positions, mesh.normals, mesh.tangents, mesh.texcoords):
                total += array.nbytes
            for extra in (mesh.texcoords1, mesh.joints, mesh.weights):
                total += 0 if extra is None else extra.nbytes
            total += mesh.colours.nbytes + (0 if mesh.indices is None else mesh.indices.nbytes)
        return total + sum(len(i.data or b"") for i in self.images)

    def triangle_count(self) -> int:
        count = 0
        for primitive in self.primitives:
            mesh = primitive.mesh
            if mesh.primitive != "triangles":
                continue
            count += (mesh.vertex_count if mesh.indices is None else mesh.indices.size) // 3
        return count
