"""Write frame, light and material state into a program: shared by every pass."""

from __future__ import annotations

from typing import Any

import moderngl
import numpy as np

from engine.components import Light, Material, Mesh, Transform
from engine.errors import TarnError
from engine.render.frame import Frame

MAX_LIGHTS = 8


_DTYPES = {"f": np.float32, "i": np.int32, "u": np.uint32, "d": np.float64}
_IMMUTABLE = (tuple, int, float, bool, str)


def set_uniform(program: moderngl.Program, name: str, value: Any) -> None:
    """Set ``name`` if the program uses it; drivers drop unused uniforms, so absence is fine.

    The bytes last written are kept in ``program.extra``, so a value that did not change
    since the last frame costs a comparison, not a GL call. A new program (a hot reload)
    starts with an empty cache and so receives every value again.
    """
    member = program.get(name, None)
    if member is None:
        return
    cache = program.extra
    if cache is None:
        cache = program.extra = {}
    last = cache.get(name)
    # The very same immutable value as last time (a tuple, a number, or a read-only array
    # such as a cached model matrix): nothing to pack or compare.
    if last is not None and last[0] is value and _is_immutable(value):
        return
    data = uniform_bytes(member, value)
    if last is None or last[1] != data:
        member.write(data)
    cache[name] = (value, data)


def _is_immutable(value: Any) -> bool:
    if isinstance(value, np.ndarray):
        return not value.flags.writeable
    return isinstance(value, _IMMUTABLE)


def uniform_bytes(member: moderngl.Uniform, value: Any) -> bytes:
    """Pack ``value`` as the uniform's GL type; matrices column-major; arrays trimmed."""
    array = np.asarray(value)
    if array.shape in ((4, 4), (3, 3)):
        array = array.T  # column vectors in Python, column-major in GLSL
    flat = np.ascontiguousarray(array, dtype=_DTYPES.get(member.fmt[-1], np.float32)).reshape(-1)
    count = member.dimension * member.array_length
    if flat.size < count:
        raise TarnError(
            f"uniform {member.name!r} needs {count} values ({member.fmt} x "
            f"{member.array_length}), got {flat.size}"
        )
    return flat[:count].tobytes()


def apply_frame(program: moderngl.Program, frame: Frame) -> None:
    """The frame's camera and time; packed once per frame, written where a program differs."""
    packed = frame.__dict__.get("_packed_frame")
    if packed is None:
        packed = frame.__dict__["_packed_frame"] = {
            "u_view": np.ascontiguousarray(frame.view.T, dtype=np.float32).tobytes(),
            "u_projection": np.ascontiguousarray(frame.projection.T, dtype=np.float32).tobytes(),
            "u_camera_pos": np.asarray(frame.camera_position, dtype=np.float32).tobytes(),
            "u_time": np.float32(frame.time).tobytes(),
        }
    for name, data in packed.items():
        write_packed(program, name, data)
    set_uniform(program, "u_viewport", frame.viewport)


def write_packed(program: moderngl.Program, name: str, data: bytes) -> None:
    """Write already packed float bytes to a float uniform, skipping unchanged values."""
    member = program.get(name, None)
    if member is None:
        return
    if member.fmt[-1] != "f" or len(data) != 4 * member.dimension * member.array_length:
        raise TarnError(f"uniform {name!r} is declared {member.fmt}, not the engine's type")
    cache = program.extra
    if cache is None:
        cache = program.extra = {}
    last = cache.get(name)
    if last is None or last[1] != data:
        member.write(data)
    cache[name] = (None, data)


def apply_lights(program: moderngl.Program, lights: list[Light]) -> None:
    """Fill the ``u_light_*`` arrays; the shaders loop over ``u_light_count`` of them."""
    lights = lights[:MAX_LIGHTS]
    if "u_light_count" not in program:
        return
    set_uniform(program, "u_light_count", len(lights))
    if not lights:
        return
    for name, values in light_arrays(lights).items():
        set_uniform(program, name, values)


def apply_frame_lights(program: moderngl.Program, frame: Frame) -> None:
    """:func:`apply_lights` for the frame's lights, packed once per frame for every program."""
    if "u_light_count" not in program:
        return
    packed = frame.__dict__.get("_light_arrays")
    if packed is None:
        packed = frame.__dict__["_light_arrays"] = light_arrays(frame.lights[:MAX_LIGHTS])
    set_uniform(program, "u_light_count", min(len(frame.lights), MAX_LIGHTS))
    if frame.lights:
        for name, values in packed.items():
            set_uniform(program, name, values)


def light_arrays(lights: list[Light]) -> dict[str, tuple[float, ...]]:
    """The ``u_light_*`` arrays as flat tuples, padded to ``MAX_LIGHTS``."""
    padding = MAX_LIGHTS - len(lights)
    positions = [float(c) for light in lights for c in light.position] + [0.0] * 3 * padding
    colours = [float(c) for light in lights for c in light.colour] + [0.0] * 4 * padding
    radii = [float(light.radius) for light in lights] + [1.0] * padding
    return {
        "u_light_pos": tuple(positions),
        "u_light_colour": tuple(colours),
        "u_light_radius": tuple(radii),
    }


def apply_material(
    program: moderngl.Program, material: Material, frame: Frame, first_unit: int = 0
) -> int:
    """Bind the material's textures and set its uniforms; return the next free unit."""
    unit = first_unit
    for sampler, name in material.textures.items():
        if sampler in program:
            frame.resources.texture(name).use(unit)
            set_uniform(program, sampler, unit)
            unit += 1
    for sampler, name in material.cubemaps.items():
        if sampler in program:
            frame.resources.cubemap(name).use(unit)
            set_uniform(program, sampler, unit)
            unit += 1
    for name, value in material.uniforms.items():
        set_uniform(program, name, value)
    set_uniform(program, "u_texture_matrix", material.texture_matrix)
    return unit


def apply_gl_state(frame: Frame, material: Material) -> None:
    """Blending and depth writes as the material asks; depth test always on."""
    ctx = frame.ctx
    ctx.enable(moderngl.DEPTH_TEST)
    if material.blend:
        ctx.enable(moderngl.BLEND)
        ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
    else:
        ctx.disable(moderngl.BLEND)
    frame.target.depth_mask = material.depth_write


def draw_mesh(
    frame: Frame,
    transform: Transform,
    mesh: Mesh,
    material: Material,
    lights: list[Light],
) -> None:
    """Draw one mesh entity with its material: the common body of the lit passes."""
    resources = frame.resources
    program = resources.program(material.program)
    apply_frame(program, frame)
    if lights is frame.lights:
        apply_frame_lights(program, frame)
    else:
        apply_lights(program, lights)
    set_uniform(program, "u_model", transform.matrix())
    set_uniform(program, "u_normal_matrix", transform.normal_matrix())
    apply_material(program, material, frame)
    apply_gl_state(frame, material)
    resources.vertex_array(mesh, material.program).render()
