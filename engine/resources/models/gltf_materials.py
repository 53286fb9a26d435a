"""glTF materials in the lit pass's terms: base colour, normal map, emission, unlit.

Textures are read through :mod:`gltf_textures` (image, sampler, UV set, transform). The
lit shader has one transform per UV set, so a material whose textures on one set ask
for different transforms is drawn with its base colour's, and says so. What the lit pass
cannot draw (occlusion, metallic-roughness textures, other extensions) is a warning.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from engine.errors import ResourceError
from engine.resources.models import geometry
from engine.resources.models.data import ModelImage, ModelMaterial
from engine.resources.models.gltf_textures import (
    TextureUse,
    sampler_of,
    texture_transform,
    uv_matrix4,
)

# Material extensions whose content is drawn.
MATERIAL_EXTENSIONS = frozenset({"KHR_materials_emissive_strength", "KHR_materials_unlit"})
# Material slot -> the lit shader's sampler uniform.
SLOTS = (
    ("baseColorTexture", "u_diffuse"),
    ("normalTexture", "u_bump"),
    ("emissiveTexture", "u_emissive_map"),
    ("metallicRoughnessTexture", "u_metal_rough"),
    ("occlusionTexture", "u_occlusion"),
)
# The pbr pass's data maps: kept apart so the lit pass neither loads nor batches by them.
PBR_SLOTS = {"u_metal_rough": "PBR_METAL_ROUGH_MAP", "u_occlusion": "PBR_OCCLUSION_MAP"}


class Reader(Protocol):
    doc: dict[str, Any]

    def fail(self, message: str) -> ResourceError: ...

    def note(self, message: str) -> None: ...

    def _item(self, key: str, index: Any, where: str) -> dict[str, Any]: ...

    @property
    def images(self) -> list[ModelImage]: ...


def read_texture(reader: Reader, info: Any, where: str) -> TextureUse | None:
    """The use a textureInfo describes, or None (a KTX2 image with no fallback)."""
    if not isinstance(info, dict):
        raise reader.fail(f"{where} is not an object")
    texture = reader._item("textures", info.get("index"), where)
    source = texture.get("source")
    if source is None:
        basisu = (texture.get("extensions") or {}).get("KHR_texture_basisu")
        if isinstance(basisu, dict):
            reader.note("KTX2 (Basis Universal) images (KHR_texture_basisu: not decoded)")
            return None
        raise reader.fail(f"{where}: texture {info.get('index')} has no source image")
    images = reader.images
    if not isinstance(source, int) or isinstance(source, bool) or not 0 <= source < len(images):
        raise reader.fail(f"{where} names image {source!r}, but the file has {len(images)}")
    image = images[source]
    if not image.key:
        reader.note("KTX2 (Basis Universal) images (KHR_texture_basisu: not decoded)")
        return None
    texcoord = info.get("texCoord", 0)
    matrix, override = texture_transform(info, lambda m: reader.fail(f"{where}: {m}"))
    if override is not None:
        texcoord = override
    if texcoord not in (0, 1):
        reader.note(f"textures on UV set {texcoord} (drawn with TEXCOORD_0)")
        texcoord = 0
    sampler = sampler_of(reader.doc, texture, lambda m: reader.fail(f"{where}: {m}"))
    return TextureUse(image.key, sampler, texcoord, matrix)


def read_material(reader: Reader, item: Any, index: int) -> ModelMaterial:
    """One glTF material as a ModelMaterial for the lit pass."""
    where = f"material {index}"
    if not isinstance(item, dict):
        raise reader.fail(f"{where} is not an object")
    material = ModelMaterial(name=str(item.get("name", "")), metallic_roughness=True)
    pbr = item.get("pbrMetallicRoughness", {})
    if not isinstance(pbr, dict):
        raise reader.fail(f"{where}'s pbrMetallicRoughness is not an object")
    factor = _numbers(reader, pbr.get("baseColorFactor", [1, 1, 1, 1]), 4, where)
    rgb = geometry.linear_to_srgb(np.array(factor[:3]))
    red, green, blue = (float(c) for c in rgb)
    material.colour = (red, green, blue, float(np.clip(factor[3], 0.0, 1.0)))
    extensions = item.get("extensions") or {}
    if not isinstance(extensions, dict):
        raise reader.fail(f"{where}'s extensions is not an object")
    uses = _textures(reader, item, pbr, where)
    _apply_textures(reader, material, uses)
    _pbr_maps(material, item)
    _emission(reader, material, item, extensions, where)
    unlit = "KHR_materials_unlit" in extensions
    if unlit:
        material.features.add("MODEL_UNLIT")
    for unused in ("occlusionTexture",):
        if unused in item:
            reader.note(f"{unused}s (the lit pass has no ambient occlusion)")
    if "metallicRoughnessTexture" in pbr:
        reader.note("metallicRoughnessTextures (the lit pass is Blinn-Phong)")
    metallic = _number(reader, pbr.get("metallicFactor", 1.0), where)
    rough = _number(reader, pbr.get("roughnessFactor", 1.0), where)
    material.pbr_uniforms.update(u_metallic=metallic, u_roughness=rough)
    if not unlit:
        material.uniforms.update(blinn_phong(metallic, rough))
    _alpha(reader, material, item, where)
    material.double_sided = bool(item.get("doubleSided", False))
    for name in extensions:
        if name not in MATERIAL_EXTENSIONS:
            reader.note(f"extension {name}")
    return material


def _textures(
    reader: Reader, item: dict[str, Any], pbr: dict[str, Any], where: str
) -> dict[str, TextureUse]:
    uses: dict[str, TextureUse] = {}
    for slot, sampler in SLOTS:
        holder = pbr if slot in ("baseColorTexture", "metallicRoughnessTexture") else item
        if slot in holder:
            use = read_texture(reader, holder[slot], f"{where}'s {slot}")
            if use is not None:
                uses[sampler] = use
    return uses


def _pbr_maps(material: ModelMaterial, item: dict[str, Any]) -> None:
    """Move the data maps to the pbr side, with the normal and occlusion scales."""
    for sampler, define in PBR_SLOTS.items():
        key = material.textures.pop(sampler, None)
        if key is not None:
            material.pbr_textures[sampler] = key
            material.pbr_features.add(define)
    normal = item.get("normalTexture")
    scale = normal.get("scale", 1.0) if isinstance(normal, dict) else 1.0
    occlusion = item.get("occlusionTexture")
    strength = occlusion.get("strength", 1.0) if isinstance(occlusion, dict) else 1.0
    material.pbr_uniforms["u_normal_scale"] = float(scale)
    material.pbr_uniforms["u_occlusion_strength"] = float(strength)


def _apply_textures(reader: Reader, material: ModelMaterial, uses: dict[str, TextureUse]) -> None:
    """Textures, samplers, UV sets and each set's transform (the first use's wins)."""
    transforms: dict[int, np.ndarray | None] = {}
    for sampler, use in uses.items():
        material.textures[sampler] = use.key
        material.samplers[sampler] = use.sampler
        if use.texcoord:
            material.uniforms[f"{sampler}_uv"] = use.texcoord
            material.features.add("MODEL_UV1")
        if use.texcoord not in transforms:
            transforms[use.texcoord] = use.transform
        elif not _same(transforms[use.texcoord], use.transform):
            reader.note(
                "textures of one material with different KHR_texture_transforms on one "
                "UV set (drawn with the first's)"
            )
    if transforms.get(0) is not None:
        material.texture_matrix = uv_matrix4(transforms[0])
    if transforms.get(1) is not None:
        material.uniforms["u_texture_matrix1"] = uv_matrix4(transforms[1])


def _emission(
    reader: Reader,
    material: ModelMaterial,
    item: dict[str, Any],
    extensions: dict[str, Any],
    where: str,
) -> None:
    """``u_emissive``: the factor times the strength, in linear light, then encoded.

    The lit pass has no HDR target, so light past 1 (a strong emissive strength) clips
    to white, as an overexposed photograph does.
    """
    factor = np.array(_numbers(reader, item.get("emissiveFactor", [0, 0, 0]), 3, where))
    strength = extensions.get("KHR_materials_emissive_strength")
    if isinstance(strength, dict):
        factor = factor * _number(reader, strength.get("emissiveStrength", 1.0), where)
    material.pbr_uniforms["u_emissive_linear"] = tuple(float(c) for c in factor)
    if not factor.any():
        material.textures.pop("u_emissive_map", None)  # black times anything is black
        material.samplers.pop("u_emissive_map", None)
        material.uniforms.pop("u_emissive_map_uv", None)
        return
    encoded = geometry.linear_to_srgb(np.clip(factor, 0.0, 1.0))
    material.uniforms["u_emissive"] = tuple(float(c) for c in encoded)
    material.features.add("MODEL_EMISSIVE")
    if "u_emissive_map" in material.textures:
        material.features.add("MODEL_EMISSIVE_MAP")


def _alpha(reader: Reader, material: ModelMaterial, item: dict[str, Any], where: str) -> None:
    mode = item.get("alphaMode", "OPAQUE")
    if mode == "MASK":
        cutoff = _number(reader, item.get("alphaCutoff", 0.5), where)
        material.alpha_cutoff = float(np.clip(cutoff, 0.0, 1.0))
    elif mode == "BLEND":
        material.blend = True
    elif mode != "OPAQUE":
        raise reader.fail(f"{where}'s alphaMode {mode!r} is not OPAQUE, MASK or BLEND")


def _same(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    if a is None or b is None:
        return a is b
    return bool(np.allclose(a, b))


def blinn_phong(metallic: float, roughness: float) -> dict[str, float]:
    """The lit shader's shininess and specular strength for a metallic-roughness surface.

    Blinn-Phong's exponent for a microfacet roughness r is about 2 / r^4 - 2 (Walter et al.
    2007); smooth metals reflect most, rough dielectrics almost nothing.
    """
    metallic = min(max(metallic, 0.0), 1.0)
    roughness = min(max(roughness, 0.0), 1.0)
    r = max(roughness, 0.05)
    shininess = float(np.clip(2.0 / r**4 - 2.0, 1.0, 256.0))
    specular = float((1.0 - roughness) ** 2 * (0.04 + 0.96 * metallic) + 0.04)
    return {"u_shininess": shininess, "u_specular": min(specular, 1.0)}


def _number(reader: Reader, value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
        raise reader.fail(f"{where}: {value!r} is not a finite number")
    return float(value)


def _numbers(reader: Reader, value: Any, size: int, where: str) -> list[float]:
    if not isinstance(value, list) or len(value) != size:
        raise reader.fail(f"{where}: expected an array of {size} numbers, found {value!r:.40}")
    return [_number(reader, v, where) for v in value]
