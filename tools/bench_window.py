"""Benchmark the windowed frame loop on the demo level: frame time, and Python time per frame
spent outside GL calls (input handling, systems, uniform packing, bookkeeping).

    python tools/bench_window.py [--frames 300] [--size 1280x720] [--runs 3] [--json PATH]

Method. The real loop runs: ``engine.app.App`` on the demo level in a pyglet window
(under a private Xvfb when there is no ``DISPLAY``), vsync off, no overlay shown. Every
call that hands work to the GL driver is wrapped in a ``perf_counter`` timer that adds
its duration to a running total: ``VertexArray.render`` (on llvmpipe the vertex work runs
inside the draw call), ``Framebuffer.clear``, ``Framebuffer.read``, ``Buffer.write``,
``Context.finish``, ``Context.copy_framebuffer`` and the window's ``flip`` (the swap, which
waits for rasterisation). A between-frames hook records the clock and that total once
per frame, so each loop cycle (events, hooks, systems, passes, present, swap) gives

    python outside heavy GL = cycle wall time - time inside those calls.

Cheap state calls (uniform uploads, texture binds, enable/disable, ``Framebuffer.use``,
viewport, depth mask and blend function) are GL calls too and are timed apart, so

    python outside GL = cycle wall time - heavy GL calls - GL state calls

and the table also shows the stricter reading that counts the state calls as Python.
The timers' own overhead (two ``perf_counter`` calls per wrapped call, a few dozen calls
a frame) lands inside the GL totals; it is some microseconds a frame. It is
measured in the real loop, not a warm micro-benchmark, because Python right after the
driver blocks runs slower on these machines. The first ``WARMUP`` frames (resource
loading, shader compilation) are left out. Each run is a fresh process; the table shows
the median over runs of each run's median.

A second set of runs stubs the wrapped GL calls out (they return at once): the same
loop, the same Python, no rendering. That figure is the Python's own cost with warm
caches; the gap to the first is the price, on this machine, of running each code path
cache-cold after llvmpipe's rasteriser threads have swept the caches (the same work run
twice in a row inside the real loop costs ~300 us the first time and ~20 us the second).

The run happens in a child process, so a caller's own GL or pyglet state (or a display
it already opened) cannot change what is measured.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from tools.xvfb import start_xvfb, stop_xvfb  # noqa: E402

WARMUP = 10
TARGET_PYTHON_MS = 1.0


def measure_window_loop(
    frames: int = 300, size: tuple[int, int] = (1280, 720), stub_gl: bool = False
) -> dict:
    """One run of ``frames`` measured frames at ``size``; medians in milliseconds.

    Keys: ``frame_ms``, ``gl_ms``, ``python_outside_gl_ms`` (and its 90th percentile),
    ``phases_ms`` (median per loop phase: input, between, systems, render, present,
    swap), plus ``frames``, ``size``, ``display``, ``renderer``. With ``stub_gl`` the
    wrapped GL calls are skipped: the same loop with no rendering, so caches stay warm,
    which tells the Python's own cost apart from the machine's cache-cold penalty.
    """
    server = None
    env = dict(os.environ)
    if not env.get("DISPLAY"):
        server = start_xvfb((max(1920, size[0] + 64), max(1080, size[1] + 64)))
        env["DISPLAY"] = server.display
    try:
        env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
        result = subprocess.run(
            [sys.executable, str(Path(__file__).resolve()), "--child"]
            + ["--frames", str(frames), "--size", f"{size[0]}x{size[1]}"]
            + (["--stub-gl"] if stub_gl else []),
            env=env,
            capture_output=True,
            text=True,
            timeout=60 + frames * 5,
        )
    finally:
        if server is not None:
            stop_xvfb(server)
    if result.returncode != 0:
        raise RuntimeError(f"window benchmark failed ({result.returncode}):\n{result.stderr}")
    figures = json.loads(result.stdout.strip().splitlines()[-1])
    figures["display"] = "Xvfb" if server is not None else env["DISPLAY"]
    return figures


class GLTimer:
    """Adds the duration of every wrapped call to ``total`` (work-handing GL calls) or to
    ``state_total`` (cheap GL state calls), in seconds."""

    def __init__(self) -> None:
        self.total = 0.0
        self.state_total = 0.0
        self.calls = 0

    def wrap(self, owner: Any, name: str, stub: bool = False, state: bool = False) -> None:
        """Time ``owner.name``; with ``stub``, skip the call itself (no GL work at all)."""
        original: Callable = getattr(owner, name)
        if stub:
            original = _nothing
        setattr(owner, name, self._timed(original, state))

    def wrap_setter(self, owner: Any, name: str) -> None:
        """Time assignments to the property ``owner.name`` (a GL state change)."""
        prop = owner.__dict__[name]
        setattr(owner, name, property(prop.fget, self._timed(prop.fset, True), prop.fdel))

    def _timed(self, original: Callable, state: bool) -> Callable:
        def timed(*args: Any, **kwargs: Any) -> Any:
            start = time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                spent = time.perf_counter() - start
                if state:
                    self.state_total += spent
                else:
                    self.total += spent
                self.calls += 1

        return timed


def _nothing(*_args: Any, **_kwargs: Any) -> None:
    return None


def _child(frames: int, size: tuple[int, int], stub_gl: bool = False) -> dict:
    import moderngl
    import pyglet.window

    from engine.app import App, AppOptions
    from engine.resources.finder import AssetFinder
    from engine.world import World
    from game import demo, paths

    timer = GLTimer()
    for owner, name in (
        (moderngl.VertexArray, "render"),
        (moderngl.Framebuffer, "clear"),
        (moderngl.Framebuffer, "read"),
        (moderngl.Buffer, "write"),
        (moderngl.Context, "finish"),
        (moderngl.Context, "copy_framebuffer"),
        (pyglet.window.Window, "flip"),
    ):
        timer.wrap(owner, name, stub=stub_gl)
    # Cheap state calls, timed apart: binds, uniform uploads, enables, framebuffer state.
    for owner, name in (
        (moderngl.Texture, "use"),
        (moderngl.TextureCube, "use"),
        (moderngl.Uniform, "write"),
        (moderngl.Context, "enable"),
        (moderngl.Context, "disable"),
        (moderngl.Framebuffer, "use"),
    ):
        timer.wrap(owner, name, state=True)
    for owner, name in (
        (moderngl.Framebuffer, "viewport"),
        (moderngl.Framebuffer, "depth_mask"),
        (moderngl.Context, "blend_func"),
    ):
        timer.wrap_setter(owner, name)

    world = World()
    demo.build_demo(world)
    options = AppOptions(size=size, vsync=False, max_frames=frames + WARMUP + 1, show_help=False)
    app = App(world, AssetFinder([paths.ASSETS]), [paths.SHADERS], options, notify=lambda m: None)
    marks: list[tuple[float, float]] = []
    app.add_between_frames(
        lambda _app: marks.append((time.perf_counter(), timer.total, timer.state_total))
    )
    renderer = ""

    def note_renderer(a: App) -> None:
        nonlocal renderer
        renderer = renderer or a.ctx.info.get("GL_RENDERER", "?")

    app.add_between_frames(note_renderer)
    try:
        app.run()
    finally:
        world.delete()

    cycles = list(zip(marks, marks[1:], strict=False))[WARMUP:]
    wall = [(b[0] - a[0]) * 1e3 for a, b in cycles]
    gl = [(b[1] - a[1]) * 1e3 for a, b in cycles]
    state = [(b[2] - a[2]) * 1e3 for a, b in cycles]
    python = [w - g - s for w, g, s in zip(wall, gl, state, strict=True)]
    conservative = [w - g for w, g in zip(wall, gl, strict=True)]
    phases = list(app.phases)[WARMUP:]
    names = ("input", "between", "systems", "render", "present", "swap")
    return {
        "frames": len(wall),
        "size": list(size),
        "renderer": renderer,
        "frame_ms": statistics.median(wall),
        "gl_ms": statistics.median(gl),
        "python_outside_gl_ms": statistics.median(python),
        "python_outside_gl_p90_ms": sorted(python)[int(0.9 * (len(python) - 1))],
        "gl_state_calls_ms": statistics.median(state),
        "python_with_state_calls_ms": statistics.median(conservative),
        "phases_ms": {n: statistics.median(getattr(p, f"{n}_ms") for p in phases) for n in names},
    }


def _parse_size(text: str) -> tuple[int, int]:
    w, h = (int(v) for v in text.lower().split("x"))
    return w, h


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--size", type=_parse_size, default=(1280, 720), metavar="WxH")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--json", type=Path, default=None, metavar="PATH")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--stub-gl", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        print(json.dumps(_child(args.frames, args.size, args.stub_gl)))
        return 0

    runs = [measure_window_loop(args.frames, args.size) for _ in range(args.runs)]
    stubbed = [measure_window_loop(args.frames, args.size, stub_gl=True) for _ in range(args.runs)]

    def med(key: str) -> float:
        return statistics.median(r[key] for r in runs)

    phases = {n: statistics.median(r["phases_ms"][n] for r in runs) for n in runs[0]["phases_ms"]}
    summary = {
        "size": list(args.size),
        "frames_per_run": args.frames,
        "runs": args.runs,
        "display": runs[0]["display"],
        "renderer": runs[0]["renderer"],
        "frame_ms": med("frame_ms"),
        "gl_ms": med("gl_ms"),
        "python_outside_gl_ms": med("python_outside_gl_ms"),
        "python_outside_gl_p90_ms": med("python_outside_gl_p90_ms"),
        "gl_state_calls_ms": med("gl_state_calls_ms"),
        "python_with_state_calls_ms": med("python_with_state_calls_ms"),
        "target_python_ms": TARGET_PYTHON_MS,
        "phases_ms": phases,
        "stubbed_gl_python_ms": statistics.median(r["python_outside_gl_ms"] for r in stubbed),
        "per_run": runs,
        "per_run_stubbed_gl": stubbed,
    }
    w, h = args.size
    print(f"window loop, demo level, {w}x{h}, {args.frames} frames x {args.runs} runs")
    print(f"display {summary['display']}, renderer {summary['renderer']}")
    print(f"{'':34}{'median ms':>10}")
    print(f"{'frame time':34}{summary['frame_ms']:10.2f}")
    print(f"{'  inside GL calls':34}{summary['gl_ms']:10.2f}")
    verdict = "ok" if summary["python_outside_gl_ms"] < TARGET_PYTHON_MS else "OVER"
    print(
        f"{'  Python outside GL':34}{summary['python_outside_gl_ms']:10.3f}"
        f"   (target < {TARGET_PYTHON_MS:.0f} ms: {verdict})"
    )
    print(f"{'  Python outside GL, 90th pct':34}{summary['python_outside_gl_p90_ms']:10.3f}")
    print(f"{'  GL state calls (binds, uniforms)':34}{summary['gl_state_calls_ms']:10.3f}")
    print(
        f"{'  Python, state calls counted in':34}{summary['python_with_state_calls_ms']:10.3f}"
        "   (the stricter reading)"
    )
    print(
        f"{'  same loop, GL calls stubbed out':34}{summary['stubbed_gl_python_ms']:10.3f}"
        "   (the Python's own cost, caches warm)"
    )
    print("loop phases (wall, GL included):")
    for name, value in phases.items():
        print(f"{'  ' + name:34}{value:10.3f}")
    if args.json is not None:
        args.json.write_text(json.dumps(summary, indent=2))
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
