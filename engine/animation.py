"""Play a model file's animation clips: sample them at a time and pose the node entities.

Sampling follows the glTF specification (:func:`sample`, one channel; the system samples
in bulk with :class:`~engine.clip_sampler.ClipSampler`, which computes the same):
``STEP`` holds each key's value, ``LINEAR`` interpolates (rotations by spherical linear
interpolation, the shorter way round), ``CUBICSPLINE`` is the Hermite spline through the
keys with the file's tangents scaled by the key interval (rotations normalised after).
Before the first key a channel holds its first value, after the last its last.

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

from engine.clip_sampler import ChannelGroup, ClipSampler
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
    value = _sample(channel, t)
    if channel.path == "rotation":
        value = value / max(float(np.linalg.norm(value)), 1e-12)
    return value


def _sample(channel: AnimationChannel, t: float) -> np.ndarray:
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


ATTRIBUTES = {"translation": "position", "rotation": "rotation", "scale": "scale"}


class AnimationSystem(esper.Processor):
    """Pose the node entities of every animated model from the scene clock.

    Entities playing the same clip are sampled together (:class:`ClipSampler`: every
    channel at every entity's clip time in a few numpy calls); the values are written
    into the node transforms in place.
    """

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
        self._samplers: dict[int, tuple[ModelAnimation, ClipSampler]] = {}
        self._transforms: dict[int, tuple[dict[int, int], dict[int, Transform]]] = {}

    def process(self, clock: Any) -> None:
        scene_time = float(getattr(clock, "time", 0.0))
        resources = self._resources()
        playing: dict[int, tuple[ModelAnimation, list[int], list[Animation]]] = {}
        for owner, (animation, model) in self.world.query(Animation, Model):
            if not self._models.node_entities(owner):
                continue  # not spawned yet (or its file failed: the model system says so)
            try:
                data = resources.model(model.source)
            except TarnError:
                continue
            clip = data.animation(animation.clip)
            if clip is None:
                self._warn(owner, model.source, animation.clip, [a.name for a in data.animations])
                continue
            entry = playing.setdefault(id(clip), (clip, [], []))
            entry[1].append(owner)
            entry[2].append(animation)
        samplers = {}
        for key, (clip, owners, animations) in playing.items():
            cached = self._samplers.get(key)
            sampler = cached[1] if cached is not None and cached[0] is clip else ClipSampler(clip)
            samplers[key] = (clip, sampler)
            duration = clip.duration  # once a clip: it walks every channel
            times = np.array([clip_time(a, duration, scene_time) for a in animations])
            self._pose(owners, sampler.sample(times))
        self._samplers = samplers  # only clips still playing stay cached
        for owner in [o for o in self._transforms if not self._models.node_entities(o)]:
            del self._transforms[owner]

    def _pose(self, owners: list[int], sampled: list[tuple[ChannelGroup, np.ndarray]]) -> None:
        """Write each group's values (C, g, width) into the owners' node transforms."""
        node_transforms = [self._node_transforms(owner) for owner in owners]
        for group, values in sampled:
            if group.path == "weights":
                self._weigh(owners, group.nodes.tolist(), values)
                continue
            if group.path == "rotation":  # all of them to Euler degrees in one call
                values = quaternions_to_euler(values.reshape(-1, 4)).reshape(len(owners), -1, 3)
            attribute = ATTRIBUTES[group.path]
            nodes = group.nodes.tolist()
            for transforms, row in zip(node_transforms, values, strict=True):
                for node, value in zip(nodes, row, strict=True):
                    transform = transforms.get(node)
                    if transform is not None:
                        getattr(transform, attribute)[...] = value  # in place: the store sees it

    def _weigh(self, owners: list[int], nodes: list[int], values: np.ndarray) -> None:
        """Morph weights into the parts' MorphWeights (the morph system reshapes them)."""
        for owner, row in zip(owners, values, strict=True):
            morphs = self._models.morph_weights(owner)
            for node, weights in zip(nodes, row, strict=True):
                target = morphs.get(node)
                if target is None:
                    continue
                if target.weights.shape == weights.shape:
                    target.weights[...] = weights
                else:
                    target.weights = np.array(weights, dtype=np.float32)

    def _node_transforms(self, owner: int) -> dict[int, Transform]:
        """Node index -> transform of ``owner``'s parts, cached until they are respawned."""
        nodes = self._models.node_entities(owner)
        cached = self._transforms.get(owner)
        if cached is not None and cached[0] is nodes:
            return cached[1]
        transforms = {
            node: self.world.component(entity, Transform)
            for node, entity in nodes.items()
            if esper.entity_exists(entity)
        }
        self._transforms[owner] = (nodes, transforms)
        return transforms

    def _warn(self, owner: int, source: str, clip: str, names: list[str]) -> None:
        if (owner, clip) in self._warned:
            return
        self._warned.add((owner, clip))
        if names:
            log.warning("%s has no animation %r; it has %s", source, clip, ", ".join(names))
        else:
            log.warning("%s has no animations to play", source)
