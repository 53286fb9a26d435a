"""Every drawn entity's transform in shared arrays, so matrices are built in bulk with numpy.

A :class:`~engine.components.Transform` stays a plain component: code sets
``transform.position = p`` or edits it in place (``transform.position[1] += 5``). Once
its entity is in a :class:`~engine.world.World`, the store *adopts* it: its position,
rotation and scale become views into one row of the store's arrays, so both kinds of
edit land in the store's memory. Once a frame :meth:`TransformStore.sync` compares those
arrays with a snapshot of the last frame's (a vectorised comparison: no Python per
entity), rebuilds the model matrices of exactly the rows that differ, composes children
under parents, and stamps each changed row with the frame's tick, so the GPU copies and
the culling caches know what to refresh.

Rows live in blocks that never move once made (each twice the size of the one before,
so a store of n rows has about log2(n) of them and a sync is a few large numpy
operations), so the views handed to transforms stay valid as the store grows. A
transform whose entity leaves the world gets its own arrays back, with the values it had.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from engine.components import Transform

FIRST_BLOCK = 4096  # rows in the first block; each next block doubles
TRS = ("position", "rotation", "scale")
_COLUMNS = {"position": slice(0, 3), "rotation": slice(3, 6), "scale": slice(6, 9)}


def trs_rows(positions: np.ndarray, rotations: np.ndarray, scales: np.ndarray) -> np.ndarray:
    """Model matrices ``T @ Rz @ Ry @ Rx @ S`` for many transforms at once, as (n, 3, 4).

    The bottom row of an affine matrix is always (0, 0, 0, 1), so only the top three rows
    are kept: what the GPU reads and what composing parents needs. Rotations are degrees.
    """
    angles = np.radians(np.asarray(rotations, dtype=np.float64))
    cx, cy, cz = np.cos(angles).T
    sx, sy, sz = np.sin(angles).T
    n = angles.shape[0]
    rotation = np.empty((n, 3, 3), dtype=np.float64)
    # Rz @ Ry @ Rx written out (column vectors, counter-clockwise about each axis).
    rotation[:, 0, 0] = cz * cy
    rotation[:, 0, 1] = cz * sy * sx - sz * cx
    rotation[:, 0, 2] = cz * sy * cx + sz * sx
    rotation[:, 1, 0] = sz * cy
    rotation[:, 1, 1] = sz * sy * sx + cz * cx
    rotation[:, 1, 2] = sz * sy * cx - cz * sx
    rotation[:, 2, 0] = -sy
    rotation[:, 2, 1] = cy * sx
    rotation[:, 2, 2] = cy * cx
    rows = np.empty((n, 3, 4), dtype=np.float32)
    rows[:, :, :3] = rotation * np.asarray(scales, dtype=np.float64)[:, None, :]
    rows[:, :, 3] = positions
    return rows


def compose_rows(parent: np.ndarray, child: np.ndarray) -> np.ndarray:
    """``parent @ child`` for stacks of affine (n, 3, 4) matrices."""
    out = np.empty_like(child)
    out[:, :, :3] = parent[:, :, :3] @ child[:, :, :3]
    out[:, :, 3] = np.einsum("nij,nj->ni", parent[:, :, :3], child[:, :, 3]) + parent[:, :, 3]
    return out


class TransformStore:
    """The transforms of one world's entities, a row each, with their world matrices.

    ``instance_data[row]`` is what the GPU reads per row: the model matrix's top three
    rows (parents applied) and, as a fourth, the colour the pass drawing it gives it
    (``world_rows`` and ``colours`` are views of the two parts). ``versions[row]`` is the
    tick at which it last changed. Row numbers are stable for as long as the transform
    stays adopted; freed rows are reused.
    """

    def __init__(self) -> None:
        self.tick = 0  # advanced by every sync that found a change
        self._blocks: list[np.ndarray] = []  # (rows, 9) float32: position, rotation, scale
        self._starts: list[int] = []  # the first row of each block
        self._snapshots: list[np.ndarray] = []  # the values the matrices were built from
        self._owners: list[Transform | None] = []
        self._free: list[int] = []
        self._by_id: dict[int, int] = {}  # id(transform) -> row
        self.instance_data = np.zeros((0, 4, 4), dtype=np.float32)
        self.versions = np.zeros(0, dtype=np.int64)
        self.parents = np.zeros(0, dtype=np.int64)  # parent row, or -1
        self.live = np.zeros(0, dtype=bool)  # rows owned by a transform
        # The largest factor a row's matrix stretches any direction by (bounding spheres).
        self.scale_bound = np.zeros(0, dtype=np.float32)
        self._hierarchy = False
        self._local = np.zeros((0, 3, 4), dtype=np.float32)  # with a hierarchy: own matrices
        self._levels: list[np.ndarray] | None = None  # live rows by depth; None: recompute
        self._seen: object = None

    # ---- rows ------------------------------------------------------------------------

    @property
    def capacity(self) -> int:
        return self._starts[-1] + len(self._blocks[-1]) if self._blocks else 0

    def __len__(self) -> int:
        return len(self._by_id)

    def row_of(self, transform: Transform) -> int | None:
        return self._by_id.get(id(transform))

    def adopt(self, transform: Transform) -> int:
        """Give ``transform`` a row (once) and make its vectors views into it."""
        row = self._by_id.get(id(transform))
        if row is not None:
            return row
        other = transform.__dict__.get("_store")
        if other is not None and other is not self:
            other.release(transform)  # a transform belongs to one world at a time
        if not self._free:
            self._grow()
        row = self._free.pop()
        index, offset = self._locate(row)
        block = self._blocks[index]
        values = transform.__dict__
        for name in TRS:
            block[offset, _COLUMNS[name]] = values[name]
        # Not equal to anything (NaN): the next sync builds this row's matrix.
        self._snapshots[index][offset] = np.nan
        for name in TRS:
            values[name] = block[offset, _COLUMNS[name]]
        values["_store"] = self
        self._owners[row] = transform
        self._by_id[id(transform)] = row
        self.parents[row] = -1
        self.live[row] = True
        self._levels = None
        return row

    def release(self, transform: Transform) -> None:
        """Hand ``transform`` its own arrays back (its entity left the world)."""
        row = self._by_id.pop(id(transform), None)
        if row is None:
            return
        values = transform.__dict__
        for name in TRS:
            values[name] = np.array(values[name], dtype=np.float32)
        values.pop("_store", None)
        self._owners[row] = None
        self.live[row] = False
        self.parents[row] = -1
        orphans = np.flatnonzero(self.parents == row)
        if orphans.size:  # they become roots, their world matrices their own
            self.parents[orphans] = -1
            for orphan in orphans:
                self._mark(int(orphan))
            self._set_hierarchy()
        self.instance_data[row] = 0.0
        self._free.append(row)
        self._levels = None

    def set_parent(self, child: Transform, parent: Transform | None) -> None:
        """Compose ``child`` under ``parent`` (None: a root); both are adopted if needed."""
        row = self.adopt(child)
        parent_row = -1 if parent is None else self.adopt(parent)
        if parent_row == row:
            raise ValueError("a transform cannot be its own parent")
        if self.parents[row] != parent_row:
            self.parents[row] = parent_row
            self._mark(row)
            self._set_hierarchy()
            self._levels = None

    def _mark(self, row: int) -> None:
        """Make the next sync rebuild ``row`` (NaN equals nothing, not even itself)."""
        index, offset = self._locate(row)
        self._snapshots[index][offset] = np.nan

    def _set_hierarchy(self) -> None:
        """Switch between the flat and the tree sync; either way every row is rebuilt once,
        as the cache of own matrices (tree) or the world matrices (flat) is then stale."""
        hierarchy = bool((self.parents >= 0).any())
        if hierarchy != self._hierarchy:
            self._hierarchy = hierarchy
            for snapshot in self._snapshots:
                snapshot[:] = np.nan

    def _grow(self) -> None:
        start = self.capacity
        size = FIRST_BLOCK << len(self._blocks)
        self._starts.append(start)
        self._blocks.append(np.zeros((size, 9), dtype=np.float32))
        self._snapshots.append(np.zeros((size, 9), dtype=np.float32))
        self._owners.extend([None] * size)
        self._free.extend(range(start + size - 1, start - 1, -1))  # lowest rows first
        data = np.zeros((self.capacity, 4, 4), dtype=np.float32)
        data[:start] = self.instance_data
        data[start:, 3] = 1.0  # white until a pass gives the row a colour
        self.instance_data = data
        self.versions = np.concatenate([self.versions, np.zeros(size, dtype=np.int64)])
        self.parents = np.concatenate([self.parents, np.full(size, -1, dtype=np.int64)])
        self.live = np.concatenate([self.live, np.zeros(size, dtype=bool)])
        self.scale_bound = np.concatenate([self.scale_bound, np.ones(size, dtype=np.float32)])
        local = np.zeros((self.capacity, 3, 4), dtype=np.float32)
        local[:start] = self._local
        self._local = local

    def _locate(self, row: int) -> tuple[int, int]:
        """The block holding ``row`` and the row's offset in it."""
        index = (row // FIRST_BLOCK + 1).bit_length() - 1
        return index, row - self._starts[index]

    @property
    def world_rows(self) -> np.ndarray:
        """(capacity, 3, 4): each row's model matrix without its constant bottom row."""
        return self.instance_data[:, :3]

    @property
    def colours(self) -> np.ndarray:
        """(capacity, 4): each row's instance colour (RGBA)."""
        return self.instance_data[:, 3]

    def set_colours(self, rows: np.ndarray, colours: np.ndarray) -> None:
        """Give rows their instance colour; only rows whose colour differs count as changed."""
        rows = np.asarray(rows, dtype=np.int64)
        colours = np.asarray(colours, dtype=np.float32).reshape(-1, 4)
        differs = (self.instance_data[rows, 3] != colours).any(axis=1)
        if differs.any():
            self.tick += 1
            self.instance_data[rows[differs], 3] = colours[differs]
            self.versions[rows[differs]] = self.tick

    # ---- once a frame ----------------------------------------------------------------

    def follow(self, transforms: list[tuple[int, Transform]]) -> None:
        """Adopt every transform in esper's ``get_component(Transform)`` list and release
        the ones that left; a no-op while the list is the same object (no entity or
        component was added or removed anywhere since the last call)."""
        if transforms is self._seen:
            return
        self._seen = transforms
        present = {id(t): t for _, t in transforms}
        for key in [k for k in self._by_id if k not in present]:
            owner = self._owners[self._by_id[key]]
            if owner is not None:
                self.release(owner)
        for key, transform in present.items():
            if key not in self._by_id:
                self.adopt(transform)

    def sync(self) -> np.ndarray:
        """Rebuild the matrices of every row that changed; return those rows (sorted).

        Changed means: its values differ from the last sync's (``=`` or an in-place edit
        alike), it was just adopted or re-parented, or a parent above it changed. A row
        whose position alone changed (the common case: things move more than they turn)
        only gets its translation column rewritten.
        """
        changed_blocks = []
        for index, (block, snapshot) in enumerate(zip(self._blocks, self._snapshots, strict=True)):
            differs = block != snapshot
            if not differs.any():  # the usual frame: one flat test per block, no more
                continue
            rows = np.flatnonzero(differs.any(axis=1))
            base = self._starts[index]
            size = len(block)
            dense = 2 * rows.size > size  # most rows changed: whole-block copies beat gathers
            if dense:
                np.copyto(snapshot, block)
            else:
                snapshot[rows] = block[rows]
            changed_blocks.append(rows + base)
            if self._hierarchy:
                continue
            turned = np.flatnonzero(differs[:, 3:].any(axis=1))  # rotation or scale too
            if dense:
                # Translations of every row (unchanged ones get what they had), then the
                # full matrices of rows that turned or scaled.
                self.instance_data[base : base + size, :3, 3] = block[:, 0:3]
            else:
                moved = rows[~np.isin(rows, turned, assume_unique=True)]
                self.instance_data[moved + base, :3, 3] = block[moved, 0:3]
            if turned.size:
                values = block[turned]
                self.instance_data[turned + base, :3] = trs_rows(
                    values[:, 0:3], values[:, 3:6], values[:, 6:9]
                )
                self.scale_bound[turned + base] = np.abs(values[:, 6:9]).max(axis=1)
        if not changed_blocks:
            return np.zeros(0, dtype=np.int64)
        changed = np.concatenate(changed_blocks)
        changed = changed[self.live[changed]]
        if changed.size == 0:
            return changed
        self.tick += 1
        if self._hierarchy:
            changed = self._compose(changed)
            columns = self.world_rows[changed, :, :3]
            self.scale_bound[changed] = np.sqrt(
                np.einsum("nij,nij->nj", columns, columns).max(axis=1)
            )
        self.versions[changed] = self.tick
        return changed

    def write(self, rows: np.ndarray, name: str, values: np.ndarray) -> None:
        """Set ``position``, ``rotation`` or ``scale`` of many rows at once: what a bulk
        writer (the physics engine's poses) does instead of one assignment an entity.
        The transforms see it at once (their vectors are views of these rows)."""
        rows = np.asarray(rows, dtype=np.int64)
        values = np.asarray(values, dtype=np.float32).reshape(-1, 3)
        for start, block in zip(self._starts, self._blocks, strict=True):
            pick = (rows >= start) & (rows < start + len(block))
            if pick.any():
                block[rows[pick] - start, _COLUMNS[name]] = values[pick]

    def _values(self, rows: np.ndarray) -> np.ndarray:
        out = np.empty((rows.size, 9), dtype=np.float32)
        for index, (start, block) in enumerate(zip(self._starts, self._blocks, strict=True)):
            pick = (rows >= start) & (rows < start + len(block))
            if pick.any():
                out[pick] = self._blocks[index][rows[pick] - start]
        return out

    def _compose(self, changed: np.ndarray) -> np.ndarray:
        """World matrices down the tree for the changed rows and everything below them.

        Own (local) matrices are cached, so only changed rows are rebuilt; the rows of
        each depth are known (recomputed only when the tree changes), so the rows under a
        change are found and composed a level at a time, in numpy.
        """
        values = self._values(changed)
        self._local[changed] = trs_rows(values[:, 0:3], values[:, 3:6], values[:, 6:9])
        if self._levels is None:
            self._levels = self._depth_levels()
        parents = self.parents
        dirty = np.zeros(self.capacity, dtype=bool)
        dirty[changed] = True
        for level in self._levels[1:]:
            dirty[level] |= dirty[parents[level]]
        world = self.world_rows
        roots = self._levels[0]
        pick = roots[dirty[roots]]
        world[pick] = self._local[pick]
        for level in self._levels[1:]:
            pick = level[dirty[level]]
            if pick.size:
                world[pick] = compose_rows(world[parents[pick]], self._local[pick])
        return np.flatnonzero(dirty & self.live)

    def _depth_levels(self) -> list[np.ndarray]:
        """Live rows grouped by depth (roots first); a cycle never reaches a root."""
        parents = self.parents
        live_rows = np.flatnonzero(self.live)
        current = live_rows[parents[live_rows] < 0]
        levels = [current]
        remaining = live_rows[parents[live_rows] >= 0]
        while remaining.size:
            reached = np.isin(parents[remaining], current)
            if not reached.any():
                raise ValueError("transform parents form a cycle")
            current = remaining[reached]
            levels.append(current)
            remaining = remaining[~reached]
        return levels

    def owners(self, rows: Iterable[int]) -> list[Transform | None]:
        return [self._owners[r] for r in rows]
