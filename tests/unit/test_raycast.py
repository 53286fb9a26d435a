"""Raycasts against analytic answers and brute force: heightfields flat and sloped, cubes
(outside, inside, back faces, misses), model-space caching, transforms and parents,
masks, batches against one-by-one, and the pixel ray against the engine's projection."""

from __future__ import annotations

import math

import numpy as np
import pytest

from engine import math3d
from engine.components import (
    Camera,
    Material,
    Mesh,
    ModelPart,
    Name,
    Parent,
    Terrain,
    Transform,
    Water,
)
from engine.errors import TarnError
from engine.hierarchy import HierarchySystem
from engine.queries import FileGeometry, RayMask, entity_label, pixel_ray, raycast, raycast_many
from engine.queries.geometry import TriangleGeometry
from engine.queries.raycast import ray_scene
from engine.queries.triangles import ray_triangles
from engine.resources import meshes
from engine.resources.finder import AssetFinder
from engine.world import World
from tests.conftest import ASSETS, REPO


class Heights:
    """A geometry source holding heightmaps in memory (and models, for reload tests)."""

    def __init__(self, **maps: np.ndarray) -> None:
        self.maps = {f"{name}.raw": np.asarray(h, dtype=np.float32) for name, h in maps.items()}
        self.models: dict[str, object] = {}

    def heightmap(self, name: str) -> np.ndarray:
        return self.maps[name]

    def model(self, name: str) -> object:
        return self.models[name]


def add_terrain(world: World, name: str, cell: float = 2.0, scale: float = 0.5, **transform):
    mesh = Mesh("heightmap", f"{name}.raw", {"cell_size": cell, "height_scale": scale})
    return world.create_entity(
        Name(name), Transform(**transform), mesh, Material("terrain"), Terrain()
    )


def add_cube(world: World, name: str = "cube", **transform) -> int:
    return world.create_entity(Name(name), Transform(**transform), Mesh("cube"), Material("lit"))


# ---- heightfields ------------------------------------------------------------------------


def test_flat_heightfield_hit_is_where_the_line_meets_the_plane(world):
    source = Heights(flat=np.full((9, 9), 8.0))  # 8 steps * 0.5 = 4 units high
    add_terrain(world, "flat")
    origin, direction = np.array([3.0, 10.0, 5.0]), np.array([1.0, -2.0, 0.5])
    hit = raycast(world, origin, direction, geometry=source)
    assert hit is not None and hit.kind == "terrain"
    unit = direction / np.linalg.norm(direction)
    t = (10.0 - 4.0) / -unit[1]
    np.testing.assert_allclose(hit.point, origin + t * unit, atol=1e-9)
    np.testing.assert_allclose(hit.normal, [0.0, 1.0, 0.0], atol=1e-12)
    assert hit.distance == pytest.approx(t)
    assert hit.front


def test_sloped_heightfield_matches_the_plane_it_samples(world):
    rows, cols, cell, scale = 17, 13, 2.0, 0.5
    i, j = np.mgrid[0:rows, 0:cols]
    heights = 3.0 * j + 1.0 * i  # y = 0.5 * (3 x / 2 + z / 2) = 0.75 x + 0.25 z
    source = Heights(slope=heights)
    add_terrain(world, "slope", cell, scale)
    rng = np.random.default_rng(7)
    normal = np.array([-0.75, 1.0, -0.25]) / np.linalg.norm([-0.75, 1.0, -0.25])
    for _ in range(20):
        origin = np.array([rng.uniform(6, 16), 40.0, rng.uniform(8, 22)])
        direction = np.array([rng.uniform(-0.1, 0.1), -1.0, rng.uniform(-0.1, 0.1)])
        hit = raycast(world, origin, direction, geometry=source)
        assert hit is not None
        unit = direction / np.linalg.norm(direction)
        # (o + t u) . n_plane = 0 for the plane y - 0.75 x - 0.25 z = 0
        plane = np.array([-0.75, 1.0, -0.25])
        t = -(origin @ plane) / (unit @ plane)
        np.testing.assert_allclose(hit.point, origin + t * unit, atol=1e-9)
        np.testing.assert_allclose(hit.normal, normal, atol=1e-9)


def test_heightfield_equals_brute_force_over_the_drawn_triangles(world):
    rng = np.random.default_rng(3)
    heights = rng.integers(0, 256, size=(33, 29)).astype(np.float32)
    source = Heights(bumps=heights)
    add_terrain(world, "bumps", cell=16.0, scale=1.25, position=(5.0, -3.0, 7.0))
    drawn = meshes.heightmap(heights, 16.0, 1.25)
    drawn.indices = meshes.grid_indices(33, 29)
    corners = drawn.positions.astype(np.float64)[drawn.indices.reshape(-1, 3)]
    corners += np.array([5.0, -3.0, 7.0])
    n = 300
    origins = np.column_stack(
        [rng.uniform(-50, 500, n), rng.uniform(0, 400, n), rng.uniform(-50, 560, n)]
    )
    directions = rng.normal(size=(n, 3))
    directions[:, 1] = -np.abs(directions[:, 1]) - 0.05
    hits = raycast_many(world, origins, directions, geometry=source)
    expected = brute_force(origins, directions, corners)
    assert hits.hit.sum() > n // 3
    np.testing.assert_array_equal(hits.hit, np.isfinite(expected))
    np.testing.assert_allclose(hits.distance[hits.hit], expected[hits.hit], rtol=1e-9)


def brute_force(origins: np.ndarray, directions: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """The nearest t of each ray over every triangle, one ray at a time."""
    unit = directions / np.linalg.norm(directions, axis=1, keepdims=True)
    v0, e1, e2 = corners[:, 0], corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    out = np.full(len(origins), np.inf)
    for k in range(len(origins)):
        count = len(v0)
        o, d = np.tile(origins[k], (count, 1)), np.tile(unit[k], (count, 1))
        out[k] = ray_triangles(o, d, v0, e1, e2, np.full(count, np.inf)).t.min()
    return out


def test_heightfield_under_a_turned_and_scaled_transform(world):
    source = Heights(flat=np.zeros((5, 5)))
    add_terrain(world, "flat", position=(0.0, 2.0, 0.0), rotation=(0.0, 90.0, 0.0))
    # Turned 90 degrees about +Y the grid's +x runs along world -z: it covers x 0..8, z -8..0.
    assert raycast(world, (4.0, 5.0, -4.0), (0, -1, 0), geometry=source) is not None
    assert raycast(world, (4.0, 5.0, 4.0), (0, -1, 0), geometry=source) is None


def test_the_demo_terrain_agrees_with_the_ground_sampler_at_grid_points(world):
    source = FileGeometry(AssetFinder([ASSETS]))
    heights = source.heightmap("heightmaps/terrain.raw")
    world.create_entity(
        Transform(),
        Mesh("heightmap", "heightmaps/terrain.raw", {"cell_size": 16.0, "height_scale": 1.25}),
        Material("terrain"),
        Terrain(),
    )
    i, j = np.array([10, 100, 200, 37]), np.array([20, 128, 250, 3])
    origins = np.column_stack([j * 16.0, np.full(4, 1000.0), i * 16.0])
    hits = raycast_many(world, origins, np.tile([0.0, -1.0, 0.0], (4, 1)), geometry=source)
    np.testing.assert_allclose(hits.point[:, 1], heights[i, j] * np.float32(1.25), atol=1e-4)


# ---- cubes and other meshes --------------------------------------------------------------


def test_ray_hits_the_near_face_of_a_cube_from_outside(world):
    cube = add_cube(world, position=(0.0, 0.0, -10.0))
    hit = raycast(world, (0.2, 0.3, 0.0), (0.0, 0.0, -1.0))
    assert hit is not None and hit.entity == cube and hit.kind == "mesh"
    np.testing.assert_allclose(hit.point, [0.2, 0.3, -9.0])
    np.testing.assert_allclose(hit.normal, [0.0, 0.0, 1.0])
    assert hit.distance == pytest.approx(9.0) and hit.front


def test_a_ray_from_inside_meets_the_far_wall_from_behind(world):
    add_cube(world, position=(0.0, 0.0, -10.0))
    hit = raycast(world, (0.0, 0.0, -10.0), (1.0, 0.0, 0.0))
    assert hit is not None and not hit.front
    np.testing.assert_allclose(hit.point, [1.0, 0.0, -10.0])
    np.testing.assert_allclose(hit.normal, [1.0, 0.0, 0.0])  # outward, not towards the ray
    assert raycast(world, (0.0, 0.0, -10.0), (1.0, 0.0, 0.0), back_faces=False) is None


def test_misses_short_rays_excluded_entities_and_bad_rays(world):
    cube = add_cube(world, position=(0.0, 0.0, -10.0))
    assert raycast(world, (0.0, 5.0, 0.0), (0.0, 0.0, -1.0)) is None  # passes above
    assert raycast(world, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)) is None  # points away
    assert raycast(world, (0.0, 0.0, 0.0), (0.0, 0.0, -1.0), max_distance=8.9) is None
    assert raycast(world, (0.0, 0.0, 0.0), (0.0, 0.0, -1.0), max_distance=9.0) is not None
    assert raycast(world, (0.0, 0.0, 0.0), (0.0, 0.0, -1.0), exclude={cube}) is None
    with pytest.raises(TarnError, match="non-zero"):
        raycast(world, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


def test_hits_on_edges_and_corners_are_not_lost(world):
    add_cube(world)
    for target in ([1.0, 1.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0], [-1.0, -1.0, 1.0]):
        origin = np.array(target) + np.array([0.3, 0.7, 5.0])
        hit = raycast(world, origin, np.array(target) - origin)
        assert hit is not None, target
        np.testing.assert_allclose(hit.point, target, atol=1e-9)


def test_rotated_scaled_cube_matches_its_world_matrix(world):
    add_cube(world, position=(3.0, -2.0, 1.0), rotation=(30.0, 45.0, 10.0), scale=(2.0, 0.5, 3.0))
    model = math3d.translation((3.0, -2.0, 1.0)) @ math3d.rotation_xyz((30.0, 45.0, 10.0))
    model = model.astype(np.float64) @ np.diag([2.0, 0.5, 3.0, 1.0])
    face_point = (model @ [0.2, 1.0, -0.4, 1.0])[:3]  # on the +Y face
    face_normal = np.linalg.inv(model[:3, :3]).T @ [0.0, 1.0, 0.0]
    face_normal /= np.linalg.norm(face_normal)
    origin = face_point + 6.0 * face_normal + np.array([0.1, 0.0, 0.0])
    hit = raycast(world, origin, face_point - origin)
    assert hit is not None
    np.testing.assert_allclose(hit.point, face_point, atol=1e-5)
    np.testing.assert_allclose(hit.normal, face_normal, atol=1e-6)


def test_a_child_cube_is_hit_where_its_parent_carries_it(world):
    world.create_entity(Name("boat"), Transform(position=(10.0, 0.0, 0.0), rotation=(0, 90, 0)))
    child = world.create_entity(
        Name("mast"),
        Transform(position=(0.0, 0.0, 4.0), scale=(0.5, 0.5, 0.5)),
        Mesh("cube"),
        Material("lit"),
        Parent("boat"),
    )
    HierarchySystem(world).process()
    # Turned 90 degrees about +Y the child's local +z offset points along world +x.
    hit = raycast(world, (14.0, 10.0, 0.0), (0.0, -1.0, 0.0))
    assert hit is not None and hit.entity == child
    np.testing.assert_allclose(hit.point, [14.0, 0.5, 0.0], atol=1e-5)
    world.component(child, Parent).name = "nobody"
    with pytest.raises(TarnError):  # the hierarchy names the problem; the child is a root
        HierarchySystem(world).process()


def test_a_mirrored_cube_keeps_outward_normals(world):
    add_cube(world, scale=(-1.0, 1.0, 1.0))
    hit = raycast(world, (5.0, 0.2, 0.1), (-1.0, 0.0, 0.0))
    assert hit is not None
    np.testing.assert_allclose(hit.normal, [1.0, 0.0, 0.0], atol=1e-12)


def test_moving_an_entity_or_changing_its_mesh_is_seen_by_the_next_ray(world):
    cube = add_cube(world)
    assert raycast(world, (0, 5, 0), (0, -1, 0)).point[1] == pytest.approx(1.0)
    world.component(cube, Transform).position[1] += 2.0  # an in-place edit
    assert raycast(world, (0, 5, 0), (0, -1, 0)).point[1] == pytest.approx(3.0)
    world.component(cube, Mesh).kind = "quad"  # a quad in the XY plane: a vertical ray misses
    assert raycast(world, (0, 5, 0), (0, -1, 0)) is None
    world.delete_entity(cube)
    assert raycast(world, (0, 0, 5), (0, 0, -1)) is None


def test_model_geometry_is_cached_and_rebuilt_when_the_file_is_reloaded(world):
    source = Heights()
    source.models["thing.gltf"] = fake_model(meshes.cube())
    world.create_entity(
        Transform(), Mesh("model", "thing.gltf", {"primitive": 0.0}), Material("lit")
    )
    first = raycast(world, (0, 5, 0), (0, -1, 0), geometry=source)
    assert first is not None and first.point[1] == pytest.approx(1.0)
    scene = ray_scene(world)
    built = scene.geometries[0]
    raycast(world, (0, 5, 0), (0, -1, 0))  # the source is remembered for the world
    assert scene.geometries[0] is built
    source.models["thing.gltf"] = fake_model(meshes.sphere(16, 8))  # what a reload swaps in
    again = raycast(world, (0, 5, 0), (0, -1, 0))
    assert scene.geometries[0] is not built
    assert again is not None and again.point[1] == pytest.approx(1.0)  # the pole
    assert abs(again.normal[0]) > 1e-3 or abs(again.normal[2]) > 1e-3  # a facet, not a face


def fake_model(mesh: meshes.MeshData) -> object:
    class Primitive:
        pass

    class Model:
        primitives = [Primitive()]

    Model.primitives[0].mesh = mesh  # type: ignore[attr-defined]
    return Model()


def test_a_model_mesh_without_a_source_is_seen_through_with_one_warning(world, caplog):
    world.create_entity(Transform(), Mesh("model", "gone.gltf", {}), Material("lit"))
    add_cube(world, position=(0.0, -5.0, 0.0))
    hit = raycast(world, (0, 5, 0), (0, -1, 0))
    assert hit is not None and hit.point[1] == pytest.approx(-4.0)
    raycast(world, (0, 5, 0), (0, -1, 0))
    assert sum("rays pass through" in r.message for r in caplog.records) == 1


def test_sphere_tree_equals_brute_force_over_its_triangles():
    data = meshes.sphere(24, 12)
    geometry = TriangleGeometry.from_mesh_data(data)
    assert geometry is not None and geometry.tree is not None
    rng = np.random.default_rng(11)
    n = 400
    origins = rng.normal(size=(n, 3)) * 3.0
    targets = data.positions[rng.integers(0, data.vertex_count, n)].astype(np.float64)
    targets[: n // 2] += rng.normal(size=(n // 2, 3)) * 0.3  # half aim at vertices exactly
    directions = targets - origins
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    hits = geometry.intersect(origins, directions, np.full(n, np.inf), True)
    corners = np.stack([geometry.v0, geometry.v0 + geometry.e1, geometry.v0 + geometry.e2], 1)
    expected = brute_force(origins, directions, corners)
    np.testing.assert_array_equal(np.isfinite(hits.t), np.isfinite(expected))
    np.testing.assert_allclose(hits.t[np.isfinite(expected)], expected[np.isfinite(expected)])


# ---- masks and batches -------------------------------------------------------------------


def test_water_is_hit_only_when_the_mask_asks(world):
    source = Heights(floor=np.zeros((5, 5)))
    add_terrain(world, "floor")  # y = 0
    water = world.create_entity(
        Transform(position=(4.0, 1.5, 4.0), rotation=(90.0, 0.0, 0.0), scale=(4.0, 4.0, 1.0)),
        Mesh("quad"),
        Material("water"),
        Water(),
    )
    below = raycast(world, (4, 5, 4), (0, -1, 0), geometry=source)
    assert below is not None and below.kind == "terrain"
    surface = raycast(world, (4, 5, 4), (0, -1, 0), mask=RayMask.ALL)
    assert surface is not None and surface.entity == water and surface.kind == "water"
    np.testing.assert_allclose(surface.normal, [0.0, 1.0, 0.0], atol=1e-6)
    assert raycast(world, (4, 5, 4), (0, -1, 0), mask=RayMask.MESHES) is None


def test_a_batch_equals_its_rays_one_by_one(world):
    rng = np.random.default_rng(5)
    source = Heights(ground=rng.integers(0, 40, size=(21, 21)))
    add_terrain(world, "ground", cell=4.0, scale=0.25)
    for k in range(60):  # enough for the entities' own tree
        world.create_entity(
            Transform(
                position=rng.uniform([0, 0, 0], [80, 15, 80]),
                rotation=rng.uniform(-180, 180, 3),
                scale=rng.uniform(0.3, 3.0, 3),
            ),
            Mesh("sphere" if k % 3 else "cube", params={"segments": 12.0, "rings": 6.0}),
            Material("lit"),
        )
    n = 200
    origins = rng.uniform([-10, 5, -10], [90, 40, 90], (n, 3))
    directions = rng.normal(size=(n, 3))
    limits = rng.uniform(20, 200, n)
    batch = raycast_many(world, origins, directions, limits, RayMask.ALL, geometry=source)
    assert 0 < batch.hit.sum() < n
    for k in range(n):
        one = raycast(world, origins[k], directions[k], limits[k], RayMask.ALL)
        if one is None:
            assert not batch.hit[k]
            continue
        assert batch.entity[k] == one.entity
        np.testing.assert_allclose(batch.point[k], one.point)
        np.testing.assert_allclose(batch.normal[k], one.normal)
        assert batch.distance[k] == pytest.approx(one.distance)


def test_instances_far_from_the_rays_are_never_tested_exactly(world):
    for k in range(2000):
        add_cube(world, f"c{k}", position=(float(k % 50) * 4.0, 0.0, float(k // 50) * 4.0))
    scene = ray_scene(world)
    raycast(world, (0.0, 10.0, 0.0), (0.0, -1.0, 0.0))
    tested = []
    original = scene._test_instances

    def counting(group, origins, directions, instances, limit, back_faces):
        tested.append(len(instances))
        return original(group, origins, directions, instances, limit, back_faces)

    scene._test_instances = counting  # type: ignore[method-assign]
    hit = raycast(world, (-2.0, 0.0, 0.0), (1.0, 0.0, 0.0))  # along a row of 50 cubes
    assert hit is not None and hit.point[0] == pytest.approx(-1.0)
    assert sum(tested) <= 4  # the first wave finds the nearest; the rest are never tried


# ---- the pixel ray -----------------------------------------------------------------------


@pytest.mark.parametrize(("x", "y"), [(0, 0), (319, 0), (0, 179), (160, 90), (37, 150)])
def test_the_pixel_ray_projects_back_onto_that_pixel(x, y):
    camera = Camera(position=(10.0, 20.0, 30.0), yaw=25.0, pitch=-15.0, fov=50.0)
    size = (320, 180)
    origin, direction = pixel_ray(camera, x, y, size)
    np.testing.assert_allclose(origin, camera.position)
    point = np.append(origin + 100.0 * direction, 1.0)
    clip = camera.projection(320 / 180).astype(np.float64) @ camera.view() @ point
    ndc = clip[:3] / clip[3]
    # bottom-left is (0, 0); the ray passes through the pixel's centre
    assert (ndc[0] + 1.0) / 2.0 * size[0] == pytest.approx(x + 0.5, abs=1e-4)
    assert (ndc[1] + 1.0) / 2.0 * size[1] == pytest.approx(y + 0.5, abs=1e-4)


def test_the_centre_pixel_looks_along_the_camera(world):
    camera = Camera(yaw=30.0, pitch=10.0)
    _, direction = pixel_ray(camera, 99.5, 49.5, (200, 100))
    np.testing.assert_allclose(direction, math3d.forward_vector(30.0, 10.0), atol=1e-6)
    assert math.isclose(np.linalg.norm(direction), 1.0)


def test_the_authoring_example_runs_as_written(monkeypatch, capsys):
    doc = (REPO / "docs" / "authoring.md").read_text()
    section = doc[doc.index("### Raycasts and picking") :]
    code = section[section.index("```python") + len("```python") : section.index("```\n\n")]
    monkeypatch.chdir(REPO)
    names: dict[str, object] = {}
    exec(compile(code, "docs/authoring.md", "exec"), names)
    world = names["world"]
    try:
        assert names["hit"].kind == "terrain" and capsys.readouterr().out.startswith("terrain")
        assert names["wet"] is not None and names["wet"].kind == "water"
        assert names["hits"].hit.all()
        assert names["under_mouse"] is not None and names["under_mouse"].kind == "terrain"
    finally:
        world.delete()


def test_a_model_part_is_named_by_its_model_and_seen_through_with_it(world):
    owner = world.create_entity(Name("boat"), Transform())
    part = world.create_entity(
        Transform(), Mesh("cube"), Material("lit"), ModelPart(owner=owner, parent=owner, node=3)
    )
    hit = raycast(world, (0, 5, 0), (0, -1, 0))
    assert hit is not None and hit.entity == part and hit.node == 3
    assert entity_label(world, part) == "boat (model node 3)"
    assert raycast(world, (0, 5, 0), (0, -1, 0), exclude=[owner]) is None


def test_the_benchmark_runs_and_its_table_names_every_figure():
    from tools.bench_raycast import bench_cubes, bench_terrain, table

    results = {"terrain": bench_terrain(1, (1, 10)), "cubes": bench_cubes(200, 1, (100,))}
    assert results["cubes"]["100 hit"] > 0 and results["terrain"]["10"] > 0
    text = table(results)
    assert "100 rays" in text and "1 after 10% moved" in text and "baseline" in text
