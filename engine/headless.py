"""A GL context with no window, through EGL: for stills, tests and benchmarks."""

from __future__ import annotations

import moderngl

from engine.errors import TarnError
from engine.signal_safety import signals_deferred

REQUIRED_GL = 330


def create_headless_context() -> moderngl.Context:
    """An OpenGL 3.3+ core context through EGL; a clear error if there is none.

    Ctrl-C and SIGTERM wait until the driver has made it (:mod:`engine.signal_safety`).
    """
    try:
        # moderngl's stubs type every **settings value as a dict; backend is a name.
        with signals_deferred():
            ctx = moderngl.create_standalone_context(require=REQUIRED_GL, backend="egl")  # type: ignore[arg-type]
    except Exception as exc:  # moderngl raises plain Exception subclasses from glcontext
        raise TarnError(
            f"cannot create a headless OpenGL {REQUIRED_GL // 100}.{REQUIRED_GL % 100 // 10} "
            f"core context through EGL: {exc}. Install the Mesa EGL and GL libraries "
            "(Debian: libegl1 libegl-mesa0 libgl1-mesa-dri)."
        ) from exc
    check_version(ctx)
    return ctx


def check_version(ctx: moderngl.Context) -> None:
    if ctx.version_code < REQUIRED_GL:
        found = ctx.info.get("GL_VERSION", str(ctx.version_code))
        raise TarnError(f"Tarn needs OpenGL 3.3 core; the driver offers {found}")
