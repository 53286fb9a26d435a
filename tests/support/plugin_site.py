"""Install a plugin into a temporary site without pip: its package and a .dist-info.

``importlib.metadata`` finds entry points in any ``NAME-VERSION.dist-info`` folder on
``sys.path`` holding a ``METADATA`` and an ``entry_points.txt``; that is all an installed
package is to the engine's discovery. Tests put such a folder first on the path (or on a
child's ``PYTHONPATH``), so what they install wins over anything installed for real.
"""

from __future__ import annotations

import shutil
import textwrap
import tomllib
import uuid
from collections.abc import Mapping
from pathlib import Path

EntryPoints = Mapping[str, Mapping[str, str]]  # group -> name -> "module:attribute"


def write_dist_info(site: Path, name: str, entry_points: EntryPoints, version: str = "0.1.0"):
    """``site/<name>-<version>.dist-info`` declaring ``entry_points``."""
    folder = site / f"{name.replace('-', '_')}-{version}.dist-info"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "METADATA").write_text(
        f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n", encoding="utf-8"
    )
    lines: list[str] = []
    for group, entries in entry_points.items():
        lines.append(f"[{group}]")
        lines += [f"{entry} = {target}" for entry, target in entries.items()]
        lines.append("")
    (folder / "entry_points.txt").write_text("\n".join(lines), encoding="utf-8")
    return folder


def pyproject_entry_points(pyproject: Path) -> tuple[str, dict[str, dict[str, str]]]:
    """The distribution name and entry points a pyproject.toml declares."""
    project = tomllib.loads(pyproject.read_text(encoding="utf-8"))["project"]
    return project["name"], {g: dict(e) for g, e in project.get("entry-points", {}).items()}


def install_example(example: Path, site: Path) -> Path:
    """Copy an example plugin's package into ``site`` and declare its entry points there.

    Returns the copied package folder (edit it to break the plugin or its shaders).
    """
    name, entry_points = pyproject_entry_points(example / "pyproject.toml")
    package = name.replace("-", "_")
    target = site / package
    shutil.copytree(example / package, target, ignore=shutil.ignore_patterns("__pycache__"))
    write_dist_info(site, name, entry_points)
    return target


# ---- a plugin whose pass raises on every frame -------------------------------------------

EXPLODING_PASS = """
from engine.render.pass_base import RenderPass


class Boom(RenderPass):
    name = "{name}"

    def render(self, frame):
        raise RuntimeError("pass exploded")
"""
EXPLODING_SCENE = """
[scene]
name = "boom"
passes = ["skybox", "{name}"]

[[entities]]
name = "camera"
camera = {{ position = [0.0, 0.0, 6.0] }}

[[entities]]
name = "sky"
skybox = {{ cubemap = "cubemaps/sky" }}
"""


def exploding_pass_plugin(folder: Path, prefix: str = "") -> tuple[str, str, Path]:
    """A plugin with one pass that raises; returns its name, its pass and a scene using it."""
    tag = uuid.uuid4().hex[:8]
    plugin, package, name = f"tarn-boom-{tag}", f"tarn_boom_{tag}", f"boom_{tag}"
    (folder / package).mkdir(parents=True)
    (folder / package / "__init__.py").write_text("")
    source = prefix + textwrap.dedent(EXPLODING_PASS.format(name=name))
    (folder / package / "passes.py").write_text(source)
    write_dist_info(folder, plugin, {"tarn.render_passes": {name: f"{package}.passes:Boom"}})
    scene = folder / "boom.toml"
    scene.write_text(EXPLODING_SCENE.format(name=name))
    return plugin, name, scene
