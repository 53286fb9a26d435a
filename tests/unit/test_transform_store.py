"""The transform store: bulk matrices, change detection, adoption and the hierarchy (no GL)."""

from __future__ import annotations

import esper
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from engine import math3d
from engine.components import Mesh, Transform
from engine.transform_store import FIRST_BLOCK, TransformStore, compose_rows, trs_rows
from engine.world import World

finite = st.floats(-500.0, 500.0, allow_nan=False, width=32)
scales = st.floats(0.0625, 20.0, width=32) | st.floats(-20.0, -0.0625, width=32)


def expected_matrix(t: Transform) -> np.ndarray:
    return math3d.translation(t.position) @ math3d.rotation_xyz(t.rotation) @ math3d.scale(t.scale)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(*[finite] * 3, *[finite] * 3, *[scales] * 3), min_size=1, max_size=12))
def test_bulk_matrices_match_the_one_by_one_product(values) -> None:
    array = np.array(values, dtype=np.float32)
    rows = trs_rows(array[:, 0:3], array[:, 3:6], array[:, 6:9])
    for row, value in zip(rows, array, strict=True):
        t = Transform(value[0:3], value[3:6], value[6:9])
        np.testing.assert_allclose(row, expected_matrix(t)[:3], rtol=1e-4, atol=1e-3)
        np.testing.assert_allclose(t.matrix()[:3], row, rtol=1e-4, atol=1e-3)


def test_normal_matrix_is_the_inverse_transpose_without_an_inverse() -> None:
    t = Transform((3.0, 1.0, -2.0), (30.0, -45.0, 10.0), (2.0, 0.5, -3.0))
    expected = np.linalg.inv(t.matrix()[:3, :3].astype(np.float64)).T
    np.testing.assert_allclose(t.normal_matrix(), expected, rtol=1e-5, atol=1e-6)


def test_assignment_and_in_place_edits_are_both_seen() -> None:
    store = TransformStore()
    a, b, c = Transform(), Transform((1.0, 2.0, 3.0)), Transform()
    rows = [store.adopt(t) for t in (a, b, c)]
    assert set(store.sync()) == set(rows)  # new rows are built once
    assert store.sync().size == 0  # and then nothing changes
    a.position = (5.0, 0.0, 0.0)
    b.position[1] += 10.0
    changed = store.sync()
    assert sorted(changed) == sorted(rows[:2])
    np.testing.assert_allclose(store.world_rows[rows[0], :, 3], (5.0, 0.0, 0.0))
    np.testing.assert_allclose(store.world_rows[rows[1], :, 3], (1.0, 12.0, 3.0))
    c.rotation[2] = 90.0
    c.scale = (2.0, 2.0, 2.0)
    assert list(store.sync()) == [rows[2]]
    np.testing.assert_allclose(store.world_rows[rows[2]], expected_matrix(c)[:3], atol=1e-5)
    assert store.scale_bound[rows[2]] == pytest.approx(2.0)


def test_versions_stamp_only_the_rows_that_changed() -> None:
    store = TransformStore()
    ts = [Transform((float(i), 0.0, 0.0)) for i in range(10)]
    for t in ts:
        store.adopt(t)
    store.sync()
    before = store.versions.copy()
    ts[3].position[2] = 1.0
    store.sync()
    bumped = np.flatnonzero(store.versions != before)
    assert list(bumped) == [store.row_of(ts[3])]


def test_released_transforms_keep_their_values_in_arrays_of_their_own() -> None:
    store = TransformStore()
    t = Transform((1.0, 2.0, 3.0), (0.0, 45.0, 0.0))
    row = store.adopt(t)
    assert np.shares_memory(t.position, store._blocks[0])
    store.release(t)
    assert not np.shares_memory(t.position, store._blocks[0])
    np.testing.assert_allclose(t.position, (1.0, 2.0, 3.0))
    t.position[0] = 9.0  # no longer the store's business
    other = Transform((7.0, 7.0, 7.0))
    assert store.adopt(other) == row  # the freed row is reused
    store.sync()
    np.testing.assert_allclose(store.world_rows[row, :, 3], (7.0, 7.0, 7.0))


def test_the_store_grows_without_moving_rows_already_handed_out() -> None:
    store = TransformStore()
    first = Transform((1.0, 1.0, 1.0))
    store.adopt(first)
    view = first.position
    many = [Transform((float(i), 0.0, 0.0)) for i in range(3 * FIRST_BLOCK)]
    for t in many:
        store.adopt(t)
    assert store.capacity >= 3 * FIRST_BLOCK + 1
    assert first.position is view  # the same view, still into live memory
    first.position[0] = 42.0
    store.sync()
    assert store.world_rows[store.row_of(first), 0, 3] == 42.0
    last = many[-1]
    np.testing.assert_allclose(store.world_rows[store.row_of(last), :, 3], last.position)


def test_children_compose_under_rotated_scaled_parents() -> None:
    store = TransformStore()
    parent = Transform((10.0, 0.0, 0.0), (0.0, 90.0, 0.0), (2.0, 2.0, 2.0))
    child = Transform((1.0, 0.0, 0.0), (0.0, 0.0, 30.0), (1.0, 3.0, 1.0))
    grandchild = Transform((0.0, 1.0, 0.0))
    store.set_parent(child, parent)
    store.set_parent(grandchild, child)
    store.sync()
    world_child = expected_matrix(parent) @ expected_matrix(child)
    world_grandchild = world_child @ expected_matrix(grandchild)
    np.testing.assert_allclose(store.world_rows[store.row_of(child)], world_child[:3], atol=1e-4)
    np.testing.assert_allclose(
        store.world_rows[store.row_of(grandchild)], world_grandchild[:3], atol=1e-4
    )
    # Moving the parent moves what hangs below it, and only that.
    parent.position[1] = 5.0
    changed = set(store.sync())
    assert changed == {store.row_of(t) for t in (parent, child, grandchild)}
    moved = (expected_matrix(parent) @ expected_matrix(child) @ expected_matrix(grandchild))[:3]
    np.testing.assert_allclose(store.world_rows[store.row_of(grandchild)], moved, atol=1e-4)


def test_parent_cycles_are_refused() -> None:
    store = TransformStore()
    a, b = Transform(), Transform()
    store.set_parent(a, b)
    store.set_parent(b, a)
    with pytest.raises(ValueError, match="cycle"):
        store.sync()
    with pytest.raises(ValueError, match="own parent"):
        store.set_parent(a, a)


def test_compose_rows_is_the_matrix_product() -> None:
    rng = np.random.default_rng(1)
    a = rng.normal(size=(5, 3, 4)).astype(np.float32)
    b = rng.normal(size=(5, 3, 4)).astype(np.float32)
    full = lambda m: np.concatenate([m, np.tile([[0, 0, 0, 1]], (len(m), 1, 1))], axis=1)  # noqa: E731
    np.testing.assert_allclose(compose_rows(a, b), (full(a) @ full(b))[:, :3], atol=1e-5)


def test_the_world_adopts_on_create_and_lets_go_on_delete() -> None:
    world = World()
    try:
        t = Transform((1.0, 2.0, 3.0))
        entity = world.create_entity(t, Mesh("cube"))
        assert world.transforms.row_of(t) is not None
        world.delete_entity(entity)
        assert world.transforms.row_of(t) is None
        np.testing.assert_allclose(t.position, (1.0, 2.0, 3.0))
        # A transform added behind the world's back (esper directly) is followed too.
        world.activate()
        behind = Transform((4.0, 0.0, 0.0))
        raw = esper.create_entity(behind)
        world.transforms.follow(world.component_list(Transform))
        assert world.transforms.row_of(behind) is not None
        esper.delete_entity(raw, immediate=True)
        world.transforms.follow(world.component_list(Transform))
        assert world.transforms.row_of(behind) is None
    finally:
        world.delete()


def test_only_the_changed_branch_is_rebuilt() -> None:
    store = TransformStore()
    root = Transform((0.0, 0.0, 0.0), (0.0, 30.0, 0.0))
    branches = [Transform((float(i), 0.0, 0.0)) for i in range(3)]
    leaves = [[Transform((0.0, float(j), 0.0)) for j in range(4)] for _ in branches]
    for branch, twigs in zip(branches, leaves, strict=True):
        store.set_parent(branch, root)
        for twig in twigs:
            store.set_parent(twig, branch)
    loose = [Transform((9.0, 9.0, float(k))) for k in range(50)]  # no parents at all
    for t in loose:
        store.adopt(t)
    store.sync()
    leaves[1][2].position[0] = 5.0
    assert list(store.sync()) == [store.row_of(leaves[1][2])]
    branches[2].rotation[1] = 10.0
    expected = {store.row_of(t) for t in (branches[2], *leaves[2])}
    assert set(store.sync()) == expected
    world = expected_matrix(root) @ expected_matrix(branches[2]) @ expected_matrix(leaves[2][3])
    np.testing.assert_allclose(store.world_rows[store.row_of(leaves[2][3])], world[:3], atol=1e-4)


def test_children_of_a_released_parent_become_roots() -> None:
    store = TransformStore()
    parent = Transform((100.0, 0.0, 0.0))
    child = Transform((1.0, 2.0, 3.0))
    store.set_parent(child, parent)
    store.sync()
    assert store.world_rows[store.row_of(child), 0, 3] == pytest.approx(101.0)
    store.release(parent)
    store.sync()
    np.testing.assert_allclose(store.world_rows[store.row_of(child), :, 3], (1.0, 2.0, 3.0))


def test_a_bulk_write_lands_in_the_transforms_and_the_next_sync_sees_it():
    store = TransformStore()
    transforms = [Transform(position=(k, 0.0, 0.0)) for k in range(5)]
    rows = np.array([store.adopt(t) for t in transforms])
    store.sync()
    store.write(rows[[1, 3]], "position", np.array([[10.0, 1.0, 2.0], [30.0, 3.0, 4.0]]))
    store.write(rows[[3]], "rotation", np.array([[0.0, 90.0, 0.0]]))
    assert transforms[1].position.tolist() == [10.0, 1.0, 2.0]
    assert transforms[3].rotation.tolist() == [0.0, 90.0, 0.0]
    assert sorted(store.sync().tolist()) == sorted(rows[[1, 3]].tolist())
    assert store.world_rows[rows[3], :, 3].tolist() == [30.0, 3.0, 4.0]
