"""Typed events between systems: sent this frame, read once by each reader.

An event sent in frame N can be read by any system later in frame N and by every system
in frame N+1, then it is gone, so a reader that runs before the sender still sees it, and
no reader sees it twice (each keeps its own cursor, as Bevy's ``EventReader`` does).
"""

from __future__ import annotations

from collections.abc import Hashable
from typing import Any, TypeVar

E = TypeVar("E")


class Events:
    """The frame's event queue; :meth:`next_frame` ages it."""

    def __init__(self) -> None:
        self._events: list[tuple[int, int, Any]] = []  # (sequence, frame, event)
        self._sequence = 0
        self._frame = 0
        self._cursors: dict[tuple[Hashable, type], int] = {}

    def send(self, event: Any) -> None:
        """Queue ``event`` (any object; its type is what readers ask for)."""
        self._sequence += 1
        self._events.append((self._sequence, self._frame, event))

    def read(self, event_type: type[E], reader: Hashable = None) -> list[E]:
        """Events of ``event_type`` (subclasses too) this reader has not read yet."""
        key = (reader, event_type)
        cursor = self._cursors.get(key, 0)
        found = [e for seq, _f, e in self._events if seq > cursor and isinstance(e, event_type)]
        self._cursors[key] = self._sequence
        return found

    def peek(self, event_type: type[E]) -> list[E]:
        """Every live event of ``event_type``, read or not, moving no cursor."""
        return [e for _s, _f, e in self._events if isinstance(e, event_type)]

    def next_frame(self) -> None:
        """Drop the events sent before the frame that just ended."""
        self._frame += 1
        self._events = [item for item in self._events if item[1] >= self._frame - 1]

    def clear(self) -> None:
        self._events.clear()
        self._cursors.clear()
