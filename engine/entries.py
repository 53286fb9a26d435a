"""Load one entry-point group an entry at a time, keeping the broken entries aside.

Passes, components and systems all come from entry points (the engine's own included).
One broken plugin (an import error, an entry point naming the wrong thing) must cost only
the scenes that use it, so each entry is loaded and checked on its own, and a failure is
kept as a :class:`BrokenEntry` saying which plugin, which entry and why.

A name is the engine's before it is any plugin's: a plugin that registers ``skybox`` (or a
built-in table) cannot set the engine's own aside, whatever order the entry points come
in; its entry is set aside instead, and the rest of that plugin is still used.
"""

from __future__ import annotations

import signal
from collections.abc import Callable, Collection, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from importlib.metadata import EntryPoint, entry_points
from types import FrameType
from typing import Any, TypeVar

T = TypeVar("T")

ENGINE = "tarn-engine"  # the engine's own distribution: its entries are the built-ins


@dataclass(frozen=True)
class BrokenEntry:
    """An entry point that could not be used: which plugin, which entry, and why."""

    group: str
    name: str
    value: str
    plugin: str  # the distribution's name ("tarn-buoys"), or "?" when it has none
    reason: str
    cause: bool = True  # False: it loaded, but is set aside with its broken plugin
    shadowed: bool = False  # its name was taken (by the engine): only this entry is unused

    def message(self) -> str:
        return f"plugin {self.plugin} ({self.group}: {self.name} = {self.value}) {self.reason}"


def plugin_name(ep: EntryPoint) -> str:
    """The distribution that registered ``ep`` (what a person installed), if known."""
    dist = getattr(ep, "dist", None)
    return getattr(dist, "name", None) or "?"


def failure(exc: BaseException) -> str:
    """``failed to load: KindOfError: its first line``."""
    first = str(exc).splitlines()[0] if str(exc) else ""
    return f"failed to load: {type(exc).__name__}" + (f": {first}" if first else "")


def is_engine_entry(ep: EntryPoint) -> bool:
    """An entry of the engine's own (its modules live in the ``engine`` package)."""
    return ep.module == "engine" or ep.module.startswith("engine.")


def entry_owner(group: str, name: str, target: object) -> str | None:
    """The plugin whose entry ``name`` of ``group`` loads ``target``; None if no entry
    does (a class made in code). Looked up when something goes wrong, not kept."""
    value = f"{getattr(target, '__module__', '?')}:{getattr(target, '__qualname__', '?')}"
    for ep in entry_points(group=group, name=name):
        if ep.value == value:
            return ENGINE if is_engine_entry(ep) else plugin_name(ep)
    return None


def load_group(
    group: str, accept: Callable[[EntryPoint, Any], T], reserved: Collection[str] = ()
) -> tuple[dict[str, T], dict[str, str], list[BrokenEntry]]:
    """Every entry of ``group`` that loads and that ``accept`` takes, by name.

    ``accept(ep, loaded)`` returns what to keep or raises (anything: a plugin's bug is
    still only that plugin's, and so is a ``SystemExit`` or ``KeyboardInterrupt`` its
    import raises, though not a real Ctrl-C). Returns the kept entries, the plugin
    (distribution) name of each, and the broken ones. A name the engine has (its own
    entry, or one of ``reserved``: names it has without entry points) keeps the
    engine's; otherwise the plugin named first keeps it. An entry whose name is taken is
    set aside unloaded (``shadowed``), the rest of its plugin still used.
    """
    entries = list(entry_points(group=group))
    winners = _winners(entries, reserved)
    found: dict[str, T] = {}
    owners: dict[str, str] = {}
    values: dict[str, str] = {}
    broken: list[BrokenEntry] = []
    with _noting_interrupts() as interrupted:
        for ep in entries:
            plugin = ENGINE if is_engine_entry(ep) else plugin_name(ep)
            if ep.value == values.get(ep.name) and plugin == owners.get(ep.name):
                continue  # the same entry seen twice on the path (an editable install)
            owner = winners[ep.name]
            if owner != plugin or ep.name in values:
                broken.append(_taken(group, ep, plugin, owner))
                continue
            values[ep.name] = ep.value
            owners[ep.name] = plugin
            try:
                found[ep.name] = accept(ep, _load(ep, interrupted))
            except Exception as exc:
                broken.append(BrokenEntry(group, ep.name, ep.value, plugin, failure(exc)))
    return found, {name: owners[name] for name in found}, broken


def _winners(entries: list[EntryPoint], reserved: Collection[str]) -> dict[str, str]:
    """Whose entry each name is: the engine's where it has one (or the name is
    ``reserved``), else the plugin whose name sorts first, so that which of two plugins
    keeps a name does not hang on the order folders list their files in."""
    winners = dict.fromkeys(reserved, ENGINE)
    for ep in entries:
        plugin = ENGINE if is_engine_entry(ep) else plugin_name(ep)
        held = winners.get(ep.name)
        if held is None or (held != ENGINE and (plugin == ENGINE or plugin < held)):
            winners[ep.name] = plugin
    return winners


class PluginBailed(Exception):
    """A plugin raised SystemExit or KeyboardInterrupt while it was imported."""


def _load(ep: EntryPoint, interrupted: list[int]) -> Any:
    """Import the entry; a plugin that exits or stops at import is a broken plugin, not
    the end of the game (``sys.exit(0)`` there ended ``render`` with no picture)."""
    try:
        return ep.load()
    except KeyboardInterrupt:
        if interrupted:  # the player's Ctrl-C, arriving during the import: honour it
            raise
        raise PluginBailed("its import raised KeyboardInterrupt") from None
    except SystemExit as exc:
        code = "" if exc.code is None else f"({exc.code!r})"
        raise PluginBailed(f"its import called sys.exit{code or '()'}") from None


@contextmanager
def _noting_interrupts() -> Iterator[list[int]]:
    """Note a real SIGINT while entries load, so a plugin's own ``raise KeyboardInterrupt``
    can be told from the player's Ctrl-C. The handler that was in place still runs."""
    received: list[int] = []
    previous = signal.getsignal(signal.SIGINT)
    if previous is None:  # a handler not set from Python: it cannot be put back
        yield [signal.SIGINT]  # so any KeyboardInterrupt is taken as real
        return

    def note(signum: int, frame: FrameType | None) -> None:
        received.append(signum)
        if callable(previous):
            previous(signum, frame)
        elif previous == signal.SIG_DFL:
            raise KeyboardInterrupt

    try:
        signal.signal(signal.SIGINT, note)
    except ValueError:  # not the main thread: no signal arrives here anyway
        yield [signal.SIGINT]  # so any KeyboardInterrupt is taken as real
        return
    try:
        yield received
    finally:
        signal.signal(signal.SIGINT, previous)


def _taken(group: str, ep: EntryPoint, plugin: str, owner: str) -> BrokenEntry:
    """A plugin's entry whose name ``owner`` has: set aside, the owner's kept."""
    whose = "the engine's own" if owner == ENGINE else f"{owner}'s"
    reason = (
        f"registers {ep.name!r}, which {owner} already registers: {whose} is kept and this "
        "entry is not used (give it another name)"
    )
    return BrokenEntry(group, ep.name, ep.value, plugin, reason, cause=False, shadowed=True)
