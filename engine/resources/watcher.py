"""Notice changed files by polling ``os.stat`` between frames, with a quiet-period debounce.

Why polling and not a watcher thread (``watchfiles``/inotify): a game watches a few dozen
files and one ``os.stat`` costs about a microsecond, so a sweep at the frame rate costs a
few hundredths of a percent of a core (``tools/bench_reload.py`` measures it). The sweep
runs on the main thread between frames, so nothing crosses threads, GL calls stay on the
thread that owns the context, and tests drive it with their own clock. It watches exactly
the files a program was built from, so an editor's swap and backup files next to them
cost nothing, and a path that does not exist yet (a new ``.geom`` stage, a missing include)
is watched the same way as one that does. The latency a thread would save is the sweep
interval (10 ms), small beside the debounce every watcher needs anyway.

A *signature* is ``(inode, size, mtime_ns, ctime_ns)``, or ``None`` for a missing file, so an
atomic save by rename (new inode), a truncate-then-write (size and times), a ``touch`` and a
delete are all changes. (On a file system with coarse timestamps, two saves of the same
size within one clock tick look like one.) Changes are reported once every changed path
has been quiet for ``debounce`` seconds (an editor's several writes of one save, or a "save
all", become one report), or once ``max_wait`` has passed since the first of them, so a
file that never stops changing still gets through.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

Signature = tuple[int, int, int, int] | None

DEFAULT_DEBOUNCE = 0.05
DEFAULT_MAX_WAIT = 0.5


def signature(path: Path) -> Signature:
    """What identifies this version of ``path``; ``None`` when it does not exist."""
    try:
        st = os.stat(path)
    except OSError:  # missing, a parent replaced by a file, permission: all "not there now"
        return None
    return (st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)


@dataclass
class _Pending:
    latest: Signature
    first_seen: float
    last_seen: float


class PollingWatcher:
    """Watch a set of paths (files or folders); :meth:`poll` returns the settled changes."""

    def __init__(
        self,
        debounce: float = DEFAULT_DEBOUNCE,
        max_wait: float = DEFAULT_MAX_WAIT,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if debounce < 0 or max_wait < debounce:
            raise ValueError(
                f"need 0 <= debounce <= max_wait, got debounce={debounce}, max_wait={max_wait}"
            )
        self.debounce = debounce
        self.max_wait = max_wait
        self._clock = clock
        self._known: dict[Path, Signature] = {}
        self._pending: dict[Path, _Pending] = {}

    @property
    def paths(self) -> frozenset[Path]:
        return frozenset(self._known)

    @property
    def pending(self) -> bool:
        """True while a change has been seen but not yet reported (the quiet period)."""
        return bool(self._pending)

    def watch(self, paths: Iterable[Path]) -> None:
        """Make ``paths`` the watched set; paths already watched keep their history.

        A newly watched path's current state is its baseline: only later changes count.
        """
        wanted = {Path(p) for p in paths}
        for path in list(self._known):
            if path not in wanted:
                del self._known[path]
                self._pending.pop(path, None)
        for path in wanted:
            if path not in self._known:
                self._known[path] = signature(path)

    def poll(self, now: float | None = None) -> list[Path]:
        """Stat every watched path; return those whose change has settled, in sorted order."""
        now = self._clock() if now is None else now
        for path, known in self._known.items():
            current = signature(path)
            pending = self._pending.get(path)
            if pending is None:
                if current != known:
                    self._pending[path] = _Pending(current, now, now)
            elif current != pending.latest:
                # Still being written: restart the quiet period.
                pending.latest = current
                pending.last_seen = now
        if not self._pending:
            return []
        quiet_since = max(p.last_seen for p in self._pending.values())
        oldest = min(p.first_seen for p in self._pending.values())
        if now - quiet_since < self.debounce and now - oldest < self.max_wait:
            return []
        settled: list[Path] = []
        for path, pending in self._pending.items():
            if pending.latest != self._known[path]:  # not changed and changed back
                settled.append(path)
            self._known[path] = pending.latest
        self._pending.clear()
        return sorted(settled)
