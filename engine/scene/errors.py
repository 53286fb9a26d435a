"""Scene problems: where (file, line, entity, field), what was expected, what was found.

A loader collects every problem in a file before it gives up, so an author fixes them all
in one go; they travel in one :class:`SceneLoadError`, a :class:`~engine.errors.SceneError`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from engine.errors import SceneError

MAX_LISTED = 20


@dataclass(frozen=True)
class Problem:
    """One thing wrong in a scene file.

    ``where`` is the owner (``entity 'water'``, ``prefab 'column'``, ``scene``,
    ``resources``); ``field`` the dotted path inside it (``material.uniforms.u_shininess``).
    """

    where: str
    field: str
    expected: str
    found: str
    suggestion: str | None = None
    line: int | None = None
    column: int | None = None
    detail: str = ""

    def text(self) -> str:
        parts = []
        if self.line is not None:
            parts.append(f"line {self.line}" + (f", column {self.column}" if self.column else ""))
        if self.where:
            parts.append(self.where)
        head = ", ".join(parts)
        body = f"{self.field}: " if self.field else ""
        if self.expected:
            body += f"expected {self.expected}, found {self.found}"
            if self.detail:
                body += f" ({self.detail})"
        else:  # a message of its own, such as a TOML syntax error
            body += self.detail
        if self.suggestion:
            body += f"; did you mean {self.suggestion!r}?"
        return f"{head}: {body}" if head else body


class SceneLoadError(SceneError):
    """A scene file could not be loaded; ``problems`` lists every reason found."""

    def __init__(self, source: str | Path, problems: list[Problem]) -> None:
        self.source = str(source)
        self.problems = list(problems)
        first = self.problems[0] if self.problems else None
        self.line = first.line if first else None
        self.column = first.column if first else None
        super().__init__(self._message())

    def _message(self) -> str:
        if len(self.problems) == 1:
            only = self.problems[0]
            prefix = self.source
            if only.line is not None:
                prefix += f":{only.line}" + (f":{only.column}" if only.column else "")
                only = Problem(
                    only.where,
                    only.field,
                    only.expected,
                    only.found,
                    only.suggestion,
                    detail=only.detail,
                )
            return f"{prefix}: {only.text()}"
        lines = [f"{self.source}: {len(self.problems)} problems"]
        lines += [f"  {p.text()}" for p in self.problems[:MAX_LISTED]]
        if len(self.problems) > MAX_LISTED:
            lines.append(f"  ... and {len(self.problems) - MAX_LISTED} more")
        return "\n".join(lines)


class SceneSyntaxError(SceneLoadError):
    """The file is not valid TOML; ``line`` and ``column`` say where the parser stopped."""
