"""A world's colliders, broad phase and contacts, kept on the world between steps.

:func:`physics_scene` makes one per world (in ``world.__dict__``, never in this module).
Each :meth:`PhysicsScene.step` follows the world: a structural change (colliders or
transforms added or removed, a collider's field assigned) gathers the colliders again;
otherwise only the rows the transform store stamped since the last step are placed
again and handed to the broad phase as movers. The narrow phase then tests the pairs
that involve a mover (pairs of resting colliders keep last step's answer), and the
difference from last step's contacts becomes the events.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from engine.components import Character, Collider, Transform
from engine.physics.broadphase import GridBroadPhase, split_keys
from engine.physics.contacts import pair_contacts
from engine.physics.events import (
    CollisionEnded,
    CollisionStarted,
    CollisionStay,
    TriggerEntered,
    TriggerExited,
    TriggerStayed,
)
from engine.physics.narrow import CONTACT_FIELDS, Contacts
from engine.physics.shapes import ColliderSet, Layers, Shapes, collect, members, place
from engine.queries.geometry import GeometrySource
from engine.queries.raycast import ray_scene
from engine.world import World

_KEY = "_physics_scene"


class _Changes(dict[int, object]):
    """Colliders assigned to since the last step (equal only to itself, as raycasts' is)."""

    def __eq__(self, other: object) -> bool:
        return self is other

    __hash__ = None


@dataclass
class StepContacts:
    """The touching pairs of one step, entities (``a`` < ``b`` by collider row) and how."""

    a: np.ndarray
    b: np.ndarray
    normal: np.ndarray
    depth: np.ndarray
    trigger: np.ndarray  # either member is a trigger
    a_is_trigger: np.ndarray


def physics_scene(world: World) -> PhysicsScene:
    scene = world.__dict__.get(_KEY)
    if scene is None:
        scene = world.__dict__[_KEY] = PhysicsScene(world)
    return scene


class PhysicsScene:
    """Colliders of one world as arrays, their broad phase, and last step's contacts."""

    def __init__(self, world: World) -> None:
        self.world = world
        self.layers = Layers()
        self.colliders = ColliderSet()
        self.broad = GridBroadPhase()
        self.source: GeometrySource | None = None
        self._seen: tuple[object, ...] = ()
        self._tick = -1
        self._changes = _Changes()
        self._watched: dict[int, Collider] = {}
        self.capsules: dict[int, Collider] = {}  # characters' own capsules, by entity
        self._members: list[tuple[int, Collider]] = []  # what was gathered
        self._moved_ever = np.zeros(0, dtype=bool)  # per row: reported in pairs
        self._pairs = np.zeros(0, dtype=np.int64)  # last step's touching pair keys (entities)
        self._resting: tuple[np.ndarray, Contacts] | None = None  # pair keys (rows), answers
        self._stepped = False
        self._pending: list[np.ndarray] = []  # rows refresh() saw move since the last step
        self._unplaced: list[np.ndarray] = []  # rows moved whose shapes are not placed yet
        empty = np.zeros(0, dtype=np.int64)
        self.contacts = StepContacts(
            empty, empty, np.zeros((0, 3)), np.zeros(0), np.zeros(0, bool), np.zeros(0, bool)
        )

    # ---- following the world -------------------------------------------------------------

    def refresh(self, place_shapes: bool = True) -> np.ndarray:
        """Bring the colliders up to date and return the rows that moved or changed since
        the last look (none at the first: the broad phase is built from what is there).
        Their shapes are placed (a controller's questions see them at once) unless
        ``place_shapes`` is False (a caller that needs only the rows and the structure:
        the rigid bodies); either way the next :meth:`step` places what is left and hands
        every row that moved since the last step to the broad phase."""
        moved, _first = self._refresh()
        if moved.size:
            self._pending.append(moved)
        if place_shapes:
            self._place_pending()
        return moved

    def _place_pending(self) -> None:
        """Place the shapes of rows refreshed but not placed yet."""
        unplaced = self._unplaced
        if unplaced:
            place(self.colliders, self.world, np.unique(np.concatenate(unplaced)))
            unplaced.clear()

    def _since_step(self) -> tuple[np.ndarray, bool]:
        """Rows moved or changed since the last step (this look's and the refreshes'
        before it), placed; and whether this look was the scene's first."""
        moved, first = self._refresh()
        self._place_pending()
        if self._pending:
            moved = np.unique(np.concatenate([*self._pending, moved]))
            self._pending = []
        return moved, first

    def _refresh(self) -> tuple[np.ndarray, bool]:
        """The rows that moved or changed since the last look (the shapes of those that
        only moved are not placed yet: see ``_unplaced``), and whether this was the first
        look (then the broad phase is built from every shape, and no row counts as moved)."""
        world = self.world
        store = world.transforms
        store.follow(world.component_list(Transform))
        store.sync()
        seen = (world.component_list(Collider), world.component_list(Character))
        first = not self._seen
        changed = np.zeros(0, dtype=np.int64)
        # esper's lists are new objects after any entity or component came or went.
        if first or any(a is not b for a, b in zip(seen, self._seen, strict=True)) or self._changes:
            self._seen = seen
            refit = set(self._changes)
            self._changes.clear()
            changed = self._gather(first, refit)
            if first:
                self._tick = store.tick
                self._unplaced.clear()
                return np.zeros(0, dtype=np.int64), True
        if store.tick == self._tick:
            return changed, False
        found = self.colliders
        moved = np.flatnonzero((store.versions[found.rows] > self._tick) & found.live)
        self._tick = store.tick
        self._unplaced.append(moved)
        return np.union1d(moved, changed), False

    def _gather(self, first: bool, refit: set[int]) -> np.ndarray:
        """Bring the collider rows to the world's colliders (only new, gone and assigned
        ones are fitted: :func:`~engine.physics.shapes.collect`); return the rows that
        changed, which are reported from now on (unless this is the scene's first look)."""
        source = self.source if self.source is not None else ray_scene(self.world).source
        cache = ray_scene(self.world).cache
        found = self.colliders
        current = members(self.world, self.capsules)
        if current == self._members and not refit:  # something else came or went
            return np.zeros(0, dtype=np.int64)
        self._members = current
        changed = collect(self.world, self.layers, cache, source, found, current, refit)
        self._watch()
        grown = len(found) - len(self._moved_ever)
        if grown > 0:
            self._moved_ever = np.concatenate([self._moved_ever, np.zeros(grown, dtype=bool)])
        self._moved_ever[changed] = not first
        if first:
            self.broad.build(found.lows, found.highs)
            self._resting = None
        return changed

    def _watch(self) -> None:
        """Hear about assignments to every collider gathered, and to no other."""
        current = {id(c): c for c in self.colliders.colliders if c is not None}
        watched = self._watched
        for key in [k for k in watched if k not in current]:
            watchers = watched.pop(key).__dict__.get("_watchers", [])
            if self._changes in watchers:
                watchers.remove(self._changes)
        for key in [k for k in current if k not in watched]:
            watched[key] = current[key]
            watched[key].__dict__.setdefault("_watchers", []).append(self._changes)

    # ---- one step --------------------------------------------------------------------------

    def step(self) -> StepContacts:
        """Find this step's touching pairs (see the module's rules)."""
        moved, _first = self._since_step()
        if moved.size == 0 and self._stepped:
            return self.contacts  # nothing moved: last step's contacts stand
        self._stepped = True
        found = self.colliders
        if len(found) > len(self.broad):  # new rows: empty boxes until they are handed over
            self.broad.grow(len(found) - len(self.broad))
        self._moved_ever[moved] = True
        self._forget_answers(moved[~self.broad.moving[moved]])
        keys = self.broad.update(moved, found.lows[moved], found.highs[moved])
        keys = keys[self._meets(keys)]
        mover = self.broad.moving
        a, b = split_keys(keys)
        live = mover[a] | mover[b]
        contacts = self._resting_contacts(keys[~live])
        tested = self._test(keys[live])
        keys = np.concatenate([contacts[0], tested[0]])
        answers = [contacts[1], tested[1]]
        normal = np.concatenate([x.normal for x in answers])
        depth = np.concatenate([x.depth for x in answers])
        overlap = np.concatenate([x.overlap for x in answers])
        a, b = split_keys(keys)
        keep = overlap & (self._moved_ever[a] | self._moved_ever[b])
        a, b = a[keep], b[keep]
        self.contacts = StepContacts(
            found.entity[a],
            found.entity[b],
            normal[keep],
            depth[keep],
            found.trigger[a] | found.trigger[b],
            found.trigger[a],
        )
        return self.contacts

    def _forget_answers(self, moved: np.ndarray) -> None:
        """Kept answers for pairs of resting colliders are stale once either one moved
        (only rows that start moving can have any: a moving row's pairs are never kept)."""
        if self._resting is None or moved.size == 0:
            return
        keys, answers = self._resting
        a, b = split_keys(keys)
        stale = np.zeros(len(self.colliders), dtype=bool)
        stale[moved] = True
        keep = ~(stale[a] | stale[b])
        self._resting = (keys[keep], answers.take(keep))

    def _meets(self, keys: np.ndarray) -> np.ndarray:
        a, b = split_keys(keys)
        c = self.colliders
        both_triggers = c.trigger[a] & c.trigger[b]
        return ((c.mask[a] & c.layer[b]) != 0) & ((c.mask[b] & c.layer[a]) != 0) & ~both_triggers

    def _resting_contacts(self, keys: np.ndarray) -> tuple[np.ndarray, Contacts]:
        """Answers for pairs of resting colliders: kept from when they were first tested."""
        cached = self._resting
        if cached is not None and np.array_equal(cached[0], keys):
            return cached
        if cached is not None:
            known = np.isin(keys, cached[0], assume_unique=True)
        else:
            known = np.zeros(len(keys), dtype=bool)
        fresh_keys, fresh = self._test(keys[~known])
        if cached is not None and known.any():
            at = np.searchsorted(cached[0], keys[known])
            old = cached[1]
            merged = Contacts.empty(len(keys))
            for name in CONTACT_FIELDS:
                getattr(merged, name)[known] = getattr(old, name)[at]
                getattr(merged, name)[~known] = getattr(fresh, name)
            self._resting = (keys, merged)
        else:
            self._resting = (fresh_keys, fresh)
        return self._resting

    def _test(self, keys: np.ndarray) -> tuple[np.ndarray, Contacts]:
        found = self.colliders
        a, b = split_keys(keys)
        kind = found.world.kind
        swap = kind[a] > kind[b]  # the lower kind first, as pair_contacts asks
        ia, ib = np.where(swap, b, a), np.where(swap, a, b)
        shapes = found.world
        answers = pair_contacts(shapes, ia, shapes, ib, found.geometries, found.lows, found.highs)
        answers.normal[swap] *= -1.0  # from a to b again
        answers.surface[swap] = answers.normal[swap]  # a's own face is not known
        return keys, answers

    # ---- questions a controller asks ---------------------------------------------------------

    def touching(
        self,
        probe: Shapes,
        low: np.ndarray,
        high: np.ndarray,
        layer: int,
        mask: int,
        skip: int | None = None,
        terrain: bool = True,
    ) -> tuple[np.ndarray, Contacts]:
        """Solid colliders a probe shape (one row) overlaps: their rows and the contacts,
        normals from the probe to them; ``terrain`` False leaves out the colliders of
        terrain entities (a character that stands on the ground's surface instead)."""
        found = self.colliders
        rows = _overlapping(found.lows, found.highs, low, high)
        rows = rows[~found.trigger[rows]]
        if not terrain:
            rows = rows[~found.terrain[rows]]
        rows = rows[((found.mask[rows] & layer) != 0) & ((found.layer[rows] & mask) != 0)]
        if skip is not None:
            rows = rows[found.entity[rows] != skip]
        if rows.size == 0:
            return rows, Contacts.empty(0)
        first = np.zeros(rows.size, dtype=np.int64)
        found_contacts = pair_contacts(
            probe, first, found.world, rows, found.geometries, low[None], high[None]
        )
        hit = found_contacts.overlap
        return rows[hit], found_contacts.take(hit)


def _overlapping(
    lows: np.ndarray, highs: np.ndarray, low: np.ndarray, high: np.ndarray
) -> np.ndarray:
    """Rows whose box overlaps one box: a test against all (a few characters a step)."""
    ok = np.ones(len(lows), dtype=bool)
    for axis in range(3):
        ok &= (lows[:, axis] <= high[axis]) & (low[axis] <= highs[:, axis])
    return np.flatnonzero(ok)


Pairs = dict[tuple[int, int], tuple[int, int, bool]]  # (low, high) -> (first, other, trigger)


def contact_events(before: Pairs, now: StepContacts, send: Callable[[Any], None]) -> Pairs:
    """Send the events of the change from last step's pairs to ``now``'s; return ``now``'s
    pairs for the next step."""
    pairs: Pairs = {}
    rows = zip(
        now.a.tolist(),
        now.b.tolist(),
        now.normal,
        now.depth.tolist(),
        now.trigger.tolist(),
        now.a_is_trigger.tolist(),
        strict=True,
    )
    for a, b, normal, depth, trigger, a_is_trigger in rows:
        key = (a, b) if a < b else (b, a)
        was = before.get(key)
        new = was is None or was[2] != trigger  # a pair that became a trigger starts anew
        if trigger:
            first, second = (a, b) if a_is_trigger else (b, a)
            pairs[key] = (first, second, True)
            send(TriggerEntered(first, second) if new else TriggerStayed(first, second))
        else:
            pairs[key] = (a, b, False)
            kind = CollisionStarted if new else CollisionStay
            send(kind(a, b, normal.copy(), depth))
    for key, (first, second, trigger) in before.items():
        now_pair = pairs.get(key)
        if now_pair is None or now_pair[2] != trigger:
            send(TriggerExited(first, second) if trigger else CollisionEnded(first, second))
    return pairs
