"""Write a file so that a failure never destroys it: a temporary file, then a rename.

A full disk, a file-size limit or an unwritable folder used to leave a cut-off PNG where
a good one was. Here the bytes go to a hidden temporary file beside the target, are
flushed to disk, and only then replace the target in one ``os.replace``: a reader sees
the old file or the new one, never half of either, and a failure leaves the old file and
no temporary behind.
"""

from __future__ import annotations

import os
import secrets
import stat
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

from PIL import Image

from engine.errors import WriteError

_CREATE = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)


def write_atomically(path: str | Path, write: Callable[[BinaryIO], object]) -> Path:
    """Have ``write`` fill a temporary file, then rename it over ``path``.

    An ``OSError`` anywhere becomes :class:`WriteError` naming ``path`` and the reason;
    anything else ``write`` raises passes through. Either way the temporary file is gone.
    A symbolic link at ``path`` is followed, so the file it points to is the one replaced.
    """
    path = Path(path)
    if path.is_symlink():
        path = path.resolve()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = _create_temporary(path)
    except OSError as exc:
        raise WriteError(path, _reason(exc)) from None
    try:
        with os.fdopen(handle, "wb") as stream:
            write(stream)
            stream.flush()
            os.fsync(stream.fileno())  # the bytes are on disk before the name points at them
        _keep_mode(path, temporary)
        os.replace(temporary, path)
    except BaseException as exc:
        temporary.unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise WriteError(path, _reason(exc)) from None
        raise
    fsync_folder(path.parent)  # the rename itself survives a crash
    return path


def save_image(image: Image.Image, path: str | Path) -> Path:
    """Write ``image`` to ``path`` in the format its suffix names, atomically."""
    path = Path(path)
    image_format = Image.registered_extensions().get(path.suffix.lower())
    if image_format is None:
        raise WriteError(path, f"unknown image format {path.suffix or '(no suffix)'!r}")
    return write_atomically(path, lambda stream: image.save(stream, format=image_format))


def fsync_folder(folder: Path) -> None:
    """Make a rename in ``folder`` durable, where the file system can."""
    try:
        handle = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(handle)
    except OSError:  # some file systems cannot sync a folder; the rename still happened
        pass
    finally:
        os.close(handle)


def _create_temporary(path: Path) -> tuple[int, Path]:
    """A new hidden file beside ``path``, made with mode 0o666 so the umask applies (as
    for any new file) without reading the umask, which only changing it can do."""
    for _ in range(100):
        temporary = path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")
        try:
            return os.open(temporary, _CREATE, 0o666), temporary
        except FileExistsError:
            continue
    raise FileExistsError(f"no free temporary name beside {path}")


def _keep_mode(path: Path, temporary: Path) -> None:
    """A replaced file keeps its permissions; a new one has what the umask gave it."""
    try:
        mode = stat.S_IMODE(os.stat(path).st_mode)
    except FileNotFoundError:
        return
    os.chmod(temporary, mode)


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc) or type(exc).__name__
