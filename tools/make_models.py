"""Generate the gallery's models, deterministically, into ``assets/models/``.

- ``boat.gltf``: a small sailing boat as a node tree (hull -> mast -> sail, pennant),
  buffers embedded as base64; the hull's painted stripe is a vertex colour, its planks
  the crate texture beside it (``../textures/crate.png``, a relative URI).
- ``crate.glb``: a binary glTF box with its base-colour and normal textures inside.
- ``rock.obj`` + ``rock material.mtl``: a lumpy boulder (no normals in the file: a
  smoothing group asks for computed ones) textured with the demo's rock maps.
- ``lantern.gltf``: a lantern of three nodes coloured by vertex colours only.
- ``spheres.glb``: gold metal (top row) and white plastic spheres, roughness 0 to 1 left
  to right (tools/pbr_spheres.py), for the pbr pass's level and its reference still.

Every shape is computed from fixed numbers and one seeded generator, so the committed
files are reproducible byte for byte (a test checks it). Run
``python tools/make_models.py [--out DIR]``.
"""

from __future__ import annotations

import argparse
import io
import sys
from pathlib import Path

import numpy as np
from PIL import Image

REPO_ROOT = Path(__file__).resolve().parent.parent
if str(REPO_ROOT) not in sys.path:  # allow running as a plain script from anywhere
    sys.path.insert(0, str(REPO_ROOT))

from tools.model_files import (  # noqa: E402
    GltfBuilder,
    ObjGroup,
    Primitive,
    box,
    cylinder,
    write_mtl,
    write_obj,
)

DEFAULT_OUT = REPO_ROOT / "assets"
SEED = 9


def linear(*srgb: float) -> tuple[float, ...]:
    """glTF colour factors are linear: the sRGB colour meant, decoded (alpha kept)."""
    c = np.asarray(srgb[:3], dtype=np.float64)
    rgb = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    return (*(round(float(v), 5) for v in rgb), *srgb[3:])


def hull(
    length: float = 4.0, beam: float = 1.4, depth: float = 0.7, stations: int = 24, around: int = 12
) -> Primitive:
    """A hull: half-ellipse sections narrowing to bow and stern, a flat deck on top.

    +X is the bow. The painted band just under the gunwale is a vertex colour (linear).
    """
    s = np.linspace(-1.0, 1.0, stations)
    theta = np.linspace(0.0, np.pi, around)
    ss, tt = np.meshgrid(s, theta, indexing="ij")
    width = beam / 2 * np.power(np.clip(1.0 - ss**2, 0.0, 1.0), 0.45)
    draft = depth * np.power(np.clip(1.0 - ss**4, 0.0, 1.0), 0.5)
    x = ss * length / 2
    y = -draft * np.sin(tt)
    z = width * np.cos(tt)
    grid = np.stack([x, y, z], axis=-1)
    du = np.gradient(grid, axis=0)
    dv = np.gradient(grid, axis=1)
    normals = np.cross(dv, du)
    length_n = np.linalg.norm(normals, axis=-1, keepdims=True)
    normals = np.where(length_n > 1e-9, normals / np.maximum(length_n, 1e-9), [0.0, -1.0, 0.0])
    uv = np.stack([(ss + 1) * 2.0, tt / np.pi], axis=-1)
    band = (tt < 0.35) | (tt > np.pi - 0.35)
    colour = np.where(band[..., None], linear(0.55, 0.08, 0.05, 1.0), [1.0, 1.0, 1.0, 1.0])
    i, j = np.meshgrid(np.arange(stations - 1), np.arange(around - 1), indexing="ij")
    a = (i * around + j).reshape(-1)
    b, c, d = a + around, a + around + 1, a + 1
    tris = np.stack([a, d, c, a, c, b], axis=1).reshape(-1)
    positions = grid.reshape(-1, 3)
    # The deck: a fan over the rim (theta = 0 and pi edges), facing up.
    rim = np.concatenate([grid[:, 0], grid[::-1, -1]])
    centre = rim.mean(axis=0, keepdims=True)
    deck = np.vstack([centre, rim])
    base = positions.shape[0]
    k = np.arange(rim.shape[0])
    fan = np.stack([np.full(k.size, base), base + 1 + (k + 1) % k.size, base + 1 + k], 1)
    deck_uv = np.stack([deck[:, 0] / length + 0.5, deck[:, 2] / beam + 0.5], 1) * 2.0
    return Primitive(
        np.vstack([positions, deck]).astype(np.float32),
        np.concatenate([tris, fan.reshape(-1)]).astype(np.uint32),
        np.vstack([normals.reshape(-1, 3), np.tile([0.0, 1.0, 0.0], (deck.shape[0], 1))]).astype(
            np.float32
        ),
        np.vstack([uv.reshape(-1, 2), deck_uv]).astype(np.float32),
        np.vstack([colour.reshape(-1, 4), np.tile([0.8, 0.7, 0.55, 1.0], (deck.shape[0], 1))]),
    )


def sail(height: float, foot: float) -> Primitive:
    """A triangular sail in the XY plane (double-sided material), luff along +Y."""
    positions = np.array([[0.0, 0.0, 0.0], [-foot, 0.0, 0.0], [0.0, height, 0.0]], np.float32)
    normals = np.tile(np.array([0.0, 0.0, 1.0], np.float32), (3, 1))
    uv = np.array([[0.0, 1.0], [1.0, 1.0], [0.0, 0.0]], np.float32)
    return Primitive(positions, np.array([0, 2, 1], np.uint32), normals, uv)


def pennant() -> Primitive:
    positions = np.array([[0.0, 0.0, 0.0], [0.0, -0.3, 0.0], [-0.7, -0.15, 0.0]], np.float32)
    normals = np.tile(np.array([0.0, 0.0, 1.0], np.float32), (3, 1))
    return Primitive(positions, np.array([0, 2, 1], np.uint32), normals)


def make_boat(out: Path) -> Path:
    g = GltfBuilder()
    planks = g.image_file("../textures/crate.png")
    wood = g.material("hull", linear(0.85, 0.75, 0.6, 1.0), texture=planks, roughness=0.8)
    spar = g.material("spar", linear(0.3, 0.2, 0.12, 1.0), roughness=0.6)
    cloth = g.material("sail", linear(0.95, 0.92, 0.85, 1.0), roughness=0.9, double_sided=True)
    flag = g.material("pennant", linear(0.85, 0.1, 0.05, 1.0), roughness=0.9, double_sided=True)
    hull_prim = hull()
    hull_prim.material = wood
    mast_prim = cylinder(0.07, 3.2, 12, taper=0.6)
    mast_prim.material = spar
    sail_prim = sail(2.7, 1.6)
    sail_prim.material = cloth
    flag_prim = pennant()
    flag_prim.material = flag
    boom_prim = cylinder(0.05, 1.7, 10)
    boom_prim.material = spar
    pennant_node = g.node("pennant", g.mesh([flag_prim], "pennant"), translation=(0, 3.2, 0))
    sail_node = g.node("sail", g.mesh([sail_prim], "sail"), translation=(-0.05, 0.35, 0))
    # The boom lies along -X: the cylinder's +Y turned by 90 degrees about Z.
    boom_node = g.node(
        "boom",
        g.mesh([boom_prim], "boom"),
        translation=(0, 0.3, 0),
        rotation=(0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)),
    )
    mast = g.node(
        "mast",
        g.mesh([mast_prim], "mast"),
        [sail_node, boom_node, pennant_node],
        translation=(0.45, 0.0, 0.0),
    )
    root = g.node("hull", g.mesh([hull_prim], "hull"), [mast])
    g.scene([root])
    return g.write_embedded(out / "models" / "boat.gltf")


def png_bytes(path: Path, size: int) -> bytes:
    with Image.open(path) as image:
        small = image.convert("RGB").resize((size, size), Image.Resampling.LANCZOS)
    stream = io.BytesIO()
    small.save(stream, format="PNG", optimize=True)
    return stream.getvalue()


def make_crate(out: Path, textures: Path) -> Path:
    g = GltfBuilder()
    diffuse = g.image(png_bytes(textures / "crate.png", 128))
    normal = g.image(png_bytes(textures / "crate_normal.png", 128))
    material = g.material("crate", texture=diffuse, normal_texture=normal, roughness=0.85)
    primitive = box()
    primitive.material = material
    g.scene([g.node("crate", g.mesh([primitive], "crate"))])
    return g.write_glb(out / "models" / "crate.glb")


def icosphere(subdivisions: int) -> tuple[np.ndarray, np.ndarray]:
    t = (1.0 + 5**0.5) / 2.0
    vertices = [
        (-1, t, 0),
        (1, t, 0),
        (-1, -t, 0),
        (1, -t, 0),
        (0, -1, t),
        (0, 1, t),
        (0, -1, -t),
        (0, 1, -t),
        (t, 0, -1),
        (t, 0, 1),
        (-t, 0, -1),
        (-t, 0, 1),
    ]
    faces = [
        (0, 11, 5),
        (0, 5, 1),
        (0, 1, 7),
        (0, 7, 10),
        (0, 10, 11),
        (1, 5, 9),
        (5, 11, 4),
        (11, 10, 2),
        (10, 7, 6),
        (7, 1, 8),
        (3, 9, 4),
        (3, 4, 2),
        (3, 2, 6),
        (3, 6, 8),
        (3, 8, 9),
        (4, 9, 5),
        (2, 4, 11),
        (6, 2, 10),
        (8, 6, 7),
        (9, 8, 1),
    ]
    v = [np.array(p, float) / np.linalg.norm(p) for p in vertices]
    cache: dict[tuple[int, int], int] = {}

    def middle(a: int, b: int) -> int:
        key = (min(a, b), max(a, b))
        if key not in cache:
            mid = (v[a] + v[b]) / 2.0
            v.append(mid / np.linalg.norm(mid))
            cache[key] = len(v) - 1
        return cache[key]

    for _ in range(subdivisions):
        faces = [
            f
            for a, b, c in faces
            for f in (
                (a, middle(a, b), middle(c, a)),
                (b, middle(b, c), middle(a, b)),
                (c, middle(c, a), middle(b, c)),
                (middle(a, b), middle(b, c), middle(c, a)),
            )
        ]
    return np.array(v), np.array(faces)


def make_rock(out: Path) -> Path:
    rng = np.random.default_rng([SEED, 3])
    unit, faces = icosphere(3)
    bumps = rng.normal(size=(6, 3))
    lumps = sum(np.sin(unit @ b * (1.5 + i)) * 0.12 / (1 + i) for i, b in enumerate(bumps))
    positions = unit * (1.0 + lumps)[:, None] * np.array([1.3, 0.8, 1.0])
    uv = np.stack([positions[:, 0] * 0.5 + positions[:, 2] * 0.3, positions[:, 1] * 0.6], 1)
    models = out / "models"
    write_mtl(
        models / "rock material.mtl",
        {
            "granite": {
                "Kd": "0.9 0.88 0.85",
                "Ks": "0.15 0.15 0.15",
                "Ns": "18",
                "map_Kd": "../textures/rock.png",
                "map_Bump": "-bm 1.0 ../textures/rock_normal.png",
            }
        },
    )
    group = ObjGroup(
        "boulder",
        "granite",
        [[(a + 1, a + 1, None), (b + 1, b + 1, None), (c + 1, c + 1, None)] for a, b, c in faces],
    )
    path = write_obj(
        models / "rock.obj", positions, [group], texcoords=uv, mtllib="rock material.mtl"
    )
    text = path.read_text().replace("o boulder\n", "o boulder\ns 1\n")
    path.write_text(text)
    return path


def make_lantern(out: Path) -> Path:
    g = GltfBuilder()
    metal = g.material("metal", (1.0, 1.0, 1.0, 1.0), metallic=0.8, roughness=0.35)
    body = box((0.18, 0.25, 0.18))
    glow = np.where(
        (np.abs(body.positions[:, 1]) < 0.2)[:, None], [1.0, 0.8, 0.3, 1.0], [0.15, 0.12, 0.1, 1.0]
    )
    body.colours = glow
    body.material = metal
    roof = cylinder(0.24, 0.18, 8, taper=0.15)
    roof.colours = np.tile(linear(0.12, 0.1, 0.09, 1.0), (roof.positions.shape[0], 1))
    roof.material = metal
    ring = cylinder(0.04, 0.12, 6)
    ring.colours = np.tile(linear(0.3, 0.28, 0.25, 1.0), (ring.positions.shape[0], 1))
    ring.material = metal
    top = g.node("ring", g.mesh([ring], "ring"), translation=(0, 0.18, 0))
    cap = g.node("roof", g.mesh([roof], "roof"), [top], translation=(0, 0.25, 0))
    lantern = g.node("lantern", g.mesh([body], "body"), [cap])
    g.scene([lantern])
    return g.write_embedded(out / "models" / "lantern.gltf")


def make_all(out: Path, textures: Path | None = None) -> list[Path]:
    (out / "models").mkdir(parents=True, exist_ok=True)
    textures = textures or (DEFAULT_OUT / "textures")
    return [
        make_boat(out), make_crate(out, textures), make_rock(out), make_lantern(out),
        make_spheres(out),
    ]  # fmt: skip


def make_spheres(out: Path) -> Path:
    from tools.pbr_spheres import GOLD, write_spheres

    return write_spheres(out / "models" / "spheres.glb", colour=GOLD)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="asset folder")
    args = parser.parse_args(argv)
    for path in make_all(args.out):
        print(f"wrote {path} ({path.stat().st_size:,} bytes)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
