"""Open a pyglet window with an OpenGL 3.3 core context, and attach moderngl to it.

pyglet is imported inside these functions, never at module level: ``import
pyglet.window`` opens the display (it makes a hidden "shadow" window), which must not
happen on a machine without one, where we fall back to a headless still instead.
"""

from __future__ import annotations

import logging
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import moderngl

from engine.errors import TarnError
from engine.signal_safety import signals_deferred

if TYPE_CHECKING:
    import pyglet.window

log = logging.getLogger(__name__)

REQUIRED_GL = (3, 3)


class DisplayUnavailable(TarnError):
    """There is no display to open a window on (no ``DISPLAY``, or it refused us)."""


class GLVersionError(TarnError):
    """The driver cannot give an OpenGL 3.3 core context; the message names what it has."""


@dataclass
class WindowOptions:
    size: tuple[int, int] = (1280, 720)
    title: str = "Tarn"
    fullscreen: bool = False
    vsync: bool = True
    resizable: bool = True


def display_problem() -> str | None:
    """Why no window can open here, or None if one may (X11 needs ``DISPLAY``)."""
    if sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
        if os.environ.get("WAYLAND_DISPLAY"):
            return "WAYLAND_DISPLAY is set but DISPLAY is not: pyglet needs X11 (or XWayland)"
        return "DISPLAY is not set"
    return None


def open_window(options: WindowOptions) -> tuple[pyglet.window.Window, moderngl.Context]:
    """A visible window with a current 3.3+ core context, and moderngl attached to it.

    Raises :class:`DisplayUnavailable` when there is no display and
    :class:`GLVersionError` when the driver offers too old an OpenGL. Ctrl-C and SIGTERM
    wait until the driver has made its context (and its threads): see
    :mod:`engine.signal_safety`.
    """
    with signals_deferred():
        return _open_window(options)


def _open_window(options: WindowOptions) -> tuple[pyglet.window.Window, moderngl.Context]:
    problem = display_problem()
    if problem:
        raise DisplayUnavailable(problem)
    try:
        import pyglet
        import pyglet.window
    except Exception as exc:  # importing makes pyglet's shadow window: display and GL
        shown = os.environ.get("DISPLAY", "")
        # By name: pyglet's exception classes live in modules that fail to import here.
        if type(exc).__name__ in ("ContextException", "ConfigException"):
            raise GLVersionError(
                f"Tarn needs OpenGL 3.3 core, but the driver on display {shown!r} could not "
                f"create any OpenGL context: {exc}"
            ) from exc
        raise DisplayUnavailable(f"cannot connect to the display {shown!r}: {exc}") from exc

    major, minor = REQUIRED_GL
    # pyglet.gl.Config is the platform's concrete config at run time; its types name the
    # abstract base (the branch for building pyglet's docs).
    config = pyglet.gl.Config(  # type: ignore[abstract]
        major_version=major,
        minor_version=minor,
        forward_compatible=True,
        depth_size=24,
        double_buffer=True,
    )
    kwargs: dict[str, Any] = {
        "caption": options.title,
        "resizable": options.resizable,
        "vsync": options.vsync,
        "config": config,
    }
    if options.fullscreen:
        kwargs["fullscreen"] = True
    else:
        kwargs["width"], kwargs["height"] = options.size
    try:
        window = pyglet.window.Window(**kwargs)
    except pyglet.window.NoSuchConfigException as exc:
        raise GLVersionError(
            f"Tarn needs OpenGL {major}.{minor} core; the driver offers {_probe_version()} "
            f"({exc or 'no matching framebuffer configuration'})"
        ) from exc
    except (pyglet.gl.ContextException, pyglet.gl.ConfigException) as exc:
        raise GLVersionError(
            f"Tarn needs OpenGL {major}.{minor} core; the driver offers {_probe_version()} "
            f"and refused a core context: {exc}"
        ) from exc
    except pyglet.window.WindowException as exc:
        raise DisplayUnavailable(f"cannot open a window: {exc}") from exc
    try:
        ctx = attach_context()
    except BaseException:
        window.close()
        raise
    log.debug(
        "OpenGL %s on %s",
        ctx.info.get("GL_VERSION", ctx.version_code),
        ctx.info.get("GL_RENDERER", "?"),
    )
    return window, ctx


def attach_context(
    create: Callable[[], moderngl.Context] = moderngl.create_context,
) -> moderngl.Context:
    """moderngl on the current (pyglet) context, refused unless it is OpenGL 3.3 or newer."""
    try:
        ctx = create()
    except Exception as exc:  # glcontext raises plain Exception
        raise GLVersionError(
            f"Tarn needs OpenGL 3.3 core; the driver offers {_probe_version()}: {exc}"
        ) from exc
    major, minor = REQUIRED_GL
    if ctx.version_code < major * 100 + minor * 10:
        found = ctx.info.get("GL_VERSION", str(ctx.version_code))
        renderer = ctx.info.get("GL_RENDERER", "an unknown renderer")
        raise GLVersionError(
            f"Tarn needs OpenGL {major}.{minor} core; the driver offers OpenGL {found} ({renderer})"
        )
    return ctx


def _probe_version() -> str:
    """The version string of whatever context pyglet can make by default (best effort)."""
    try:
        import pyglet.gl

        context = pyglet.gl.current_context
        if context is None:
            return "no OpenGL context at all"
        info = context.get_info()
        return f"OpenGL {info.get_version_string()} ({info.get_renderer()})"
    except Exception as exc:  # the probe only decorates an error message; never mask it
        log.debug("could not probe the OpenGL version: %s", exc)
        return "an unknown OpenGL version"
