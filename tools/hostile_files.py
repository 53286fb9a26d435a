"""Crafted bad input: huge-but-tiny images, truncated files, FIFOs, sparse giants.

Each helper writes a file that costs next to nothing to make (no big allocation in the test
process) but would make a naive loader block, allocate gigabytes or raise an odd exception.
"""

from __future__ import annotations

import os
import resource
import struct
import subprocess
import zlib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from PIL import Image

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
CHANNELS = {0: 1, 2: 3, 4: 2, 6: 4}  # PNG colour type -> samples per pixel


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def _ihdr(width: int, height: int, colour_type: int, bit_depth: int) -> bytes:
    return _chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, bit_depth, colour_type, 0, 0, 0))


def blank_png(
    path: Path, width: int, height: int, colour_type: int = 0, bit_depth: int = 8
) -> Path:
    """A real, decodable all-zero PNG of any size, compressed row by row (a few KB to MB)."""
    row = b"\0" + bytes(width * CHANNELS[colour_type] * bit_depth // 8)
    compressor = zlib.compressobj(9)
    parts = [compressor.compress(row) for _ in range(height)]
    parts.append(compressor.flush())
    body = _chunk(b"IDAT", b"".join(parts))
    ihdr = _ihdr(width, height, colour_type, bit_depth)
    path.write_bytes(PNG_SIGNATURE + ihdr + body + _chunk(b"IEND", b""))
    return path


def header_only_png(path: Path, width: int, height: int, colour_type: int = 2) -> Path:
    """A PNG whose header claims ``width`` x ``height`` but holds one row: tiny, any size."""
    row = b"\0" + bytes(min(width, 64) * CHANNELS[colour_type])
    data = _chunk(b"IDAT", zlib.compress(row))
    ihdr = _ihdr(width, height, colour_type, 8)
    path.write_bytes(PNG_SIGNATURE + ihdr + data + _chunk(b"IEND", b""))
    return path


def truncated_png(path: Path, width: int = 64, height: int = 64, colour_type: int = 2) -> Path:
    """A valid PNG cut off halfway through its pixel data."""
    full = blank_png(path, width, height, colour_type=colour_type).read_bytes()
    path.write_bytes(full[: len(full) // 2])
    return path


def sparse_file(path: Path, size: int) -> Path:
    """A file of ``size`` zero bytes that takes no disk space (a hole)."""
    with open(path, "wb") as stream:
        stream.truncate(size)
    return path


def fifo(path: Path) -> Path:
    """A named pipe with no writer: opening it for reading blocks a naive loader forever."""
    os.mkfifo(path)
    return path


def eps_as_png(path: Path) -> Path:
    """PostScript under a .png name: Pillow would hand it to Ghostscript if it could."""
    path.write_bytes(b"%!PS-Adobe-3.0 EPSF-3.0\n%%BoundingBox: 0 0 10 10\nshowpage\n")
    return path


# ---- the places the bad files go: a scene naming them, a --skybox folder --------------

FACES = ("px", "nx", "py", "ny", "pz", "nz")
SCENE = """\
[scene]
name = "hostile"
version = 1
passes = ["skybox", "terrain"]

[[entities]]
name = "camera"
camera = {{ position = [0.0, 0.0, 6.0] }}

[[entities]]
name = "sky"
skybox = {{ cubemap = "cubemaps/sky" }}

[[entities]]
name = "block"
transform = {{}}
mesh = {{ kind = "{kind}"{source} }}
terrain = {{}}

[entities.material]
program = "terrain"
textures = {{ u_diffuse = "{texture}", u_bump = "textures/rock_normal.png" }}
"""


def scene_with(
    folder: Path, texture: str = "textures/rock.png", heightmap: str | None = None
) -> Path:
    """``level.toml`` in ``folder``: a cube (or the ``heightmap``) textured by ``texture``."""
    kind, source = ("heightmap", f', source = "{heightmap}"') if heightmap else ("cube", "")
    path = folder / "level.toml"
    path.write_text(SCENE.format(kind=kind, source=source, texture=texture))
    return path


def sky_with(folder: Path, face: Callable[[Path], object]) -> Path:
    """A --skybox folder of five good faces and ``face`` making ``px``."""
    sky = folder / "sky"
    sky.mkdir()
    for name in FACES[1:]:
        Image.new("RGB", (8, 8), (10, 20, 30)).save(sky / f"{name}.png")
    face(sky / "px.png")
    return sky


# ---- places a write fails: a read-only folder, a full disk, a file-size limit ---------


class CannotArrange(RuntimeError):
    """This machine cannot set the case up (no root for a mount, say): skip, not fail."""


@contextmanager
def read_only_folder(folder: Path) -> Iterator[Path]:
    """``folder`` (made if missing) read-only for this user while the block runs.

    chmod does not stop root, so as root the folder is bind-mounted read-only over
    itself, its files still in place.
    """
    folder.mkdir(parents=True, exist_ok=True)
    if os.geteuid() != 0:
        mode = folder.stat().st_mode
        folder.chmod(0o555)
        try:
            yield folder
        finally:
            folder.chmod(mode)
        return
    _mount(["--bind", str(folder), str(folder)])
    try:
        _mount(["-o", "remount,bind,ro", str(folder)])
        yield folder
    finally:
        subprocess.run(["umount", str(folder)], check=False, capture_output=True)


@contextmanager
def full_disk(folder: Path, kib: int = 64) -> Iterator[Path]:
    """``folder`` on a file system of ``kib`` KiB (root only): a write past it is ENOSPC."""
    folder.mkdir(parents=True, exist_ok=True)
    if os.geteuid() != 0:
        raise CannotArrange("a small file system needs root to mount")
    _mount(["-t", "tmpfs", "-o", f"size={kib}k", "tmpfs", str(folder)])
    try:
        yield folder
    finally:
        subprocess.run(["umount", str(folder)], check=False, capture_output=True)


def limit_file_size(limit: int) -> Callable[[], None]:
    """A ``preexec_fn`` capping files the child writes at ``limit`` bytes (EFBIG past it,
    Errno 27: what a full quota or a FAT32 stick gives). Python ignores SIGXFSZ already."""

    def apply() -> None:
        _, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, hard))

    return apply


def _mount(args: list[str]) -> None:
    result = subprocess.run(["mount", *args], capture_output=True, text=True)
    if result.returncode != 0:
        raise CannotArrange(f"mount {' '.join(args)}: {result.stderr.strip()}")


# ---- small files that ask for a lot of work: node trees, chains, faces, long strings --

# One triangle in a data: URI buffer (three float32 positions), for node files to name.
_TRIANGLE_URI = (
    "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA"
)


def _gltf_head(nodes_key_first: bool = False) -> str:
    return (
        '{"asset":{"version":"2.0"},'
        f'"buffers":[{{"byteLength":36,"uri":"{_TRIANGLE_URI}"}}],'
        '"bufferViews":[{"buffer":0,"byteLength":36}],'
        '"accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",'
        '"min":[0,0,0],"max":[1,1,0]}],'
        '"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],'
    )


def many_nodes_gltf(path: Path, count: int) -> Path:
    """A glTF of ``count`` sibling nodes, each drawing one triangle (~35 bytes a node),
    written in pieces so the test process never holds the text."""
    with open(path, "w") as out:
        out.write(_gltf_head() + '"nodes":[')
        piece = ",".join(['{"mesh":0,"translation":[1,2,3]}'] * 1000)
        for block in range(count // 1000):
            out.write(("," if block else "") + piece)
        rest = count % 1000
        if rest:
            out.write(("," if count >= 1000 else "") + ",".join(['{"mesh":0}'] * rest))
        out.write("]}")
    return path


def node_chain_gltf(path: Path, depth: int) -> Path:
    """A glTF whose nodes form one chain ``depth`` long: node i's only child is node i+1."""
    with open(path, "w") as out:
        out.write(_gltf_head() + '"nodes":[')
        for start in range(0, depth, 1000):
            items = []
            for index in range(start, min(depth, start + 1000)):
                child = f',"children":[{index + 1}]' if index + 1 < depth else ""
                items.append(f'{{"mesh":0{child}}}')
            out.write(("," if start else "") + ",".join(items))
        out.write("]}")
    return path


def many_faces_obj(path: Path, faces: int) -> Path:
    """An OBJ of three vertices and ``faces`` copies of the one triangle (8 bytes a face)."""
    with open(path, "w") as out:
        out.write("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
        block = "f 1 2 3\n" * 10_000
        for _ in range(faces // 10_000):
            out.write(block)
        out.write("f 1 2 3\n" * (faces % 10_000))
    return path


MODEL_SCENE = """\
[scene]
name = "hostile model"
version = 1
passes = ["lit"]

[[entities]]
name = "camera"
camera = {{ position = [0.0, 0.0, 6.0] }}

[[entities]]
name = "thing"
transform = {{}}
model = {{ source = "{model}" }}
"""


def scene_with_model(folder: Path, model: str) -> Path:
    """``level.toml`` in ``folder`` drawing the model file ``model`` (beside it)."""
    path = folder / "level.toml"
    path.write_text(MODEL_SCENE.format(model=model))
    return path


def scene_with_long_text(folder: Path, field: str, chars: int) -> Path:
    """A good scene whose scene ``description`` or first entity ``name`` is ``chars`` long."""
    path = scene_with(folder)
    text = path.read_text()
    long = "x" * chars
    if field == "description":
        text = text.replace('name = "hostile"\n', f'name = "hostile"\ndescription = "{long}"\n')
    else:
        text = text.replace('name = "camera"', f'name = "{long}"', 1)
    path.write_text(text)
    return path
