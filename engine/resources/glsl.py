"""GLSL preprocessing: ``#include`` resolution, the files a program depends on, and the
mapping from a driver's log lines back to ``file:line`` in the file a person edited.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from engine.errors import InputError, ResourceError, ShaderError
from engine.resources.finder import inside, relative_path
from engine.resources.input_policy import InputLimits, read_checked

_INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"\s*(//.*)?$')
_INCLUDE_ANY = re.compile(r"^\s*#\s*include\b")
# How deep includes may nest. Real shaders nest two or three deep; a chain thousands deep
# would otherwise end in Python's RecursionError, which names no file.
MAX_INCLUDE_DEPTH = 32

# Driver log formats: Mesa "0:12(3): error: ...", NVIDIA "0(12) : error C0000: ...",
# AMD / Intel / ANGLE "ERROR: 0:12: ...".
_LOG_PATTERNS = (
    re.compile(r"^\s*(?P<src>\d+):(?P<line>\d+)\((?P<col>\d+)\):\s*(?P<msg>.*)$"),
    re.compile(r"^\s*(?P<src>\d+)\((?P<line>\d+)\)\s*:\s*(?P<msg>.*)$"),
    re.compile(r"^\s*(?:ERROR|WARNING):\s*(?P<src>\d+):(?P<line>\d+):\s*(?P<msg>.*)$"),
)


@dataclass
class ShaderSource:
    """Preprocessed text plus, for each of its lines, the file and line it came from."""

    text: str
    origins: list[tuple[Path, int]] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)

    def origin(self, line: int) -> tuple[Path, int]:
        """Map a 1-based line of :attr:`text` to ``(file, line)``."""
        if 1 <= line <= len(self.origins):
            return self.origins[line - 1]
        return (self.files[0], line) if self.files else (Path("?"), line)


def preprocess(
    path: Path, include_roots: Sequence[Path], limits: InputLimits | None = None
) -> ShaderSource:
    """Inline every ``#include "x.glsl"``; each file is included once (like pragma once).

    Includes resolve relative to the including file first, then to each root in turn, and
    only ever to a file inside the roots: the rules of scene asset paths (no absolute path,
    no ``..``, no symlink that leads outside). Each file is read under the input policy.
    """
    out = ShaderSource(text="")
    lines: list[str] = []
    roots = [Path(r).resolve() for r in include_roots]
    try:
        _expand(Path(path), roots, lines, out, stack=[], seen=set(), limits=limits)
    except ShaderError as exc:
        exc.files = [*out.files]  # read so far: where the fix will be made
        raise
    out.text = "\n".join(lines) + "\n"
    return out


def _read(path: Path, included_from: tuple[Path, int] | None, limits: InputLimits | None) -> str:
    where = f"{included_from[0]}:{included_from[1]}: " if included_from else ""
    try:
        data = read_checked(path, "shader", limits)
    except InputError as exc:
        if exc.reason == "file not found":
            raise ShaderError(f"{where}shader file {path} not found") from None
        raise ShaderError(f"{where}{path}: cannot read shader source ({exc.reason})") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise ShaderError(
            f"{path}:{line}: shader source is not UTF-8 text (byte 0x{data[exc.start]:02x})",
            [(str(path), line)],
        ) from None


def _expand(
    path: Path,
    roots: list[Path],
    lines: list[str],
    out: ShaderSource,
    stack: list[Path],
    seen: set[Path],
    included_from: tuple[Path, int] | None = None,
    limits: InputLimits | None = None,
) -> None:
    resolved = path.resolve()
    if resolved in stack:
        chain = " -> ".join(str(p) for p in [*stack, resolved])
        where = f"{included_from[0]}:{included_from[1]}: " if included_from else ""
        raise ShaderError(f"{where}include cycle: {chain}", [(str(resolved), 0)])
    if resolved in seen:
        return
    if len(stack) >= MAX_INCLUDE_DEPTH:
        raise _too_deep([*stack, resolved], included_from)
    seen.add(resolved)
    out.files.append(resolved)
    text = _read(resolved, included_from, limits)
    stack.append(resolved)
    for number, line in enumerate(text.splitlines(), start=1):
        match = _INCLUDE.match(line)
        if match:
            target = _find_include(match.group(1), resolved, roots, number)
            _expand(target, roots, lines, out, stack, seen, (resolved, number), limits)
            continue
        if _INCLUDE_ANY.match(line):
            raise ShaderError(
                f'{resolved}:{number}: malformed #include, expected #include "file.glsl"',
                [(str(resolved), number)],
            )
        lines.append(line)
        out.origins.append((resolved, number))
    stack.pop()


def _too_deep(chain: list[Path], included_from: tuple[Path, int] | None) -> ShaderError:
    """The error for an include chain past MAX_INCLUDE_DEPTH, naming where it runs."""
    names = [str(p) for p in chain]
    if len(names) > 8:  # the ends say where it starts and where it went wrong
        names = [*names[:3], f"... ({len(names) - 6} more)", *names[-3:]]
    where = f"{included_from[0]}:{included_from[1]}: " if included_from else ""
    line = included_from or (chain[-1], 0)
    return ShaderError(
        f"{where}#include nested deeper than {MAX_INCLUDE_DEPTH} files: " + " -> ".join(names),
        [(str(line[0]), line[1])],
    )


def _find_include(name: str, including: Path, roots: list[Path], line: int) -> Path:
    """The file ``#include "name"`` means: beside the including file, then in each root.

    Whatever is found must lie inside the shader roots once symlinks are resolved; a name
    that is absolute or climbs with ``..`` is refused before the disk is touched.
    """
    where = [(str(including), line)]
    try:
        relative = relative_path(name, "#include path", "shader roots")
    except ResourceError as exc:
        raise ShaderError(f"{including}:{line}: {exc}", where) from None
    candidates = [including.parent / relative] + [root / relative for root in roots]
    for candidate in candidates:
        if not candidate.exists():  # a FIFO or folder is found, then refused by the policy
            continue
        if not inside(candidate, roots):
            searched = ", ".join(str(r) for r in roots)
            raise ShaderError(
                f'{including}:{line}: #include "{name}" resolves to {candidate.resolve()}, '
                f"outside the shader roots ({searched})",
                where,
            )
        return candidate
    searched = ", ".join(dict.fromkeys(str(c.parent) for c in candidates))  # each folder once
    raise ShaderError(
        f'{including}:{line}: #include "{name}" not found; searched: {searched}', where
    )


def map_log(log: str, source: ShaderSource) -> tuple[str, list[tuple[str, int]]]:
    """Rewrite a driver's compile log so each message starts with ``file:line:``."""
    messages: list[str] = []
    locations: list[tuple[str, int]] = []
    for raw in log.splitlines():
        raw = raw.strip()
        if not raw:
            continue
        for pattern in _LOG_PATTERNS:
            match = pattern.match(raw)
            if match:
                file, line = source.origin(int(match.group("line")))
                messages.append(f"{file}:{line}: {match.group('msg').strip()}")
                locations.append((str(file), line))
                break
        else:
            messages.append(raw)
    if not locations and source.files:
        messages = [f"{source.files[0]}: {m}" for m in messages] or [f"{source.files[0]}: error"]
        locations.append((str(source.files[0]), 0))
    return "\n".join(messages), locations
