"""Where things are in a scene file's text: nesting depth before parsing, lines after.

Both jobs read the text once, in linear time. The depth scan runs before ``tomllib``,
whose recursive descent raises ``RecursionError`` on a few thousand nested brackets;
the line index answers "which line sets this key" with a dictionary look-up and a
bisection, so a file with 20,000 problems costs no more than 20,000 look-ups.
"""

from __future__ import annotations

import re
from bisect import bisect_left, bisect_right
from collections.abc import Iterator
from typing import Any

# Arrays and inline tables nested deeper than this are refused. The scene format's
# deepest value (a texture matrix inside a material inside an inline entity) nests 5.
MAX_DEPTH = 32

_TOKEN = re.compile(r"\"\"\"|'''|[\"'#\[\]{}\n]")
# Unrolled ("normal* (special normal*)*"), not "(?:a|b)*": sre keeps a backtracking frame
# for each repeat of an alternation, ~130 bytes a character of a 15 MB description.
_BASIC = re.compile(r'[^"\\\n]*(?:\\.[^"\\\n]*)*"')
_BASIC_MULTI = re.compile(r'[^"\\]*(?:(?:\\.|"(?!""))[^"\\]*)*"""', re.S)
_LITERAL = re.compile(r"[^'\n]*'")

_ENTITY_HEADER = re.compile(r"^\s*\[\[\s*entities\s*\]\]")
# A key as it appears before "=", "]" or "." (bare, "basic" or 'literal'); the character
# before it is a separator, so "fov" never matches inside "u_fov".
_KEY = re.compile(r"(?<![^\s{,.\[])(?:\"([^\"\n]*)\"|'([^'\n]*)'|([A-Za-z0-9_-]+))\s*(?:=|\]|\.)")
_NAME = re.compile(r"\bname\s*=\s*(?:\"([^\"\n]*)\"|'([^'\n]*)')")
_PREFAB = re.compile(r"^\s*\[\s*prefabs\.(?:\"([^\"\n]*)\"|'([^'\n]*)'|([A-Za-z0-9_-]+))[\s\].]")


def too_deep(text: str, limit: int = MAX_DEPTH) -> int | None:
    """The line where brackets first nest deeper than ``limit``, or None.

    Strings and comments are skipped, so a ``[`` inside a description never counts.
    Unterminated strings end at the line's end; the parser reports them properly.
    """
    depth = 0
    for token, line, _start, _end in _tokens(text):
        if token in "[{":
            depth += 1
            if depth > limit:
                return line
        elif token in "]}":
            depth = max(0, depth - 1)
    return None


def long_string(text: str, limit: int) -> tuple[int, int, str] | None:
    """The first string longer than ``limit`` characters: its line, length and key.

    Found from the text before ``tomllib`` reads it, whose string parsing costs about
    two seconds and the string's size several times over for 15 MB (the length counts
    the quotes' contents as written, escapes included).
    """
    for token, line, start, end in _tokens(text):
        if token[0] in "\"'" and end - start - 2 * len(token) > limit:
            before = text[text.rfind("\n", 0, start) + 1 : start]
            keys = re.findall(r"([A-Za-z0-9_-]+)\s*=\s*$", before[-200:])
            return line, end - start - 2 * len(token), keys[-1] if keys else ""
    return None


def _tokens(text: str) -> Iterator[tuple[str, int, int, int]]:
    """Brackets and strings outside comments: ``(token, line, start, end)`` each, in one
    linear pass (a string's token is its opening quote; ``start`` is where that opens)."""
    line = 1
    pos = 0
    while True:
        match = _TOKEN.search(text, pos)
        if match is None:
            return
        token = match.group()
        pos = match.end()
        if token == "\n":
            line += 1
        elif token == "#":
            end = text.find("\n", pos)
            pos = len(text) if end < 0 else end
        elif token in "[]{}":
            yield token, line, match.start(), pos
        else:
            pattern = {'"': _BASIC, "'": _LITERAL, '"""': _BASIC_MULTI}.get(token)
            found: re.Match[str] | int | None
            if pattern is not None:
                found = pattern.match(text, pos)
            else:  # ''' literal multi-line: no escapes
                end = text.find("'''", pos)
                found = None if end < 0 else end + 3
            end = _end_of(found, text, pos)
            yield token, line, match.start(), end
            line += text.count("\n", pos, end)
            pos = end


def _end_of(found: re.Match[str] | int | None, text: str, pos: int) -> int:
    if isinstance(found, int):
        return found
    if found is not None:
        return found.end()
    newline = text.find("\n", pos)
    return len(text) if newline < 0 else newline


def document_depth(document: Any) -> int:
    """How deep tables and arrays nest in a parsed document (dotted keys count too)."""
    deepest = 0
    stack: list[tuple[Any, int]] = [(document, 0)]
    while stack:
        node, depth = stack.pop()
        if isinstance(node, dict):
            children: Any = node.values()
        elif isinstance(node, list):
            children = node
        else:
            continue
        deepest = max(deepest, depth)
        stack.extend((child, depth + 1) for child in children)
    return deepest


def _group(match: re.Match[str]) -> str:
    return next(g for g in match.groups() if g is not None)


class LineIndex:
    """Line numbers (1-based) of keys, entity headers, entity names and prefab headers.

    Built on first use from one pass over the lines; every look-up after that is a
    dictionary access and a bisection.
    """

    def __init__(self, text: str) -> None:
        self.lines = text.splitlines()
        self._headers: list[int] | None = None
        self._keys: dict[str, list[int]] | None = None
        self._names: dict[str, int] | None = None
        self._prefabs: dict[str, int] | None = None

    def text(self, line: int) -> str:
        return self.lines[line - 1] if 1 <= line <= len(self.lines) else ""

    @property
    def entity_headers(self) -> list[int]:
        if self._headers is None:
            self._headers = [
                i + 1 for i, text in enumerate(self.lines) if _ENTITY_HEADER.match(text)
            ]
        return self._headers

    def entity_line(self, index: int | None, name: str | None) -> int | None:
        """The ``[[entities]]`` header of entity ``index``, else the line naming ``name``."""
        headers = self.entity_headers
        if index is not None and 0 <= index < len(headers):
            return headers[index]
        if name is not None:
            if self._names is None:
                self._names = {}
                for i, text in enumerate(self.lines):
                    for match in _NAME.finditer(text):
                        self._names.setdefault(_group(match), i + 1)
            return self._names.get(name)
        return None

    def key_line(self, key: str, start: int | None = None) -> int | None:
        """The first line setting ``key``: from ``start`` up to the next entity header
        when ``start`` is given, else anywhere. None (or ``start``) when there is none."""
        if self._keys is None:
            self._keys = {}
            for i, text in enumerate(self.lines):
                for match in _KEY.finditer(text):
                    self._keys.setdefault(_group(match), []).append(i + 1)
        found = self._keys.get(key, [])
        if start is None:
            return found[0] if found else None
        headers = self.entity_headers
        after = bisect_right(headers, start)
        stop = headers[after] if after < len(headers) else len(self.lines) + 1
        at = bisect_left(found, start)
        if at < len(found) and found[at] < stop:
            return found[at]
        return start

    def prefab_line(self, name: str) -> int | None:
        """The ``[prefabs.NAME]`` header (or a sub-table of it), else a key named ``name``."""
        if self._prefabs is None:
            self._prefabs = {}
            for i, text in enumerate(self.lines):
                match = _PREFAB.match(text)
                if match:
                    self._prefabs.setdefault(_group(match), i + 1)
        line = self._prefabs.get(name)
        return line if line is not None else self.key_line(name)
