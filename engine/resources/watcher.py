"""Notice changed files by polling ``os.stat`` between frames, with a quiet-period debounce.

Why polling and not a watcher thread (``watchfiles``/inotify): a game watches a few dozen
files, and a sweep of ``os.stat`` over them costs tens of microseconds, a fraction of a
percent of a core at the frame rate (``tools/bench_reload.py`` measures it). The sweep runs
on the main thread between frames, so nothing crosses threads, GL calls stay on the thread
that owns the context, and tests drive it with their own clock. It watches exactly the
files a program was built from, so an editor's swap and backup files next to them cost
nothing, and a path that does not exist yet (a new ``.geom`` stage, a missing include) is
watched the same way as one that does. A thread would not make reloads faster: every
watcher must wait out the quiet period, and the swap has to wait for a frame boundary.

A *signature* is ``(inode, size, mtime_ns, ctime_ns)``, or ``None`` for a missing file, so an
atomic save by rename (new inode), a truncate-then-write (size and times), a ``touch`` and a
delete are all changes. (On a file system with coarse timestamps, two saves of the same
size within one clock tick look like one.) Changes are reported once every changed path has
been quiet for ``debounce`` seconds (an editor's several writes of one save, or a "save
all", become one report), or once ``max_wait`` has passed since the first of them, so a
file that never stops changing still gets through.

The quiet period counts from the file's own modification time when ``trust_mtime`` is on
(the default) and that time moved: a save first seen after a slow frame, already older
than the debounce, is reported at once instead of one frame later. (A change whose times
did not move, such as a file seen mid-truncation, or a deletion, waits out the debounce
from when it was seen: see :func:`written_at`.) Tests that
drive the watcher on a simulated clock turn it off. Paths watched as *slow* (textures,
stages that do not exist) are statted on every ``slow_every``-th sweep only: they are
most of the paths, so this cuts most of the idle cost.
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
DEFAULT_SLOW_EVERY = 4


def signature(path: Path | str) -> Signature:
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


def written_at(sig: Signature, before: Signature) -> float | None:
    """When ``sig``'s content was written (wall-clock seconds), if its times can say; else None.

    Only a signature whose mtime moved since ``before`` dates a write. A ``stat`` that lands
    inside another process's ``open(path, "w")`` can see the file already empty but its
    times not yet updated (seen on Linux 6.18, ext4): the old, long-past times of the last
    save, which must not make a half-done save look quiet for long.
    """
    if sig is None or before is None or sig[2] == before[2]:
        return None
    return max(sig[2], sig[3]) / 1e9


class PollingWatcher:
    """Watch a set of paths (files or folders); :meth:`poll` returns the settled changes."""

    def __init__(
        self,
        debounce: float = DEFAULT_DEBOUNCE,
        max_wait: float = DEFAULT_MAX_WAIT,
        clock: Callable[[], float] = time.monotonic,
        trust_mtime: bool = True,
        slow_every: int = DEFAULT_SLOW_EVERY,
    ) -> None:
        if debounce < 0 or max_wait < debounce:
            raise ValueError(
                f"need 0 <= debounce <= max_wait, got debounce={debounce}, max_wait={max_wait}"
            )
        if slow_every < 1:
            raise ValueError(f"slow_every must be at least 1, got {slow_every}")
        self.debounce = debounce
        self.max_wait = max_wait
        self.trust_mtime = trust_mtime
        self.slow_every = slow_every
        self._clock = clock
        self._known: dict[Path, Signature] = {}
        self._slow: set[Path] = set()
        self._fast_sweep: list[tuple[Path, str]] = []
        self._slow_sweep: list[tuple[Path, str]] = []
        self._pending: dict[Path, _Pending] = {}
        self._sweeps = 0

    @property
    def paths(self) -> frozenset[Path]:
        return frozenset(self._known)

    @property
    def pending(self) -> bool:
        """True while a change has been seen but not yet reported (the quiet period)."""
        return bool(self._pending)

    @property
    def sweeps(self) -> int:
        """How many times :meth:`poll` has statted the files (for benchmarks)."""
        return self._sweeps

    def watch(self, paths: Iterable[Path], slow: Iterable[Path] = ()) -> None:
        """Make ``paths`` (statted every sweep) and ``slow`` the watched set.

        Paths already watched keep their history; a newly watched path's current state is
        its baseline: only later changes count. A path in both sets is fast.
        """
        fast = {Path(p) for p in paths}
        slow_set = {Path(p) for p in slow} - fast
        wanted = fast | slow_set
        for path in list(self._known):
            if path not in wanted:
                del self._known[path]
                self._pending.pop(path, None)
        for path in wanted:
            if path not in self._known:
                self._known[path] = signature(path)
        self._slow = slow_set
        self._fast_sweep = [(p, os.fspath(p)) for p in sorted(fast)]
        self._slow_sweep = [(p, os.fspath(p)) for p in sorted(slow_set)]

    def poll(self, now: float | None = None) -> list[Path]:
        """Stat the watched paths; return those whose change has settled, in sorted order."""
        now = self._clock() if now is None else now
        self._sweeps += 1
        self._sweep(self._fast_sweep, now)
        if self._sweeps % self.slow_every == 0:
            self._sweep(self._slow_sweep, now)
        else:
            # A slow path already changing is followed every sweep until it settles.
            self._sweep([(p, os.fspath(p)) for p in self._pending if p in self._slow], now)
        if not self._pending:
            return []
        oldest = min(p.first_seen for p in self._pending.values())
        if not self._quiet(now) and now - oldest < self.max_wait:
            return []
        settled: list[Path] = []
        for path, pending in self._pending.items():
            if pending.latest != self._known[path]:  # not changed and changed back
                settled.append(path)
            self._known[path] = pending.latest
        self._pending.clear()
        return sorted(settled)

    def _sweep(self, entries: list[tuple[Path, str]], now: float) -> None:
        for path, name in entries:
            current = signature(name)
            pending = self._pending.get(path)
            if pending is None:
                if current != self._known[path]:
                    self._pending[path] = _Pending(current, now, now)
            elif current != pending.latest:
                # Still being written: restart the quiet period.
                pending.latest = current
                pending.last_seen = now

    def _quiet(self, now: float) -> bool:
        """Has every pending path gone ``debounce`` seconds without a change?"""
        wall = time.time()
        for path, pending in self._pending.items():
            if now - pending.last_seen >= self.debounce:
                continue
            modified = written_at(pending.latest, self._known[path]) if self.trust_mtime else None
            if modified is not None and wall - modified >= self.debounce:
                continue
            return False
        return True
