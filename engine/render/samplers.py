"""Sampler settings written as text (``"clamp mirror linear_mipmap_linear linear"``).

A model file says per texture use how it wraps and filters; the texture itself is shared
by every use (and by other files), so the settings live in a sampler object bound beside
it for one draw and cleared after it, never in the texture's own parameters.
"""

from __future__ import annotations

import ctypes
from typing import Any

import moderngl

from engine.errors import TarnError
from engine.resources.gl_functions import gl_functions

GL_TEXTURE_WRAP_S = 0x2802
GL_TEXTURE_WRAP_T = 0x2803
WRAPS = {"repeat": 0x2901, "clamp": 0x812F, "mirror": 0x8370}
FILTERS = {
    "nearest": moderngl.NEAREST,
    "linear": moderngl.LINEAR,
    "nearest_mipmap_nearest": moderngl.NEAREST_MIPMAP_NEAREST,
    "linear_mipmap_nearest": moderngl.LINEAR_MIPMAP_NEAREST,
    "nearest_mipmap_linear": moderngl.NEAREST_MIPMAP_LINEAR,
    "linear_mipmap_linear": moderngl.LINEAR_MIPMAP_LINEAR,
}
DEFAULT = ("repeat", "repeat", "linear_mipmap_linear", "linear")


def parse_sampler(spec: str) -> tuple[str, str, str, str]:
    """``(wrap_s, wrap_t, minify, magnify)`` from a spec; missing words take the defaults."""
    words = spec.split()
    if len(words) > 4:
        raise TarnError(f"sampler {spec!r}: at most four words (wrap_s wrap_t min mag)")
    full = (*words, *DEFAULT[len(words) :])
    for word in full[:2]:
        if word not in WRAPS:
            raise TarnError(f"sampler {spec!r}: wrap {word!r} is not one of {', '.join(WRAPS)}")
    for word in full[2:]:
        if word not in FILTERS:
            raise TarnError(f"sampler {spec!r}: filter {word!r} is not one of {', '.join(FILTERS)}")
    if full[3] not in ("nearest", "linear"):
        raise TarnError(f"sampler {spec!r}: magnification is nearest or linear")
    return full[0], full[1], full[2], full[3]


def sampler_spec(wrap_s: str, wrap_t: str, minify: str, magnify: str) -> str:
    return f"{wrap_s} {wrap_t} {minify} {magnify}"


def make_sampler(ctx: moderngl.Context, spec: str, anisotropy: float) -> moderngl.Sampler:
    """A new sampler object for ``spec`` (the caller owns and releases it).

    moderngl's sampler knows only repeat or clamp, so a mirrored wrap is set through GL.
    """
    wrap_s, wrap_t, minify, magnify = parse_sampler(spec)
    mipmapped = "mipmap" in minify
    sampler = ctx.sampler(
        filter=(FILTERS[minify], FILTERS[magnify]),
        repeat_x=wrap_s != "clamp",
        repeat_y=wrap_t != "clamp",
        anisotropy=anisotropy if mipmapped else 1.0,
    )
    mirrored = [(GL_TEXTURE_WRAP_S, wrap_s), (GL_TEXTURE_WRAP_T, wrap_t)]
    if any(wrap == "mirror" for _, wrap in mirrored):
        functions = _functions(ctx)
        for parameter, wrap in mirrored:
            if wrap == "mirror":
                functions["glSamplerParameteri"](_name(sampler), parameter, WRAPS["mirror"])
    return sampler


def _functions(ctx: moderngl.Context) -> dict[str, Any]:
    signature = {"glSamplerParameteri": (None, ctypes.c_uint, ctypes.c_uint, ctypes.c_int)}
    functions = gl_functions(ctx, signature)
    if functions is None:
        raise TarnError("mirrored texture wrap needs glSamplerParameteri, which is unreachable")
    return functions


def _name(sampler: moderngl.Sampler) -> int:
    """The GL name of a sampler: moderngl 5.13 keeps it private (``_glo``)."""
    return int(sampler._glo)  # type: ignore[attr-defined]
