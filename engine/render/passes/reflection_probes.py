"""ReflectionProbePass: dynamic cube maps of the scene around ReflectionProbe entities."""

from __future__ import annotations

import logging
from dataclasses import dataclass

import moderngl

from engine.components import ReflectionProbe, Transform
from engine.render.frame import Frame
from engine.render.gl_calls import RawGL, load_raw_gl
from engine.render.pass_base import Phase, RenderPass
from engine.render.reflections import cube_face_view, cube_projection, entity_label, probe_key
from engine.resources.manager import ResourceManager

log = logging.getLogger(__name__)

# A probe face shows what the player would see there: opaque work, the sky, and the
# translucent surfaces (the water, with its cube map: a planar reflection belongs to the
# player's view).
SCENE_PHASES = (Phase.OPAQUE, Phase.BACKGROUND, Phase.TRANSPARENT)
FACES = 6
FACE_SUFFIX = ":face"  # the square target each face is drawn into before the copy
COPY_UNIT = 0  # the texture unit the cube is bound to while a face is copied in


@dataclass
class _ProbeState:
    """What the pass remembers of one probe between frames."""

    key: tuple[object, ...] | None = None  # position and settings of the last full draw
    frames: int = 0  # frames since the last update ("every")
    next_face: int = 0  # the face the "face" policy draws next


class ReflectionProbePass(RenderPass):
    """Draw each probe's six faces (or those due) into its cube map ``probe:<entity>``.

    Each face is the scene seen from the probe's position by a 90-degree camera turned as
    the specification's cube-map table says (:func:`engine.render.reflections.cube_face_view`),
    drawn into a square target and copied into the cube's face on the GPU
    (``glCopyTexSubImage2D``; moderngl cannot attach a cube face to a framebuffer); where
    the GL library cannot be loaded, through a pixel buffer instead, still on the GPU.
    The probe's own entity is left out of its faces. A probe is drawn whole on its first
    frame and whenever it moves or its settings change; then as its ``update`` says. A
    probe that sees another probe's surface shows that probe's cube map as it was then
    (black on the very first frame, for the probes drawn after it).
    """

    name = "reflection_probes"
    phase = Phase.OFFSCREEN
    before = ("planar_reflection",)  # a mirrored view shows the probes' surfaces updated
    query = (Transform, ReflectionProbe)

    def __init__(self) -> None:
        super().__init__()
        self.raw_gl: RawGL | None = None
        self.use_raw_gl = True  # False copies through a pixel buffer (tests compare both)
        self.faces_drawn = 0  # faces drawn in the last frame, over every probe
        self._states: dict[str, _ProbeState] = {}
        self._pixels: moderngl.Buffer | None = None

    def setup(self, ctx: moderngl.Context, resources: ResourceManager) -> None:
        super().setup(ctx, resources)
        self.raw_gl = load_raw_gl(ctx)

    def render(self, frame: Frame) -> None:
        self.faces_drawn = 0
        seen: set[str] = set()
        probes = [
            (entity, probe_key(entity_label(frame.world, entity)), transform, probe)
            for entity, (transform, probe) in frame.world.query(Transform, ReflectionProbe)
        ]
        for _, key, _, probe in probes:  # every cube first: probes see each other's surfaces
            frame.resources.dynamic_cubemap(key, int(probe.resolution))
        for entity, key, transform, probe in probes:
            seen.add(key)
            state = self._states.setdefault(key, _ProbeState())
            faces = self._faces_due(state, transform, probe)
            if faces:
                self._draw_faces(frame, entity, key, transform, probe, faces)
        for gone in set(self._states) - seen:
            del self._states[gone]
            frame.resources.release_dynamic(gone)
            frame.resources.release_dynamic(gone + FACE_SUFFIX)

    def _faces_due(
        self, state: _ProbeState, transform: Transform, probe: ReflectionProbe
    ) -> list[int]:
        """The faces to draw this frame, by the probe's update policy."""
        key = (
            transform.position.tobytes(),
            probe.resolution,
            probe.near,
            probe.far,
            probe.update,
        )
        if key != state.key:  # new, moved or changed: all of it now
            state.key = key
            state.frames = 0
            state.next_face = 0
            return list(range(FACES))
        state.frames += 1
        if probe.update == "every" and state.frames >= max(1, int(probe.interval)):
            state.frames = 0
            return list(range(FACES))
        if probe.update == "face":
            face = state.next_face
            state.next_face = (face + 1) % FACES
            return [face]
        return []

    def _draw_faces(
        self,
        frame: Frame,
        entity: int,
        key: str,
        transform: Transform,
        probe: ReflectionProbe,
        faces: list[int],
    ) -> None:
        resources = frame.resources
        size = int(probe.resolution)
        cube = resources.dynamic_cubemap(key, size)
        target = resources.render_target(key + FACE_SUFFIX, (size, size))
        projection = cube_projection(float(probe.near), float(probe.far))
        position = transform.position.astype("f4")
        framebuffer = target.framebuffer
        for face in faces:
            view, mirrored = cube_face_view(face, position)
            framebuffer.use()
            framebuffer.viewport = (0, 0, size, size)
            framebuffer.depth_mask = True
            framebuffer.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
            child = frame.child(
                f"{key}:{face}", framebuffer, (size, size), view, projection, position,
                mirrored=mirrored, exclude=(entity,),
            )  # fmt: skip
            frame.render_view(child, SCENE_PHASES)
            frame.counters.draw_calls += child.counters.draw_calls
            self._copy_face(framebuffer, cube, face, size)
            self.faces_drawn += 1
        cube.build_mipmaps()  # the reflective surfaces minify it: trilinear, as loaded maps
        resources.environment_changed(key)  # physically based surfaces bake its light again

    def _copy_face(
        self, source: moderngl.Framebuffer, cube: moderngl.TextureCube, face: int, size: int
    ) -> None:
        if self.raw_gl is not None and self.use_raw_gl:
            self.raw_gl.copy_to_cube_face(source, cube, face, size, COPY_UNIT)
            return
        assert self.ctx is not None
        nbytes = size * size * 4
        if self._pixels is None or self._pixels.size < nbytes:
            if self._pixels is not None:
                self._pixels.release()
            self._pixels = self.ctx.buffer(reserve=nbytes, dynamic=True)
        source.read_into(self._pixels, components=4)  # into a GPU buffer: no read-back
        cube.write(face, self._pixels)

    def release(self) -> None:
        if self._pixels is not None:
            self._pixels.release()
            self._pixels = None
        self._states.clear()
        super().release()
