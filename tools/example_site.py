"""Make an example plugin importable, entry points and all, without pip: a temporary
site folder holding a ``.dist-info`` (what ``importlib.metadata`` reads) beside the
example's own folder on the path. For tools that play the examples (benchmarks, the
README's pictures); the tests have the same in ``tests/support/plugin_site.py``."""

from __future__ import annotations

import os
import tomllib
from pathlib import Path


def declare(example: Path, site: Path) -> list[str]:
    """Write ``example``'s entry points into ``site``; the folders to put on the path."""
    project = tomllib.loads((example / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    name, version = project["name"], project.get("version", "0.1.0")
    info = site / f"{name.replace('-', '_')}-{version}.dist-info"
    info.mkdir(parents=True, exist_ok=True)
    (info / "METADATA").write_text(
        f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n", encoding="utf-8"
    )
    lines: list[str] = []
    for group, entries in project.get("entry-points", {}).items():
        lines += [f"[{group}]", *(f"{k} = {v}" for k, v in entries.items()), ""]
    (info / "entry_points.txt").write_text("\n".join(lines), encoding="utf-8")
    return [str(site), str(example)]


def child_env(example: Path, site: Path, repo: Path) -> dict[str, str]:
    """The environment of a child ``python -m game`` that sees the example installed."""
    paths = [*declare(example, site), str(repo)]
    return dict(os.environ, PYTHONPATH=os.pathsep.join(paths))
