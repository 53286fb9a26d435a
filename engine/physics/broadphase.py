"""Which colliders' boxes overlap: a uniform grid over numpy arrays, kept for what rests.

Each world box is entered in every grid cell it covers (cells about twice a typical
box's size); boxes sharing a cell are candidates, kept if their boxes overlap. Boxes
that have not moved since the grid was built are *resting*: their pairs among
themselves are found once and kept. Boxes that moved since are *moving*: each step they
are looked up in the resting grid (a sorted array of cell keys: ``searchsorted``) and
among themselves, so a step costs what the movers touch, not what the whole scene
holds. When more than a quarter of the boxes have moved, the grid is built again with
everything resting. Boxes larger than ``BIG_CELLS`` cells a side (a terrain, a floor)
stay out of the grid and are tested against every box directly.
"""

from __future__ import annotations

import numpy as np

BIG_CELLS = 4  # a box wider than this many cells on an axis is tested against all boxes
REBUILD_SHARE = 0.25  # rebuild once this share of the boxes has moved since the last build
_BITS = 21  # bits per axis in a cell key (three axes in an int64)
_LIMIT = (1 << (_BITS - 1)) - 1


def pair_keys(i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """One int64 per unordered pair, low index first: sortable, comparable, unique."""
    low, high = np.minimum(i, j), np.maximum(i, j)
    return (low.astype(np.int64) << 32) | high.astype(np.int64)


def split_keys(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return keys >> 32, keys & 0xFFFFFFFF


def boxes_overlap(lows: np.ndarray, highs: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Whether boxes i[k] and j[k] overlap (touching counts)."""
    ok = np.ones(len(i), dtype=bool)
    for axis in range(3):
        ok &= (lows[i, axis] <= highs[j, axis]) & (lows[j, axis] <= highs[i, axis])
    return ok


class GridBroadPhase:
    """Overlapping pairs of n boxes ((n, 3) ``lows`` and ``highs``, world space)."""

    def __init__(self) -> None:
        self.lows = np.zeros((0, 3))
        self.highs = np.zeros((0, 3))
        self.cell = 1.0
        self.moving = np.zeros(0, dtype=bool)  # moved since the grid was built
        self._keys = np.zeros(0, dtype=np.int64)  # resting entries' cell keys, sorted
        self._boxes = np.zeros(0, dtype=np.int64)  # the box of each entry
        self._big = np.zeros(0, dtype=np.int64)  # resting boxes out of the grid
        self._resting_pairs = np.zeros(0, dtype=np.int64)  # pair keys among resting boxes

    def __len__(self) -> int:
        return int(self.lows.shape[0])

    def build(self, lows: np.ndarray, highs: np.ndarray) -> None:
        """Start again from these boxes, all resting."""
        self.lows = np.array(lows, dtype=np.float64).reshape(-1, 3)
        self.highs = np.array(highs, dtype=np.float64).reshape(-1, 3)
        self.moving = np.zeros(len(self.lows), dtype=bool)
        extent = (self.highs - self.lows).max(axis=1) if len(self.lows) else np.ones(1)
        typical = float(np.median(extent)) if extent.size else 1.0
        self.cell = max(2.0 * typical, 1e-6)
        everything = np.arange(len(self.lows))
        keys, boxes, big = self._entries(everything)
        order = np.argsort(keys, kind="stable")
        self._keys, self._boxes, self._big = keys[order], boxes[order], big
        pairs = [self._pairs_within(self._keys, self._boxes), self._against_all(big, everything)]
        self._resting_pairs = np.unique(np.concatenate(pairs))

    def grow(self, count: int) -> None:
        """``count`` more boxes at the end, empty (they meet nothing) and resting until
        :meth:`update` gives them their boxes."""
        self.lows = np.concatenate([self.lows, np.full((count, 3), np.inf)])
        self.highs = np.concatenate([self.highs, np.full((count, 3), -np.inf)])
        self.moving = np.concatenate([self.moving, np.zeros(count, dtype=bool)])

    def update(self, moved: np.ndarray, lows: np.ndarray, highs: np.ndarray) -> np.ndarray:
        """Take the new boxes of the ``moved`` indices; return every overlapping pair's key
        (:func:`pair_keys`), each once: the resting pairs sorted, then the moving ones."""
        moved = np.asarray(moved, dtype=np.int64)
        if moved.size:
            self.lows[moved] = lows
            self.highs[moved] = highs
            fresh = moved[~self.moving[moved]]
            if fresh.size:
                self.moving[fresh] = True
                if self.moving.sum() > REBUILD_SHARE * len(self):
                    self.build(self.lows, self.highs)
                    return self._resting_pairs
                self._forget_resting(fresh)
        # Disjoint: a moving pair has a mover in it, a resting pair none.
        return np.concatenate([self._resting_pairs, self._moving_pairs()])

    # ---- inside ------------------------------------------------------------------------

    def _forget_resting(self, fresh: np.ndarray) -> None:
        """Boxes that started moving leave the resting grid and its pairs."""
        keep = ~self.moving[self._boxes]
        self._keys, self._boxes = self._keys[keep], self._boxes[keep]
        self._big = self._big[~self.moving[self._big]]
        a, b = split_keys(self._resting_pairs)
        self._resting_pairs = self._resting_pairs[~(self.moving[a] | self.moving[b])]

    def _moving_pairs(self) -> np.ndarray:
        """Pairs with a moving box: movers among themselves (their own small grid), with
        the resting grid (looked up), and with the big boxes (tested against all)."""
        movers = np.flatnonzero(self.moving)
        if movers.size == 0:
            return np.zeros(0, dtype=np.int64)
        keys, boxes, big = self._entries(movers)
        order = np.argsort(keys, kind="stable")
        keys, boxes = keys[order], boxes[order]
        found = [self._pairs_within(keys, boxes), self._against_resting(keys, boxes)]
        found.append(self._against_all(big, np.arange(len(self))))
        resting_big = self._big
        if resting_big.size:
            found.append(self._against_all(resting_big, movers))
        return np.unique(np.concatenate(found))

    def _cells(self, boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        low = np.floor(self.lows[boxes] / self.cell)
        high = np.floor(self.highs[boxes] / self.cell)
        low = np.clip(low, -_LIMIT, _LIMIT).astype(np.int64)
        high = np.clip(high, -_LIMIT, _LIMIT).astype(np.int64)
        return low, high

    def _entries(self, boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(cell key, box) for every cell each box covers; and the boxes too big for it."""
        low, high = self._cells(boxes)
        span = high - low + 1
        big = (span > BIG_CELLS).any(axis=1)
        large = boxes[big]
        boxes, low, span = boxes[~big], low[~big], span[~big]
        counts = np.maximum(span, 0).prod(axis=1)  # an empty box (inf..-inf) has no cells
        owner = np.repeat(np.arange(len(boxes)), counts)
        k = np.arange(owner.size) - np.repeat(np.cumsum(counts) - counts, counts)
        sx, sy = span[owner, 0], span[owner, 1]
        cell = low[owner] + np.stack([k % sx, (k // sx) % sy, k // (sx * sy)], axis=1)
        offset = cell + _LIMIT + 1
        key = (offset[:, 0] << (2 * _BITS)) | (offset[:, 1] << _BITS) | offset[:, 2]
        return key, boxes[owner], large

    def _pairs_within(self, keys: np.ndarray, boxes: np.ndarray) -> np.ndarray:
        """Pairs of boxes sharing a cell (entries sorted by key), overlap-checked."""
        if keys.size < 2:
            return np.zeros(0, dtype=np.int64)
        starts = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]])
        ends = np.r_[starts[1:], keys.size]
        group_end = np.repeat(ends, ends - starts)
        partners = group_end - np.arange(keys.size) - 1  # later entries of the same cell
        first = np.repeat(np.arange(keys.size), partners)
        step = np.arange(first.size) - np.repeat(np.cumsum(partners) - partners, partners)
        second = first + 1 + step
        return self._checked(boxes[first], boxes[second])

    def _against_resting(self, keys: np.ndarray, boxes: np.ndarray) -> np.ndarray:
        """Pairs of the given entries with resting entries of the same cell."""
        if keys.size == 0 or self._keys.size == 0:
            return np.zeros(0, dtype=np.int64)
        left = np.searchsorted(self._keys, keys, side="left")
        right = np.searchsorted(self._keys, keys, side="right")
        counts = right - left
        mine = np.repeat(boxes, counts)
        at = np.repeat(left, counts) + (
            np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
        )
        return self._checked(mine, self._boxes[at])

    def _against_all(self, these: np.ndarray, others: np.ndarray) -> np.ndarray:
        """Pairs of each of ``these`` with each of ``others``, overlap-checked."""
        if these.size == 0 or others.size == 0:
            return np.zeros(0, dtype=np.int64)
        i = np.repeat(these, others.size)
        j = np.tile(others, these.size)
        return self._checked(i, j)

    def _checked(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """Keys of the pairs whose boxes overlap (repeats kept: the caller merges them)."""
        keep = (i != j) & boxes_overlap(self.lows, self.highs, i, j)
        return pair_keys(i[keep], j[keep])
