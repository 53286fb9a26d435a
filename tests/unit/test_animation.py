"""Animation clips sampled as the glTF specification interpolates them, and played by the
animation system as a pure function of scene time (no GL)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from engine.animation import AnimationSystem, clip_time, pose, sample, slerp
from engine.clock import SceneClock
from engine.components import Animation, Model, Transform
from engine.model_system import ModelSystem
from engine.resources.finder import AssetFinder
from engine.resources.models import load_model
from engine.resources.models.data import AnimationChannel
from engine.world import World
from tests.gl.corpus import CORPUS
from tests.unit.test_hierarchy import CpuModels
from tools.model_files import GltfBuilder, box


def channel(path: str, times, values, interpolation: str = "LINEAR") -> AnimationChannel:
    return AnimationChannel(
        0, path, np.asarray(times, float), np.asarray(values, float), interpolation
    )


def unit(q) -> np.ndarray:
    q = np.asarray(q, float)
    return q / np.linalg.norm(q)


@pytest.mark.parametrize("seed", range(4))
def test_linear_sampling_hits_every_key_and_lerps_between(seed: int):
    rng = np.random.default_rng(seed)
    times = np.cumsum(rng.uniform(0.1, 1.0, 6))
    values = rng.uniform(-5, 5, (6, 3))
    c = channel("translation", times, values)
    for k in range(6):
        assert np.allclose(sample(c, times[k]), values[k])
    k, s = 2, float(rng.uniform())
    t = times[k] + s * (times[k + 1] - times[k])
    assert np.allclose(sample(c, t), values[k] + s * (values[k + 1] - values[k]))
    assert np.allclose(sample(c, times[0] - 1.0), values[0])  # before: the first value
    assert np.allclose(sample(c, times[-1] + 1.0), values[-1])  # after: the last


def test_step_holds_each_value_until_the_next_key():
    c = channel("scale", [0.0, 1.0, 2.0], [[1, 1, 1], [2, 2, 2], [3, 3, 3]], "STEP")
    assert np.allclose(sample(c, 0.99), [1, 1, 1])
    assert np.allclose(sample(c, 1.0), [2, 2, 2])
    assert np.allclose(sample(c, 1.5), [2, 2, 2])


@pytest.mark.parametrize("seed", range(4))
def test_cubic_spline_is_the_specs_hermite_with_tangents_times_the_interval(seed: int):
    rng = np.random.default_rng(seed)
    times = np.array([0.0, 0.7, 2.0])
    keys = rng.uniform(-2, 2, (3, 3, 3))  # (in-tangent, value, out-tangent) per key
    c = channel("translation", times, keys, "CUBICSPLINE")
    assert np.allclose(sample(c, 0.7), keys[1, 1])
    s = float(rng.uniform())
    t = 0.7 + s * 1.3
    # The spec's basis, written as a matrix product: [s^3 s^2 s 1] M [p0 m0 p1 m1].
    basis = np.array([[2, 1, -2, 1], [-3, -2, 3, -1], [0, 1, 0, 0], [1, 0, 0, 0]])
    powers = np.array([s**3, s**2, s, 1.0])
    points = np.stack([keys[1, 1], 1.3 * keys[1, 2], keys[2, 1], 1.3 * keys[2, 0]])
    assert np.allclose(sample(c, t), powers @ basis @ points)


def test_rotations_slerp_the_short_way_at_constant_speed():
    a = unit([0, 0, 0, 1])
    b = unit([0, np.sin(np.radians(45)), 0, np.cos(np.radians(45))])  # 90 degrees about Y
    c = channel("rotation", [0.0, 1.0], [a, -b])  # -b: the same rotation, the long way
    for s in (0.25, 0.5, 0.75):
        q = sample(c, s)
        assert np.isclose(np.linalg.norm(q), 1.0)
        angle = 2 * np.degrees(np.arccos(min(1.0, abs(q[3]))))
        assert angle == pytest.approx(90 * s, abs=1e-6)
    assert np.allclose(slerp(a, a, 0.3), a)


def test_cubic_rotations_come_out_unit_length():
    keys = np.array([[[0, 0, 0, 0], unit([0, 0, 0, 1]), [0, 1, 0, 0]]] * 2, float)
    keys[1, 1] = unit([0, 1, 0, 1])
    c = channel("rotation", [0.0, 1.0], keys, "CUBICSPLINE")
    assert np.isclose(np.linalg.norm(sample(c, 0.4)), 1.0)


def test_clip_time_loops_or_holds_and_follows_speed_and_offset():
    assert clip_time(Animation(), 2.0, 5.5) == pytest.approx(1.5)
    assert clip_time(Animation(loop=False), 2.0, 5.5) == 2.0
    assert clip_time(Animation(speed=-1.0, loop=False), 2.0, 1.0) == 0.0
    assert clip_time(Animation(speed=0.5, time=0.25), 2.0, 1.0) == pytest.approx(0.75)


def test_cesium_mans_walk_is_read_and_posed_at_any_time():
    model = load_model(AssetFinder([CORPUS]), "khronos/CesiumMan/glTF-Binary/CesiumMan.glb")
    (walk,) = model.animations
    assert walk.duration == pytest.approx(2.0, abs=0.1) and len(walk.channels) > 20
    early, late = pose(walk, 0.1), pose(walk, 0.9)
    assert any(not np.allclose(early[n]["rotation"], late[n]["rotation"]) for n in early)


def bouncing_box(root: Path) -> str:
    g = GltfBuilder()
    g.scene([g.node("box", g.mesh([box()]))])
    times = g.accessor(np.array([0.0, 1.0, 2.0]))
    heights = g.accessor(np.array([[0, 0, 0], [0, 4, 0], [0, 0, 0]], float))
    doc = g.embedded()
    doc["animations"] = [
        {
            "name": "bounce",
            "samplers": [{"input": times, "output": heights, "interpolation": "LINEAR"}],
            "channels": [{"sampler": 0, "target": {"node": 0, "path": "translation"}}],
        }
    ]
    (root / "models").mkdir(exist_ok=True)
    (root / "models" / "bounce.gltf").write_text(json.dumps(doc))
    return "models/bounce.gltf"


@pytest.mark.parametrize(("scene_time", "height"), [(0.0, 0.0), (0.5, 2.0), (1.0, 4.0), (2.5, 2.0)])
def test_the_system_poses_nodes_from_the_scene_time_alone(
    world: World, tmp_path: Path, scene_time: float, height: float
):
    models = CpuModels(tmp_path)
    source = bouncing_box(tmp_path)
    spawner = ModelSystem(world, lambda: models)
    player = AnimationSystem(world, lambda: models, spawner)  # type: ignore[arg-type]
    owner = world.create_entity(Transform(), Model(source), Animation(clip="bounce"))
    spawner.process()
    for t in (3.7, scene_time):  # an earlier frame leaves nothing behind
        player.process(SceneClock(time=t))
    node = spawner.node_entities(owner)[0]
    assert world.component(node, Transform).position[1] == pytest.approx(height)


@pytest.mark.parametrize("interpolation", ["STEP", "LINEAR", "CUBICSPLINE"])
@pytest.mark.parametrize("path", ["translation", "rotation"])
def test_bulk_sampling_equals_one_channel_at_a_time(interpolation: str, path: str):
    from engine.clip_sampler import ClipSampler
    from engine.resources.models.data import ModelAnimation

    rng = np.random.default_rng(len(interpolation) + len(path))
    width = 4 if path == "rotation" else 3
    times = np.cumsum(rng.uniform(0.1, 0.5, 5))
    shape = (5, 3, width) if interpolation == "CUBICSPLINE" else (5, width)
    channels = []
    for node in range(3):
        values = rng.uniform(-1, 1, shape)
        if path == "rotation" and interpolation != "CUBICSPLINE":
            values /= np.linalg.norm(values, axis=-1, keepdims=True)
        channels.append(AnimationChannel(node, path, times, values, interpolation))
    sampler = ClipSampler(ModelAnimation("clip", channels))
    moments = np.concatenate([[times[0] - 1, times[-1] + 1], times, rng.uniform(0, 3, 20)])
    ((group, values),) = sampler.sample(moments)
    for c, t in enumerate(moments):
        for g, node in enumerate(group.nodes):
            assert np.allclose(values[c, g], sample(channels[node], float(t)), atol=1e-9)


class MorphModels(CpuModels):
    """A CPU resource manager that keeps the vertices the morph system writes."""

    def __init__(self, root: Path) -> None:
        super().__init__(root)
        self.written: dict[str, np.ndarray] = {}

    def rewrite_vertices(self, mesh, data) -> None:
        self.written[mesh.key()] = data.positions.copy()


@pytest.mark.parametrize("t", [0.0, 0.6, 1.0, 2.5])
def test_animated_morph_weights_reshape_the_parts_own_mesh(world: World, t: float):
    from engine.components import Mesh
    from engine.morphing import MorphSystem

    source = "khronos/SimpleMorph/glTF/SimpleMorph.gltf"
    models = MorphModels(CORPUS)
    spawner = ModelSystem(world, lambda: models)
    owner = world.create_entity(Transform(), Model(source), Animation())
    spawner.process()
    AnimationSystem(world, lambda: models, spawner).process(SceneClock(time=t))  # type: ignore[arg-type]
    MorphSystem(world, lambda: models).process()  # type: ignore[arg-type]
    data = models.model(source)
    (channel,) = data.animations[0].channels
    weights = sample(channel, t)
    morph = data.primitives[0].morph
    expected = morph.rest_positions + np.tensordot(weights, morph.positions, axes=1)
    (node,) = spawner.morph_weights(owner)
    mesh = world.component(spawner.node_entities(owner)[node], Mesh)
    assert np.allclose(models.written[mesh.key()], expected, atol=1e-6)
    assert mesh.key() != f"model|{source}"  # its own copy, not the file's shared mesh
