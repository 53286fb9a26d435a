"""The engine's exception types: each message names the file or entity and what is wrong."""

from __future__ import annotations

from pathlib import Path


class TarnError(Exception):
    """Base of every error the engine raises on purpose."""


class ResourceError(TarnError):
    """A resource file is missing, unreadable or has the wrong shape."""


class InputError(ResourceError):
    """A file breaks the input policy (not a regular file, too big) or does not decode.

    ``path`` is the file and ``reason`` what is wrong with it, so a caller that names the
    file its own way (a scene error) can reuse the reason alone.
    """

    def __init__(self, path: str | Path, reason: str) -> None:
        self.path = Path(path)
        self.reason = reason
        super().__init__(f"{path}: {reason}")


class ShaderError(ResourceError):
    """A shader failed to compile or link; ``locations`` are ``(file, line)`` pairs.

    ``files`` are the sources read before the failure (an include cycle's whole chain, say):
    what a hot reloader watches for the fix.
    """

    def __init__(
        self,
        message: str,
        locations: list[tuple[str, int]] | None = None,
        files: list[Path] | None = None,
    ) -> None:
        super().__init__(message)
        self.locations = locations or []
        self.files = files or []


class PipelineError(TarnError):
    """The render-pass order is invalid: unknown name, duplicate or cycle."""


class SceneError(TarnError):
    """A scene document is malformed; the message names the entity and the field."""


class PluginError(TarnError):
    """A plugin failed to load or declares what the engine cannot use.

    The message names the plugin's distribution, its entry point and what is wrong.
    """


class WriteError(TarnError):
    """A file (a screenshot, a rendered still) could not be written; any old one is kept.

    ``path`` is the file meant and ``reason`` what stopped it ("No space left on device").
    """

    def __init__(self, path: str | Path, reason: str) -> None:
        self.path = Path(path)
        self.reason = reason
        super().__init__(f"{path}: cannot write: {reason}")
