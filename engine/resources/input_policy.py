"""One policy for every file the engine reads: what kind of file, how big, how much it decodes to.

Files come from scene authors, plugin packs and the command line, so each read is bounded
before it starts: only regular files (a FIFO or ``/dev/zero`` would block or never end), a
size cap per kind of file checked with ``stat`` before a byte is read, and for images the
width, height and decoded size read from the header (Pillow opens lazily) and checked
against the driver's texture limits and a memory budget before anything is decoded. Every
failure, whatever the decoder raised, is an :class:`~engine.errors.InputError` naming the
file. Loaders use :func:`read_checked` (bytes: scenes, shaders, ``.raw`` heightmaps, models)
and :func:`open_image_checked` (images).
"""

from __future__ import annotations

import dataclasses
import os
import re
import stat
import warnings
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO, Literal

from PIL import Image, UnidentifiedImageError

from engine.errors import InputError, TarnError

MiB = 1024 * 1024

FileKind = Literal["scene", "shader", "image", "heightmap", "model", "manifest"]
ImagePurpose = Literal["texture", "cube face", "heightmap"]

# Only formats the engine documents: Pillow would otherwise try every plugin it has
# (EPS hands the file to Ghostscript), whatever the file's suffix says.
IMAGE_FORMATS = ("PNG", "JPEG", "TGA", "BMP")

# Environment overrides, read whenever limits are made (never at import): a person can
# raise a cap for one run without code, as pyglet's options can be.
ENV_PREFIX = "TARN_LIMIT_"

_FILE_TYPES = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISFIFO, "a FIFO"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


@dataclass(frozen=True)
class InputLimits:
    """The most one file may hold, and the most one image may decode to.

    ``*_bytes`` cap the file on disk; ``decoded_bytes`` caps one decoded image (a texture or
    each cube face) at four bytes a pixel; ``max_texture_size`` and ``max_cube_size`` are the
    driver's ``GL_MAX_TEXTURE_SIZE`` and ``GL_MAX_CUBE_MAP_TEXTURE_SIZE`` (see
    :meth:`for_context`); a heightmap is at most ``max_heightmap_side`` samples a side,
    which also caps a ``.raw`` file at that side squared.

    The rest budget work, not bytes, since a small file can ask for a great deal of it:
    model nodes, tree depth, vertices and indices (checked from a file's counts before
    arrays are built), the characters of a scene's names and description (checked in the
    text before TOML is parsed), the pixels of a render target (``--size``), and the GPU
    bytes of one heightmap's mesh (from its side, before the mesh is built or uploaded).
    """

    scene_bytes: int = 16 * MiB
    shader_bytes: int = 1 * MiB
    image_bytes: int = 128 * MiB
    model_bytes: int = 256 * MiB
    manifest_bytes: int = 1 * MiB  # a cube map's cubemap.toml
    decoded_bytes: int = 256 * MiB  # 8192 x 8192 RGBA
    max_texture_size: int = 16384
    max_cube_size: int = 16384
    max_heightmap_side: int = 4097
    max_model_nodes: int = 8192  # an entity each: 8,192 parts make a ~0.5 s frame here
    max_model_objects: int = 250_000  # JSON objects in one glTF: nodes, accessors, ...
    max_model_depth: int = 256  # parent links from a root to its deepest node
    max_model_vertices: int = 4 * 1024 * 1024  # one model, all primitives (~80 bytes each)
    max_model_indices: int = 12 * 1024 * 1024  # one model's triangle corners (4 Mi triangles)
    max_name_chars: int = 256  # an entity's name
    max_description_chars: int = 4096  # a scene's description: no scene string is longer
    max_render_pixels: int = 8 * 1024 * 1024  # --size: 3840x2160 and 4096x2048 fit
    heightmap_gpu_bytes: int = 512 * MiB  # one heightmap's vertex and index buffers

    def file_bytes(self, kind: FileKind) -> int:
        """The size cap for one file of ``kind`` (a ``.raw`` heightmap: side squared)."""
        if kind == "heightmap":
            return self.max_heightmap_side**2
        return int(getattr(self, f"{kind}_bytes"))

    def max_side(self, purpose: ImagePurpose) -> int:
        if purpose == "cube face":
            return self.max_cube_size
        if purpose == "heightmap":
            return self.max_heightmap_side
        return self.max_texture_size

    @classmethod
    def for_context(cls, ctx: Any, **overrides: int) -> InputLimits:
        """Limits with the texture sizes ``ctx``'s driver supports, then env and overrides."""
        info: Mapping[str, Any] = getattr(ctx, "info", {}) or {}
        driver: dict[str, int] = {}
        for attr, key in (
            ("max_texture_size", "GL_MAX_TEXTURE_SIZE"),
            ("max_cube_size", "GL_MAX_CUBE_MAP_TEXTURE_SIZE"),
        ):
            value = info.get(key)
            if isinstance(value, int) and value > 0:
                driver[attr] = value
        return cls.from_env(None, **driver, **overrides)

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None, **values: int) -> InputLimits:
        """Defaults, then ``TARN_LIMIT_<FIELD>`` from the environment, then ``values``.

        An environment value may only lower a driver limit, never raise it past what the
        driver can upload.
        """
        environ = os.environ if environ is None else environ
        from_environ: dict[str, int] = {}
        for item in dataclasses.fields(cls):
            name = ENV_PREFIX + item.name.upper()
            text = environ.get(name)
            if text is None:
                continue
            try:
                number = int(text)
            except ValueError:
                raise TarnError(f"{name}={text!r}: expected a whole number") from None
            if number <= 0:
                raise TarnError(f"{name}={text!r}: must be positive")
            from_environ[item.name] = number
        merged = {**from_environ, **values}
        for name in ("max_texture_size", "max_cube_size"):
            if name in from_environ and name in values:
                merged[name] = min(from_environ[name], values[name])
        return cls(**merged)


def limit_hint(field: str) -> str:
    """How a person raises the limit ``field`` for one run: its environment variable."""
    return f"{ENV_PREFIX}{field.upper()}"


def over_limit(what: str, found: int, field: str, limits: InputLimits, unit: str = "") -> str:
    """``what`` is ``found``, over the limit ``field`` holds, and how to raise it: the one
    wording every work budget reports (a count checked before the work it would cost)."""
    limit = int(getattr(limits, field))
    unit = f" {unit}" if unit else ""
    return f"{what} is {found:,}{unit}, over the limit of {limit:,} ({limit_hint(field)} raises it)"


def check_budget(
    path: str | Path, what: str, found: int, field: str, limits: InputLimits, unit: str = ""
) -> None:
    """Refuse the file at ``path`` when ``found`` is over the limit ``field`` of ``limits``."""
    if found > int(getattr(limits, field)):
        raise InputError(Path(path), over_limit(what, found, field, limits, unit))


def default_limits() -> InputLimits:
    """The limits for reads with no GL context at hand (scene files, tools)."""
    return InputLimits.from_env()


def check_file(path: str | Path, kind: FileKind, limits: InputLimits | None = None) -> int:
    """Return the size of ``path`` if it is a regular file within the cap for ``kind``.

    ``stat`` follows symlinks (the finders have already checked where they lead), and never
    opens anything, so a FIFO cannot block here.
    """
    path = Path(path)
    limits = limits or default_limits()
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise InputError(path, "file not found") from None
    except OSError as exc:
        raise InputError(path, f"cannot read the file: {exc.strerror or exc}") from None
    return _checked_size(path, info, kind, limits)


def read_checked(path: str | Path, kind: FileKind, limits: InputLimits | None = None) -> bytes:
    """The bytes of a regular file of ``kind`` within its size cap, or an InputError.

    The file is opened non-blocking and checked again through its descriptor, so a FIFO
    swapped in after the first check cannot block either, and a file that grows while it is
    read is cut off at the cap plus one byte and refused.
    """
    path = Path(path)
    limits = limits or default_limits()
    with _open_checked(path, kind, limits) as (stream, size):
        cap = limits.file_bytes(kind)
        try:
            # As much as the file holds and one byte more, to see it grow: read(cap + 1)
            # would allocate the whole cap (256 MiB for a model) whatever the file's size.
            data = stream.read(min(cap, size) + 1)
        except OSError as exc:
            raise InputError(path, f"cannot read the file: {exc.strerror or exc}") from None
    if len(data) > cap:
        raise InputError(path, _too_big(len(data), cap, kind, grew=len(data) != size))
    return data


@contextmanager
def open_image_checked(
    path: str | Path,
    limits: InputLimits | None = None,
    purpose: ImagePurpose = "texture",
) -> Iterator[Image.Image]:
    """Open an image lazily and check its header; decoding happens in the ``with`` body.

    Width and height come from the header before a pixel is decoded: each must be within
    the driver's limit for ``purpose`` (or the heightmap cap), and four bytes a pixel within
    ``limits.decoded_bytes``. Any exception the decoder raises inside the body, of whatever
    type (Pillow's decompression-bomb error is not an OSError), becomes an InputError.
    """
    path = Path(path)
    limits = limits or default_limits()
    with _open_checked(path, "image", limits) as (stream, _size):
        try:
            with warnings.catch_warnings():
                # Our own budget below decides; Pillow's bomb warning would only be noise.
                warnings.simplefilter("ignore", Image.DecompressionBombWarning)
                image = Image.open(stream, formats=IMAGE_FORMATS)
        except Image.DecompressionBombError as exc:
            raise InputError(path, _bomb(exc)) from None
        except UnidentifiedImageError:
            formats = ", ".join(IMAGE_FORMATS[:-1]) + " or " + IMAGE_FORMATS[-1]
            raise InputError(path, f"not a readable image (not a {formats} file)") from None
        except Exception as exc:
            raise InputError(path, f"not a readable image ({_describe(exc)})") from None
        with image:
            check_image_header(path, image.size, purpose, limits)
            try:
                yield image
            except TarnError:
                raise
            except Exception as exc:  # every decoder failure, MemoryError included
                raise InputError(path, f"not a readable image ({_describe(exc)})") from None


def check_image_header(
    path: str | Path, size: tuple[int, int], purpose: ImagePurpose, limits: InputLimits
) -> None:
    """Refuse an image whose size the driver cannot take or the memory budget cannot hold."""
    width, height = size
    if width < 1 or height < 1:
        raise InputError(Path(path), f"image is {width}x{height}, which holds no pixels")
    side = limits.max_side(purpose)
    if width > side or height > side:
        what = {
            "texture": "the driver's maximum texture size (GL_MAX_TEXTURE_SIZE)",
            "cube face": "the driver's maximum cube-map size (GL_MAX_CUBE_MAP_TEXTURE_SIZE)",
            "heightmap": "the heightmap limit (TARN_LIMIT_MAX_HEIGHTMAP_SIDE)",
        }[purpose]
        raise InputError(Path(path), f"{purpose} is {width}x{height}, larger than {what} {side}")
    decoded = width * height * 4
    if decoded > limits.decoded_bytes:
        raise InputError(
            Path(path),
            f"{purpose} is {width}x{height}, which decodes to {_mb(decoded)}, over the "
            f"{_mb(limits.decoded_bytes)} budget for one image (TARN_LIMIT_DECODED_BYTES)",
        )


@contextmanager
def _open_checked(
    path: Path, kind: FileKind, limits: InputLimits
) -> Iterator[tuple[BinaryIO, int]]:
    check_file(path, kind, limits)  # before open(): a FIFO must not even be opened
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    flags |= getattr(os, "O_NOCTTY", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        raise InputError(path, "file not found") from None
    except OSError as exc:
        raise InputError(path, f"cannot read the file: {exc.strerror or exc}") from None
    with os.fdopen(fd, "rb") as stream:
        size = _checked_size(path, os.fstat(fd), kind, limits)  # what was actually opened
        yield stream, size


def file_type(path: str | Path) -> str:
    """What ``path`` is, in words (``a FIFO``, ``a folder``, ``a regular file``, ``missing``)."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return "missing"
    return _type_name(mode)


def _type_name(mode: int) -> str:
    if stat.S_ISREG(mode):
        return "a regular file"
    return next((name for test, name in _FILE_TYPES if test(mode)), "not a plain file")


def _checked_size(path: Path, info: os.stat_result, kind: FileKind, limits: InputLimits) -> int:
    mode = info.st_mode
    if not stat.S_ISREG(mode):
        raise InputError(path, f"not a regular file ({_type_name(mode)})")
    cap = limits.file_bytes(kind)
    if info.st_size > cap:
        raise InputError(path, _too_big(info.st_size, cap, kind))
    return int(info.st_size)


def _too_big(size: int, cap: int, kind: FileKind, grew: bool = False) -> str:
    field = "MAX_HEIGHTMAP_SIDE" if kind == "heightmap" else f"{kind.upper()}_BYTES"
    note = " (it grew while being read)" if grew else ""
    if kind == "heightmap":
        side = round(cap**0.5)
        where = f"a .raw heightmap ({side} x {side} samples)"
    else:
        where = f"one {kind} file"
    found, limit = _mb(size), _mb(cap)
    if f"{size / MiB:.1f}" == f"{cap / MiB:.1f}":  # 16 MiB and a byte: say it in bytes
        found, limit = f"{size:,} bytes", f"{cap:,} bytes"
    return f"{found}{note} is over the {limit} limit for {where} ({ENV_PREFIX}{field})"


def _mb(size: int) -> str:
    if size < 100_000:
        return f"{size:,} bytes"
    return f"{size / MiB:.0f} MiB" if size % MiB == 0 else f"{size / MiB:.1f} MiB"


def _bomb(exc: Exception) -> str:
    """Pillow's decompression-bomb refusal, in the engine's words where its text allows."""
    numbers = [int(n) for n in re.findall(r"\d+", str(exc))]
    if len(numbers) >= 2:
        pixels, limit = numbers[0], numbers[1]
        return (
            f"image too large to decode: {pixels:,} pixels, over the {limit:,} that Pillow "
            "decodes at most (its decompression-bomb limit)"
        )
    return f"image too large to decode ({exc})"


def _describe(exc: BaseException) -> str:
    text = str(exc).strip()
    if isinstance(exc, OSError | SyntaxError | ValueError) and text:
        return text
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__
