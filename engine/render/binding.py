"""Write frame, light and material state into a program: shared by every pass."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any

import moderngl
import numpy as np

from engine.components import Light, Material, Mesh, Transform
from engine.errors import TarnError
from engine.render.frame import Frame
from engine.render.pass_base import Phase
from engine.render.state import ALPHA_BLEND, OPAQUE, CullFace, RenderState

log = logging.getLogger(__name__)

# The point lights every lit shader sees: one std140 uniform block (shaders/include/
# lights.glsl), three arrays of 16-byte elements and a count, 12,304 bytes of the 16 KB
# a uniform block may hold on any OpenGL 3.3 driver.
MAX_LIGHTS = 256
LIGHTS_BLOCK = "Lights"
LIGHTS_BINDING = 0
LIGHT_BLOCK_BYTES = 3 * 16 * MAX_LIGHTS + 16


_DTYPES: dict[str, type[np.generic]] = {
    "f": np.float32,
    "i": np.int32,
    "u": np.uint32,
    "d": np.float64,
}
_IMMUTABLE = (tuple, int, float, bool, str)


@dataclass
class DrawCall:
    """One draw worked out ahead: the uniform writes, texture binds and state it needs.

    Passes prepare every draw of a frame before any pass draws (``RenderPass.prepare``):
    on a CPU renderer a draw call evicts Python's caches, so Python that runs before the
    first draw runs several times faster than the same Python run between draws.
    ``depth`` is the distance the transparent phase sorts by (farthest first);
    ``instances`` draws the vertex array that many times in one call (None: once);
    ``phase`` lets one pass draw in several phases (a lit pass's translucent batches).
    """

    program: moderngl.Program | None = None
    vao: moderngl.VertexArray | None = None
    writes: list[tuple[str, Any, bytes]] = field(default_factory=list)  # name, member, bytes
    textures: list[tuple[Any, int]] = field(default_factory=list)
    samplers: list[tuple[Any, int]] = field(default_factory=list)  # cleared after the draw
    state: RenderState = OPAQUE
    depth: float = 0.0
    instances: int | None = None
    phase: Phase | None = None  # None: the phase of the pass that prepared it
    instance_source: Any = None  # binds per-instance attributes: .bind(vao, program, base)
    instance_base: int = 0

    def submit(self, frame: Frame) -> None:
        """Issue the GL calls, in the order they were prepared.

        A uniform write is skipped here, not when it was prepared, if the program already
        holds those bytes: draws are submitted in another order than they were prepared
        (the transparent phase sorts them), so only now is it known what the program holds.
        """
        if self.writes:
            assert self.program is not None
            cache = _cache(self.program)
            for name, member, data in self.writes:
                last = cache.get(name)
                if last is None or last[1] != data:
                    member.write(data)
                    cache[name] = (None, data)
        for texture, unit in self.textures:
            texture.use(unit)
        for sampler, unit in self.samplers:
            sampler.use(unit)
        frame.apply_state(self.state)
        if self.vao is None:
            self._clear_samplers()
            return
        counters = frame.counters
        counters.draw_calls += 1
        if self.instances is None:
            self.vao.render()
        else:
            if self.instance_source is not None:
                assert self.program is not None
                self.instance_source.bind(self.vao, self.program, self.instance_base)
            self.vao.render(instances=self.instances)
            counters.instances_drawn += self.instances
        self._clear_samplers()

    def _clear_samplers(self) -> None:
        # A sampler overrides its unit's texture for every later draw: unbind it now.
        for sampler, unit in self.samplers:
            sampler.clear(unit)

    def forget(self) -> None:
        """Never submitted. Its writes were never counted as made (the program's record of
        written values changes only when a write is), so there is nothing to undo."""


def material_state(material: Material, base: RenderState = OPAQUE) -> RenderState:
    """The render state a material asks for over ``base``: blending, depth writes, and
    back faces culled unless it is double-sided (front faces, as GL sees them, for a
    mirrored mesh: its outside winds clockwise)."""
    blend = ALPHA_BLEND if material.blend else None
    cull: CullFace | None = None
    if not material.double_sided:
        cull = "front" if material.mirrored else "back"
    if (base.blend, base.depth_write, base.cull) == (blend, material.depth_write, cull):
        return base
    return base.but(blend=blend, depth_write=material.depth_write, cull=cull)


def set_uniform(
    program: moderngl.Program, name: str, value: Any, into: DrawCall | None = None
) -> None:
    """Set ``name`` if the program uses it; drivers drop unused uniforms, so absence is fine.

    The bytes last written are kept in ``program.extra``, so a value that did not change
    since the last frame costs a comparison, not a GL call. A new program (a hot reload)
    starts with an empty cache and so receives every value again. With ``into`` the write
    is recorded for :meth:`DrawCall.submit`, which skips it if the program holds those
    bytes by then.
    """
    member = _uniform(program, name)
    if member is None:
        return
    if into is not None:
        into.writes.append((name, member, uniform_bytes(member, value)))
        return
    cache = _cache(program)
    last = cache.get(name)
    # The very same immutable value as last time (a tuple, a number, or a read-only array
    # such as a cached model matrix): nothing to pack or compare.
    if last is not None and last[0] is value and _is_immutable(value):
        return
    data = uniform_bytes(member, value)
    if last is None or last[1] != data:
        member.write(data)
    cache[name] = (value, data)


def _cache(program: moderngl.Program) -> dict[str, tuple[Any, bytes]]:
    """What each of the program's uniforms was last written with: (value, bytes)."""
    cache = program.extra
    if cache is None:
        cache = program.extra = {}
    return cache


def _uniform(program: moderngl.Program, name: str) -> moderngl.Uniform | None:
    """The program's uniform ``name``; None when the program has none of that name."""
    member = program.get(name, None)
    if member is None or isinstance(member, moderngl.Uniform):
        return member
    raise TarnError(f"{name!r} is a {type(member).__name__} in this program, not a uniform")


def _is_immutable(value: Any) -> bool:
    if isinstance(value, np.ndarray):
        return not value.flags.writeable
    return isinstance(value, _IMMUTABLE)


def uniform_bytes(member: moderngl.Uniform, value: Any) -> bytes:
    """Pack ``value`` as the uniform's GL type; matrices column-major; arrays trimmed."""
    array = np.asarray(value)
    if array.shape in ((4, 4), (3, 3)):
        array = array.T  # column vectors in Python, column-major in GLSL
    fmt: str = member.fmt  # type: ignore[attr-defined]  # moderngl's stubs omit Uniform.fmt
    flat = np.ascontiguousarray(array, dtype=_DTYPES.get(fmt[-1], np.float32)).reshape(-1)
    count = member.dimension * member.array_length
    if flat.size < count:
        raise TarnError(
            f"uniform {member.name!r} needs {count} values ({fmt} x "
            f"{member.array_length}), got {flat.size}"
        )
    return flat[:count].tobytes()


def apply_frame(program: moderngl.Program, frame: Frame, into: DrawCall | None = None) -> None:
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
        write_packed(program, name, data, into)
    set_uniform(program, "u_viewport", frame.viewport, into)


def write_packed(
    program: moderngl.Program, name: str, data: bytes, into: DrawCall | None = None
) -> None:
    """Write already packed float bytes to a float uniform, skipping unchanged values."""
    member = _uniform(program, name)
    if member is None:
        return
    fmt: str = member.fmt  # type: ignore[attr-defined]  # moderngl's stubs omit Uniform.fmt
    if fmt[-1] != "f" or len(data) != 4 * member.dimension * member.array_length:
        raise TarnError(f"uniform {name!r} is declared {fmt}, not the engine's type")
    if into is not None:
        into.writes.append((name, member, data))
        return
    cache = _cache(program)
    last = cache.get(name)
    if last is None or last[1] != data:
        member.write(data)
    cache[name] = (None, data)


def apply_frame_lights(
    program: moderngl.Program, frame: Frame, into: DrawCall | None = None
) -> None:
    """Point the program's ``Lights`` block at the frame's light buffer.

    The lights are packed once per frame (std140, :func:`light_block`) into one uniform
    buffer the resource manager owns, rewritten only when a light changed; every program
    that includes ``include/lights.glsl`` reads that buffer. ``into`` is accepted for the
    callers' symmetry: nothing is left to write at draw time.
    """
    block = program.get(LIGHTS_BLOCK, None)
    if block is None:
        return
    if not isinstance(block, moderngl.UniformBlock):
        raise TarnError(
            f"{LIGHTS_BLOCK!r} is a {type(block).__name__} in this program, not a block"
        )
    if frame.__dict__.get("_lights_bound") is not frame.resources:
        data = light_block(frame.lights, frame.camera_position, frame.world)
        buffer = frame.resources.uniform_buffer(LIGHTS_BLOCK, data)
        buffer.bind_to_uniform_block(LIGHTS_BINDING)
        frame.__dict__["_lights_bound"] = frame.resources
    if block.binding != LIGHTS_BINDING:
        block.binding = LIGHTS_BINDING


def light_block(lights: list[Light], eye: Any = None, world: Any = None) -> bytes:
    """The ``Lights`` uniform block's bytes (std140: arrays of 16-byte elements).

    Past MAX_LIGHTS, the lights nearest to reaching ``eye`` (distance minus radius) are
    kept and the rest dropped, with one warning per world saying how many.
    """
    if len(lights) > MAX_LIGHTS:
        lights = _nearest(lights, eye, world)
    count = len(lights)
    block = np.zeros(LIGHT_BLOCK_BYTES // 4, dtype=np.float32)
    if count:
        stride = MAX_LIGHTS * 4
        positions = np.array([light.position for light in lights], dtype=np.float32)
        colours = np.array([light.colour for light in lights], dtype=np.float32)
        radii = np.array([light.radius for light in lights], dtype=np.float32)
        block[:stride].reshape(MAX_LIGHTS, 4)[:count, :3] = positions
        block[stride : 2 * stride].reshape(MAX_LIGHTS, 4)[:count] = colours
        block[2 * stride : 3 * stride].reshape(MAX_LIGHTS, 4)[:count, 0] = radii
    block[3 * MAX_LIGHTS * 4 :].view(np.int32)[0] = count
    return block.tobytes()


def _nearest(lights: list[Light], eye: Any, world: Any) -> list[Light]:
    positions = np.array([light.position for light in lights], dtype=np.float64)
    radii = np.array([light.radius for light in lights], dtype=np.float64)
    where = np.zeros(3) if eye is None else np.asarray(eye, dtype=np.float64)
    reach = np.linalg.norm(positions - where, axis=1) - radii
    keep = np.sort(np.argsort(reach, kind="stable")[:MAX_LIGHTS])
    message = (
        f"the scene has {len(lights)} lights; the shaders take {MAX_LIGHTS}, so the "
        f"{len(lights) - MAX_LIGHTS} farthest from the camera light nothing"
    )
    said = getattr(world, "said", None)
    if said is None or "too many lights" not in said:
        log.warning("%s", message)
        if said is not None:
            said.add("too many lights")
    return [lights[i] for i in keep]


def apply_material(
    program: moderngl.Program,
    material: Material,
    frame: Frame,
    first_unit: int = 0,
    into: DrawCall | None = None,
) -> int:
    """Bind the material's textures and set its uniforms; return the next free unit.

    A material's ``samplers`` are bound only into a prepared draw, which clears them
    after it: bound now, they would stay on their units for whatever draws next.
    """
    unit = first_unit
    bound = [
        (sampler, frame.resources.texture(name)) for sampler, name in material.textures.items()
    ] + [(sampler, frame.resources.cubemap(name)) for sampler, name in material.cubemaps.items()]
    for sampler, texture in bound:
        if sampler in program:
            if into is None:
                texture.use(unit)
            else:
                into.textures.append((texture, unit))
                spec = material.samplers.get(sampler)
                if spec:
                    into.samplers.append((frame.resources.texture_sampler(spec), unit))
            set_uniform(program, sampler, unit, into)
            unit += 1
    for name, value in material.uniforms.items():
        set_uniform(program, name, value, into)
    set_uniform(program, "u_texture_matrix", material.texture_matrix, into)
    if frame.debug_view != "lit":  # what the debug fragment stages need to know
        set_uniform(program, "u_bump_bound", int("u_bump" in material.textures), into)
        set_uniform(program, "u_debug_far", float(_far_plane(frame.projection)), into)
    return unit


def _far_plane(projection: np.ndarray) -> float:
    """The far clip distance of an OpenGL perspective matrix."""
    c, d = float(projection[2, 2]), float(projection[2, 3])
    return d / (c + 1.0) if c != -1.0 else 1e6


def prepare_draw(
    frame: Frame,
    transform: Transform,
    mesh: Mesh,
    material: Material,
    lights: list[Light],
    uniforms: dict[str, Any] | None = None,
    program_name: str | None = None,
) -> DrawCall:
    """Work out one mesh entity's draw (the common body of the lit passes), GL calls aside.

    ``program_name`` draws with another program than the material's (a variant of it).
    """
    resources = frame.resources
    program_name = frame.shading_program(material.program, program_name)
    program = resources.program(program_name)
    call = DrawCall(program=program, state=material_state(material))
    apply_frame(program, frame, call)
    if lights is not frame.lights:
        raise TarnError("a draw is lit by its frame's lights (frame.lights), not another list")
    apply_frame_lights(program, frame, call)
    set_uniform(program, "u_model", transform.matrix(), call)
    set_uniform(program, "u_normal_matrix", transform.normal_matrix(), call)
    for name, value in (uniforms or {}).items():
        set_uniform(program, name, value, call)
    apply_material(program, material, frame, into=call)
    call.vao = resources.vertex_array(mesh, program_name)
    return call


def draw_mesh(
    frame: Frame,
    transform: Transform,
    mesh: Mesh,
    material: Material,
    lights: list[Light],
) -> None:
    """Draw one mesh entity with its material now."""
    prepare_draw(frame, transform, mesh, material, lights).submit(frame)
