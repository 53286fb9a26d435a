"""Benchmark a game against the level it is played on: what systems, HUD and sound cost.

The example game (``examples/tarn-collector``: a marble, twelve crates, a follow camera,
three HUD strings rewritten every frame, a sound at each pick-up, music) is played
headless through the window's own frame loop, beside the demo level alone, in one
process, alternating round by round. A scripted drive (W held, A tapped) runs the same
frames every round. It is played with the crates the scene has (1x), and with 10x and
100x as many (spawned from the prefab by a bench-only system), since a game's cost must
grow with its work, not jump.

Both are seen from one fixed camera (where the game's camera starts, looking over the
crates; the follow rig is taken out of the game's copy), so the picture's own cost is
the same and what differs is the game: its systems, HUD, sounds and its few more
entities drawn. Each frame is timed from one frame's start to the next, with
``ctx.finish()`` at the start of each, so a frame holds its own rendering; *systems* is
the update phase alone (every system, the game's and the engine's, and their commands).

    python tools/bench_game.py [--frames 60] [--rounds 3] [--size 640x360] [--json out.json]

Target (issue 18): the game at 1x costs <= 1.05x the demo level.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import esper

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from engine.app import App, AppOptions  # noqa: E402
from engine.input_script import InputScript, ScriptPlayer  # noqa: E402
from engine.plugins import discover_plugins  # noqa: E402
from engine.world import World  # noqa: E402
from game import paths  # noqa: E402
from game.still import DEFAULT_SCENE  # noqa: E402
from tools.example_site import declare  # noqa: E402

EXAMPLE = ROOT / "examples" / "tarn-collector"
DRIVE = {
    "fps": 60,
    "events": [
        {"at": 0.0, "key": "w"},
        {"at": 0.5, "key": "a", "state": "tap"},
    ],
}
WARM_UP = 5  # frames left out: first compiles, first uploads
CAMERA = (
    "camera = { position = [2056.0, 260.0, 2990.0], pitch = -10.0, fov = 50.0, "
    'controller = "none" }\n'
)


def fixed_view(source: Path, folder: Path) -> Path:
    """A copy of a scene seen from :data:`CAMERA`, without a follow rig, beside the
    original (so its relative paths still resolve)."""
    lines = source.read_text(encoding="utf-8").splitlines(keepends=True)
    kept = [
        CAMERA if line.startswith("camera = ") else line
        for line in lines
        if not line.startswith("follow = ")
    ]
    target = source.parent / f".bench-{source.stem}.toml"
    target.write_text("".join(kept), encoding="utf-8")
    return target


def install_example(site: Path) -> None:
    """Make the example importable with its entry points, without pip."""
    sys.path[:0] = declare(EXAMPLE, site)


class MoreCrates(esper.Processor):
    """Bench only: spawn ``extra`` more crates from the prefab on the first frame."""

    requires = ()

    def __init__(self, extra: int) -> None:
        super().__init__()
        self.extra = extra

    def process(self, ctx) -> None:
        if ctx.frame == 0:
            for i in range(self.extra):
                x = 1500.0 + (i * 37.0) % 1100.0
                z = 2000.0 + (i * 53.0) % 1100.0
                ctx.spawn("crate", name=f"bench-crate-{i}", transform={"position": [x, 200, z]})


def play(scene_path: Path, frames: int, size: tuple[int, int], extra: int) -> dict[str, float]:
    plugins = discover_plugins(warn=False)
    loader = plugins.loader([paths.ASSETS], [paths.SHADERS])
    scene = loader.load(scene_path)
    world = World()
    scene.instantiate(world)
    script = InputScript.parse(DRIVE)
    app = App(
        world,
        scene.finder(),
        [paths.SHADERS],
        AppOptions(
            size=size,
            headless=True,
            max_frames=frames + WARM_UP,
            fixed_dt=script.dt,
            show_help=False,
        ),
        notify=lambda message: None,
        plugins=plugins,
        scene=scene,
        loader=loader,
    )
    starts: list[float] = []

    def clock(a: App) -> None:
        a.ctx.finish()
        starts.append(time.perf_counter())

    app.add_between_frames(clock)
    app.add_between_frames(ScriptPlayer(script, lambda: app.controls))
    if extra:
        world.add_processor(MoreCrates(extra), priority=25_000)
    try:
        app.run()
        systems = [p.systems_ms for p in app.phases][WARM_UP:]
    finally:
        world.delete()
    frame_ms = [(b - a) * 1e3 for a, b in zip(starts, starts[1:], strict=False)][WARM_UP:]
    return {"frame_ms": statistics.median(frame_ms), "systems_ms": statistics.median(systems)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--size", default="640x360")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    size = tuple(int(v) for v in args.size.split("x"))
    assert len(size) == 2
    with tempfile.TemporaryDirectory() as site:
        install_example(Path(site))
        demo = fixed_view(DEFAULT_SCENE, Path(site))
        game = fixed_view(EXAMPLE / "scene.toml", Path(site))
        cases = [("demo level", demo, 0)] + [
            (f"collector {n}x", game, 12 * (n - 1)) for n in (1, 10, 100)
        ]
        results: dict[str, list[dict[str, float]]] = {name: [] for name, _, _ in cases}
        try:
            for _ in range(args.rounds):
                for name, scene, extra in cases:
                    results[name].append(play(scene, args.frames, size, extra))  # type: ignore[arg-type]
        finally:
            demo.unlink()
            game.unlink()
    table = {
        name: {k: statistics.median(r[k] for r in runs) for k in runs[0]}
        for name, runs in results.items()
    }
    demo = table["demo level"]["frame_ms"]
    print(f"{args.size}, {args.frames} frames, medians of {args.rounds} rounds")
    print("| case | frame ms | systems ms | frame / demo |")
    print("|---|---|---|---|")
    for name, row in table.items():
        ratio = row["frame_ms"] / demo
        print(f"| {name} | {row['frame_ms']:.2f} | {row['systems_ms']:.2f} | {ratio:.2f} |")
    ratio = table["collector 1x"]["frame_ms"] / demo
    verdict = "met" if ratio <= 1.05 else "missed"
    print(f"target: the game <= 1.05x the demo level: {ratio:.2f}, {verdict}")
    if args.json:
        args.json.write_text(json.dumps({"size": args.size, "table": table}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
