"""A clip sampled for many characters at once: every channel, every time, in numpy.

Channels that share their key times, property and interpolation (most clips: one time
track for all of a skeleton's rotations) are stacked, so sampling a clip for C entities
at C clip times is a handful of array operations whatever the number of channels. It
computes exactly what :func:`engine.animation.sample` does one channel at a time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from engine.resources.models.data import ModelAnimation


@dataclass
class ChannelGroup:
    path: str  # translation, rotation, scale or weights
    interpolation: str
    nodes: np.ndarray  # (g,) the node each stacked channel animates
    times: np.ndarray  # (keys,)
    values: np.ndarray  # (g, keys, width), or (g, keys, 3, width) for CUBICSPLINE


class ClipSampler:
    """The clip's channels grouped for bulk sampling (built once a clip)."""

    def __init__(self, clip: ModelAnimation) -> None:
        grouped: dict[tuple[str, str, bytes, int], list[int]] = {}
        for index, channel in enumerate(clip.channels):
            width = channel.values.shape[-1]  # morph weights: as many as the mesh's targets
            key = (channel.path, channel.interpolation, channel.times.tobytes(), width)
            grouped.setdefault(key, []).append(index)
        self.groups = []
        for (path, interpolation, _, _), members in grouped.items():
            channels = [clip.channels[i] for i in members]
            self.groups.append(
                ChannelGroup(
                    path,
                    interpolation,
                    np.array([c.node for c in channels]),
                    channels[0].times,
                    np.stack([c.values for c in channels]),
                )
            )

    def sample(self, times: np.ndarray) -> list[tuple[ChannelGroup, np.ndarray]]:
        """Each group with its values at each clip time: (C, g, width)."""
        t = np.asarray(times, dtype=np.float64).reshape(-1)
        return [(group, _sample_group(group, t)) for group in self.groups]


def _sample_group(group: ChannelGroup, t: np.ndarray) -> np.ndarray:
    out = _values(group, t)
    if group.path == "rotation":  # unit quaternions, whatever the keys held
        out = out / np.maximum(np.linalg.norm(out, axis=-1, keepdims=True), 1e-12)
    return out


def _values(group: ChannelGroup, t: np.ndarray) -> np.ndarray:
    keys = group.times
    cubic = group.interpolation == "CUBICSPLINE"
    points = group.values[:, :, 1] if cubic else group.values  # (g, keys, width)
    if keys.size == 1:
        return np.broadcast_to(points[:, 0], (t.size, *points[:, 0].shape)).copy()
    k = np.clip(np.searchsorted(keys, t, side="right") - 1, 0, keys.size - 2)
    span = keys[k + 1] - keys[k]
    s = np.clip((t - keys[k]) / np.where(span > 0, span, 1.0), 0.0, 1.0)
    s = np.where(span > 0, s, 0.0)
    if group.interpolation == "STEP":
        index = np.where(t >= keys[-1], keys.size - 1, k)
        return points[:, index].transpose(1, 0, 2)
    a = points[:, k].transpose(1, 0, 2)  # (C, g, width)
    b = points[:, k + 1].transpose(1, 0, 2)
    w = s[:, None, None]
    if cubic:
        s2, s3 = w * w, w * w * w
        d = span[:, None, None]
        out_tangent = group.values[:, k, 2].transpose(1, 0, 2)
        in_tangent = group.values[:, k + 1, 0].transpose(1, 0, 2)
        out = (
            (2 * s3 - 3 * s2 + 1) * a
            + d * (s3 - 2 * s2 + w) * out_tangent
            + (-2 * s3 + 3 * s2) * b
            + d * (s3 - s2) * in_tangent
        )
    elif group.path == "rotation":
        return _slerp(a, b, w)
    else:
        out = a + w * (b - a)
    return out


def _slerp(a: np.ndarray, b: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Spherical linear interpolation of stacks of unit quaternions, the short way."""
    a = a / np.maximum(np.linalg.norm(a, axis=-1, keepdims=True), 1e-12)
    b = b / np.maximum(np.linalg.norm(b, axis=-1, keepdims=True), 1e-12)
    dot = np.sum(a * b, axis=-1, keepdims=True)
    b = np.where(dot < 0.0, -b, b)
    dot = np.abs(dot)
    near = dot > 0.9995  # nearly the same: linear is exact enough and stays stable
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin = np.where(near, 1.0, np.sin(theta))
    wa = np.where(near, 1.0 - s, np.sin((1.0 - s) * theta) / sin)
    wb = np.where(near, s, np.sin(s * theta) / sin)
    out = wa * a + wb * b
    return out / np.maximum(np.linalg.norm(out, axis=-1, keepdims=True), 1e-12)
