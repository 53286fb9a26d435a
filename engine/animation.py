"""Play a model file's animation clips: sample them at a time and pose the node entities.

Sampling follows the glTF specification: ``STEP`` holds each key's value, ``LINEAR``
interpolates (rotations by spherical linear interpolation, the shorter way round),
``CUBICSPLINE`` is the Hermite spline through the keys with the file's tangents scaled
by the key interval (rotations normalised after). Before the first key a channel holds
its first value, after the last its last.

:class:`AnimationSystem` poses the parts :class:`~engine.model_system.ModelSystem` made
for every entity with an :class:`~engine.components.Animation`, as a pure function of
the scene time (``clip time = time + speed * scene time``, wrapped or held at the end),
so a still rendered with ``--time T`` shows what play shows at T.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import esper
import numpy as np

from engine.components import Animation, Model, Transform
from engine.errors import TarnError
from engine.resources.models.data import AnimationChannel, ModelAnimation
from engine.resources.models.rotations import quaternions_to_euler
from engine.world import World

if TYPE_CHECKING:
    from engine.model_system import ModelSystem
    from engine.resources.manager import ResourceManager

log = logging.getLogger(__name__)


def sample(channel: AnimationChannel, t: float) -> np.ndarray:
    """The channel's value at clip time ``t`` (rotation: a unit quaternion x, y, z, w)."""
    times = channel.times
    cubic = channel.interpolation == "CUBICSPLINE"
    values = channel.values[:, 1] if cubic else channel.values
    if t <= times[0] or times.size == 1:
        return np.array(values[0])
    if t >= times[-1]:
        return np.array(values[-1])
    k = int(np.searchsorted(times, t, side="right")) - 1
    span = float(times[k + 1] - times[k])
    s = (t - float(times[k])) / span if span > 0 else 0.0
    if channel.interpolation == "STEP":
        return np.array(values[k])
    if cubic:
        out = hermite(channel.values[k], channel.values[k + 1], span, s)
    elif channel.path == "rotation":
        return slerp(values[k], values[k + 1], s)
    else:
        out = (1.0 - s) * values[k] + s * values[k + 1]
    if channel.path == "rotation":
        out = out / max(float(np.linalg.norm(out)), 1e-12)
    return out


def hermite(first: np.ndarray, second: np.ndarray, span: float, s: float) -> np.ndarray:
    """glTF's cubic spline between two keys of (in-tangent, value, out-tangent)."""
    s2, s3 = s * s, s * s * s
    return (
        (2 * s3 - 3 * s2 + 1) * first[1]
        + span * (s3 - 2 * s2 + s) * first[2]
        + (-2 * s3 + 3 * s2) * second[1]
        + span * (s3 - s2) * second[0]
    )


def slerp(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
    """Spherical linear interpolation of unit quaternions, the shorter way round."""
    a = a / max(float(np.linalg.norm(a)), 1e-12)
    b = b / max(float(np.linalg.norm(b)), 1e-12)
    dot = float(np.dot(a, b))
    if dot < 0.0:
        b, dot = -b, -dot
    if dot > 0.9995:  # nearly the same: linear is exact enough and stays stable
        out = a + s * (b - a)
        return out / np.linalg.norm(out)
    theta = np.arccos(dot)
    return (np.sin((1.0 - s) * theta) * a + np.sin(s * theta) * b) / np.sin(theta)


def clip_time(animation: Animation, duration: float, scene_time: float) -> float:
    """Where in the clip the scene time falls: looped, or held at either end."""
    t = float(animation.time) + float(animation.speed) * scene_time
    if duration <= 0.0:
        return 0.0
    if animation.loop:
        return t % duration
    return min(max(t, 0.0), duration)


def pose(clip: ModelAnimation, t: float) -> dict[int, dict[str, np.ndarray]]:
    """Node index -> {path: value} for every channel of ``clip`` at clip time ``t``."""
    out: dict[int, dict[str, np.ndarray]] = {}
    for channel in clip.channels:
        out.setdefault(channel.node, {})[channel.path] = sample(channel, t)
    return out


class AnimationSystem(esper.Processor):
    """Pose the node entities of every animated model from the scene clock."""

    def __init__(
        self,
        world: World,
        resources: Callable[[], ResourceManager],
        models: ModelSystem,
    ) -> None:
        self.world = world
        self._resources = resources
        self._models = models
        self._warned: set[tuple[int, str]] = set()

    def process(self, clock: Any) -> None:
        scene_time = float(getattr(clock, "time", 0.0))
        resources = self._resources()
        for owner, (animation, model) in self.world.query(Animation, Model):
            nodes = self._models.node_entities(owner)
            if not nodes:
                continue  # not spawned yet (or its file failed: the model system says so)
            try:
                data = resources.model(model.source)
            except TarnError:
                continue
            clip = data.animation(animation.clip)
            if clip is None:
                self._warn(owner, model.source, animation.clip, [a.name for a in data.animations])
                continue
            t = clip_time(animation, clip.duration, scene_time)
            self._apply(pose(clip, t), nodes)

    def _apply(self, posed: dict[int, dict[str, np.ndarray]], nodes: dict[int, int]) -> None:
        # Every rotation of the pose converted to Euler degrees in one numpy call.
        rotated = [node for node, values in posed.items() if "rotation" in values]
        angles: dict[int, np.ndarray] = {}
        if rotated:
            quaternions = np.array([posed[node]["rotation"] for node in rotated])
            angles = dict(zip(rotated, quaternions_to_euler(quaternions), strict=True))
        for node, values in posed.items():
            entity = nodes.get(node)
            if entity is None or not esper.entity_exists(entity):
                continue
            transform = self.world.component(entity, Transform)
            if "translation" in values:
                transform.position = values["translation"]
            if node in angles:
                transform.rotation = angles[node]
            if "scale" in values:
                transform.scale = values["scale"]

    def _warn(self, owner: int, source: str, clip: str, names: list[str]) -> None:
        if (owner, clip) in self._warned:
            return
        self._warned.add((owner, clip))
        if names:
            log.warning("%s has no animation %r; it has %s", source, clip, ", ".join(names))
        else:
            log.warning("%s has no animations to play", source)
