"""The polling watcher: what counts as a change, and the debounce, on a simulated clock.

Most tests turn ``trust_mtime`` off so that only the simulated clock decides; the tests
of the file-age shortcut and of slow paths say so in their names.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from engine.resources.watcher import PollingWatcher, signature, written_at

DEBOUNCE = 0.05


@pytest.fixture
def shader(tmp_path: Path) -> Path:
    path = tmp_path / "a.frag"
    path.write_text("void main() {}\n")
    return path


def settle(watcher: PollingWatcher, start: float) -> list[Path]:
    """Poll once now (sees the change) and once after the quiet period (reports it)."""
    assert watcher.poll(start) == []
    return watcher.poll(start + DEBOUNCE)


def test_signature_changes_for_every_way_an_editor_saves(shader: Path, tmp_path: Path) -> None:
    seen = {signature(shader)}
    time.sleep(0.02)  # past one timestamp tick even where the file system's clock is coarse
    shader.write_text("void main() {}\n")  # same size, rewritten in place: times change
    seen.add(signature(shader))
    temp = tmp_path / ".a.frag.swp"
    temp.write_text("void main() {}\n")
    os.replace(temp, shader)  # atomic rename: a new inode
    seen.add(signature(shader))
    shader.unlink()
    assert signature(shader) is None
    assert len(seen) == 3


def test_a_change_is_reported_once_after_the_quiet_period(shader: Path) -> None:
    watcher = PollingWatcher(debounce=DEBOUNCE, trust_mtime=False)
    watcher.watch([shader])
    assert watcher.poll(0.0) == []
    shader.write_text("void main() { }\n")
    assert watcher.poll(1.0) == []  # seen, still inside the quiet period
    assert watcher.pending
    assert watcher.poll(1.0 + DEBOUNCE / 2) == []
    assert watcher.poll(1.0 + DEBOUNCE) == [shader]
    assert not watcher.pending
    assert watcher.poll(2.0) == []  # reported once


def test_writes_in_quick_succession_restart_the_quiet_period(shader: Path) -> None:
    watcher = PollingWatcher(debounce=DEBOUNCE, max_wait=10.0, trust_mtime=False)
    watcher.watch([shader])
    now = 0.0
    for i in range(6):
        shader.write_text(f"// save {i} of a burst, different length {'x' * i}\n")
        assert watcher.poll(now) == []
        now += DEBOUNCE * 0.8
    assert watcher.poll(now + DEBOUNCE) == [shader]


def test_a_file_that_never_stops_changing_is_reported_after_max_wait(shader: Path) -> None:
    watcher = PollingWatcher(debounce=DEBOUNCE, max_wait=0.2, trust_mtime=False)
    watcher.watch([shader])
    reported_at = None
    for step in range(20):
        now = step * 0.02
        shader.write_text("x" * (step + 1))
        if watcher.poll(now):
            reported_at = now
            break
    assert reported_at is not None and 0.2 <= reported_at < 0.25


def test_briefly_missing_file_is_one_change_and_deleted_file_is_reported(
    shader: Path, tmp_path: Path
) -> None:
    watcher = PollingWatcher(debounce=DEBOUNCE, trust_mtime=False)
    watcher.watch([shader])
    shader.unlink()
    assert watcher.poll(0.0) == []
    shader.write_text("void main() { /* back */ }\n")
    assert watcher.poll(0.01) == []
    assert watcher.poll(0.01 + DEBOUNCE) == [shader]
    shader.unlink()
    assert settle(watcher, 1.0) == [shader]
    assert signature(shader) is None


def test_changes_to_several_files_are_batched(tmp_path: Path) -> None:
    files = [tmp_path / f"{name}.png" for name in ("px", "nx", "py")]
    for f in files:
        f.write_bytes(b"0")
    watcher = PollingWatcher(debounce=DEBOUNCE, trust_mtime=False)
    watcher.watch(files)
    files[0].write_bytes(b"11")
    assert watcher.poll(0.0) == []
    files[2].write_bytes(b"22")
    assert watcher.poll(0.03) == []  # a later file restarts the quiet period for all
    assert watcher.poll(0.03 + DEBOUNCE) == sorted([files[0], files[2]])


def test_missing_paths_and_folders_can_be_watched(tmp_path: Path) -> None:
    later = tmp_path / "later.geom"
    watcher = PollingWatcher(debounce=DEBOUNCE, trust_mtime=False)
    watcher.watch([later, tmp_path])
    later.write_text("// a new stage\n")
    assert settle(watcher, 0.0) == sorted([later, tmp_path])


def test_rewatching_keeps_history_and_forgets_dropped_paths(shader: Path, tmp_path: Path) -> None:
    other = tmp_path / "b.frag"
    other.write_text("b")
    watcher = PollingWatcher(debounce=DEBOUNCE, trust_mtime=False)
    watcher.watch([shader, other])
    shader.write_text("changed, and not yet seen")
    watcher.watch([shader])  # still watched: the change is not swallowed by the new baseline
    assert watcher.paths == frozenset({shader})
    other.write_text("b changed")
    assert settle(watcher, 0.0) == [shader]


def test_bad_settings_are_rejected() -> None:
    with pytest.raises(ValueError, match="debounce"):
        PollingWatcher(debounce=0.5, max_wait=0.1)


def test_a_change_already_older_than_the_debounce_is_reported_at_first_sight(
    shader: Path,
) -> None:
    watcher = PollingWatcher(debounce=0.2)
    watcher.watch([shader])
    shader.write_text("void main() { /* fresh */ }\n")
    assert watcher.poll(0.0) == []  # written just now: it may still be being written
    other = PollingWatcher(debounce=0.2)
    other.watch([shader])
    shader.write_text("void main() { /* then left alone */ }\n")
    time.sleep(0.25)  # e.g. a slow frame between the save and the next sweep
    assert other.poll(0.0) == [shader]


def test_a_truncation_that_keeps_the_old_mtime_still_waits_out_the_debounce(
    shader: Path,
) -> None:
    # Seen on Linux 6.18 / ext4: open(path, "w") empties the file and leaves its times as
    # they were at the last save, long ago; that must not count as "quiet for long".
    time.sleep(0.25)
    watcher = PollingWatcher(debounce=0.2)
    watcher.watch([shader])
    before = os.stat(shader)
    shader.write_text("")
    os.utime(shader, ns=(before.st_atime_ns, before.st_mtime_ns))
    assert watcher.poll(0.0) == []
    assert watcher.poll(0.1) == []
    assert watcher.poll(0.2) == [shader]


def test_only_times_that_moved_date_a_write() -> None:
    last_save = (7, 108, 1_000_000_000_000, 1_000_000_000_000)
    mid_truncation = (7, 0, 1_000_000_000_000, 1_000_000_000_000)  # emptied, times not yet
    written = (7, 107, 1_000_050_000_000, 1_000_050_000_000)
    assert written_at(mid_truncation, last_save) is None
    assert written_at(written, last_save) == 1000.05
    assert written_at(None, last_save) is None
    assert written_at(written, None) is None  # created: no earlier time to compare with


def test_slow_paths_are_statted_every_few_sweeps_then_followed_closely(tmp_path: Path) -> None:
    fast, slow = tmp_path / "a.frag", tmp_path / "rock.png"
    fast.write_text("a")
    slow.write_bytes(b"png")
    watcher = PollingWatcher(debounce=DEBOUNCE, trust_mtime=False, slow_every=4)
    watcher.watch([fast], slow=[slow])
    assert watcher.poll(0.0) == []  # sweep 1
    slow.write_bytes(b"png, repainted")
    now = 0.0
    for _ in range(2):  # sweeps 2 and 3 skip the slow path
        now += 0.01
        assert watcher.poll(now) == []
        assert not watcher.pending
    now += 0.01
    assert watcher.poll(now) == [] and watcher.pending  # sweep 4 sees it
    slow.write_bytes(b"png, repainted again")
    now += 0.01
    watcher.poll(now)  # sweep 5: followed although it is not a slow turn
    assert watcher.poll(now + DEBOUNCE / 2) == []  # the second write restarted the quiet
    assert watcher.poll(now + DEBOUNCE + 0.001) == [slow]
