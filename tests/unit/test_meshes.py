"""Mesh builders: heightmap normals and tangents against analytic surfaces."""

from __future__ import annotations

import numpy as np
import pytest

from engine.resources import meshes


def analytic_surface(n: int, cell: float, scale: float):
    """h(x, z) = A sin(x / L) cos(z / L) sampled on an n x n grid (heights in 8-bit units)."""
    x = np.arange(n) * cell
    z = np.arange(n) * cell
    gx, gz = np.meshgrid(x, z)
    amp, length = 40.0, 300.0
    heights = 100.0 + amp * np.sin(gx / length) * np.cos(gz / length)
    dhdx = scale * amp / length * np.cos(gx / length) * np.cos(gz / length)
    dhdz = -scale * amp / length * np.sin(gx / length) * np.sin(gz / length)
    normals = np.stack([-dhdx, np.ones_like(dhdx), -dhdz], axis=-1)
    normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    return heights, normals.reshape(-1, 3)


def test_heightmap_normals_match_the_analytic_normals():
    heights, expected = analytic_surface(65, 16.0, 1.25)
    data = meshes.heightmap(heights, cell_size=16.0, height_scale=1.25)
    inner = np.zeros((65, 65), bool)
    inner[1:-1, 1:-1] = True  # border normals are one-sided differences
    cos_angle = np.sum(data.normals * expected, axis=1)[inner.reshape(-1)]
    assert np.degrees(np.arccos(np.clip(cos_angle.min(), -1, 1))) < 0.5


def test_tangent_frame_is_orthonormal_and_points_along_u():
    heights, _ = analytic_surface(33, 16.0, 1.25)
    data = meshes.heightmap(heights)
    t, n = data.tangents[:, :3], data.normals
    assert np.allclose(np.linalg.norm(t, axis=1), 1.0, atol=1e-5)
    assert np.abs(np.sum(t * n, axis=1)).max() < 1e-5
    assert (t[:, 0] > 0).all()  # +X is the direction of increasing u
    # Bitangent cross(N, T) * w must point along increasing v, i.e. +Z here.
    b = np.cross(n, t) * data.tangents[:, 3:]
    assert (b[:, 2] > 0).all()


def test_heightmap_layout_scale_and_texture_coordinates():
    heights = np.zeros((257, 257), np.float32)
    heights[10, 20] = 200.0
    data = meshes.heightmap(heights, cell_size=16.0, height_scale=1.25, uv_scale=1 / 16)
    assert data.vertex_count == 257 * 257
    assert data.indices.size == 256 * 256 * 6 and data.indices.dtype == np.uint32
    assert data.positions[:, 0].max() == pytest.approx(4096.0)
    assert data.positions[:, 2].max() == pytest.approx(4096.0)
    v = 10 * 257 + 20
    assert np.allclose(data.positions[v], [20 * 16, 250.0, 10 * 16])
    assert np.allclose(data.texcoords[v], [20 / 16, 10 / 16])


def test_grid_triangles_face_up():
    data = meshes.heightmap(np.zeros((4, 4), np.float32))
    tris = data.positions[data.indices.reshape(-1, 3)]
    normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    assert (normals[:, 1] > 0).all()  # counter-clockwise seen from above


def test_quad_matches_the_tutorial():
    q = meshes.quad()
    assert q.primitive == "triangle_strip" and q.vertex_count == 4
    assert np.allclose(q.normals, [0, 0, -1]) and np.allclose(q.tangents[:, :3], [1, 0, 0])
    b = np.cross(q.normals, q.tangents[:, :3]) * q.tangents[:, 3:]
    # Bitangent follows increasing v: the quad's v grows as y falls.
    assert np.allclose(b, [0, -1, 0])


@pytest.mark.parametrize("builder", [meshes.cube, meshes.sphere])
def test_closed_meshes_have_outward_normals_and_consistent_winding(builder):
    data = builder()
    tris = data.indices.reshape(-1, 3)
    p = data.positions[tris]
    face_n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    centre = p.mean(axis=1)
    keep = np.linalg.norm(face_n, axis=1) > 1e-9  # the sphere's poles have slivers
    assert (np.sum(face_n[keep] * centre[keep], axis=1) > 0).all()
    assert (np.sum(data.normals * data.positions, axis=1) > 0).all()


def test_interleaved_layout_matches_the_attribute_table():
    data = meshes.quad()
    flat = data.interleaved()
    assert flat.shape == (4, sum(size for _, size in meshes.VERTEX_ATTRIBUTES))
    assert np.allclose(flat[:, :3], data.positions)


@pytest.mark.parametrize("builder", [meshes.cube, meshes.sphere, meshes.quad])
def test_bitangent_follows_increasing_v(builder):
    """cross(N, T) * w must point along dP/dv, or normal maps come out with green flipped."""
    data = builder()
    b = np.cross(data.normals, data.tangents[:, :3]) * data.tangents[:, 3:]
    if data.indices is None:  # the quad: a strip of two triangles
        tris = np.array([[0, 1, 2], [2, 1, 3]])
    else:
        tris = data.indices.reshape(-1, 3)
    p, uv = data.positions[tris], data.texcoords[tris]
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    d1, d2 = uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    keep = np.abs(det) > 1e-9
    dp_dv = (e2 * d1[:, :1] - e1 * d2[:, :1])[keep] / det[keep, None]
    corner_b = b[tris[keep, 0]]
    assert (np.sum(dp_dv * corner_b, axis=1) > 0).mean() > 0.99
