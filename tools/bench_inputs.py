"""What hostile files cost: time and peak memory of ``python -m game render`` refusing them,
and the peak memory of building the largest heightmap mesh the limits allow.

A last row plays a scene in a window (a private Xvfb), saves its model as a 200,000-node
file, sends SIGTERM a second later and times the exit (a reload read on the frame thread
kept the process busy for half a minute).

Each case runs the command line in a child process and reads that child's own peak
resident memory from ``wait4``; a run past ``--timeout`` is killed and shown as such (a FIFO
scene used to block forever). ``--repo PATH`` runs another checkout's game (say, a worktree
of an older commit) with the same files, for a side-by-side reading.

    python tools/bench_inputs.py [--runs 3] [--timeout 30] [--repo PATH]
                                 [--mesh-sizes 1025,2049] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


from tools.hostile_files import (  # noqa: E402
    blank_png,
    fifo,
    header_only_png,
    many_faces_obj,
    many_nodes_gltf,
    node_chain_gltf,
    scene_with,
    scene_with_long_text,
    scene_with_model,
    sky_with,
    sparse_file,
)
from tools.measured_run import run_measured  # noqa: E402
from tools.xvfb import XvfbError, xvfb  # noqa: E402

REPO = Path(__file__).resolve().parent.parent


def with_texture(make: Callable[[Path], object]) -> Callable[[Path], list[str]]:
    def build(folder: Path) -> list[str]:
        make(folder / "bad.png")
        return ["--scene", str(scene_with(folder, texture="bad.png"))]

    return build


def with_face(make: Callable[[Path], object]) -> Callable[[Path], list[str]]:
    def build(folder: Path) -> list[str]:
        return ["--skybox", str(sky_with(folder, make))]

    return build


def with_heightmap(name: str, make: Callable[[Path], object]) -> Callable[[Path], list[str]]:
    def build(folder: Path) -> list[str]:
        make(folder / name)
        return ["--scene", str(scene_with(folder, heightmap=name))]

    return build


def with_model(name: str, make: Callable[[Path], object]) -> Callable[[Path], list[str]]:
    def build(folder: Path) -> list[str]:
        make(folder / name)
        return ["--scene", str(scene_with_model(folder, name))]

    return build


def with_long_text(field: str, chars: int) -> Callable[[Path], list[str]]:
    def build(folder: Path) -> list[str]:
        return ["--scene", str(scene_with_long_text(folder, field, chars))]

    return build


def with_size(size: str) -> Callable[[Path], list[str]]:
    def build(folder: Path) -> list[str]:
        return ["--scene", str(scene_with(folder)), "--size", size]

    return build


CASES: dict[str, Callable[[Path], list[str]]] = {
    "a good render (the yardstick)": lambda folder: ["--scene", str(scene_with(folder))],
    "texture 12000x12000 PNG (140 KB)": with_texture(lambda p: blank_png(p, 12000, 12000)),
    "texture 17000x1 (past GL_MAX_TEXTURE_SIZE)": with_texture(
        lambda p: blank_png(p, 17000, 1, colour_type=2)
    ),
    "texture 20000x15000 header (bomb)": with_texture(lambda p: header_only_png(p, 20000, 15000)),
    "--skybox face 12000x12000": with_face(lambda p: blank_png(p, 12000, 12000, colour_type=2)),
    "heightmap .raw of 50 MB": with_heightmap("big.raw", lambda p: sparse_file(p, 50_000_000)),
    "scene file that is a FIFO": lambda folder: ["--scene", str(fifo(folder / "level.toml"))],
    # budgets by work, not by bytes (issue 23 point 5)
    "glTF of 10^6 nodes (35 MB)": with_model("many.gltf", lambda p: many_nodes_gltf(p, 10**6)),
    "glTF node chain 100,000 deep": with_model("chain.gltf", lambda p: node_chain_gltf(p, 10**5)),
    "OBJ of 10^7 faces (80 MB)": with_model("faces.obj", lambda p: many_faces_obj(p, 10**7)),
    "scene description of 15 MB": with_long_text("description", 15_000_000),
    "entity name of 10 MB": with_long_text("name", 10_000_000),
    "heightmap .raw 4097x4097 (the old maximum)": with_heightmap(
        "max.raw", lambda p: sparse_file(p, 4097 * 4097)
    ),
    "--size 8192x8192": with_size("8192x8192"),
}


def run_child(command: list[str], cwd: Path, timeout: float) -> dict[str, Any]:
    """Run ``command``; its exit code, seconds, own peak RSS (MiB) and last stderr line."""
    run = run_measured(command, cwd, timeout)
    lines = [ln for ln in run.stderr.splitlines() if ln.strip()]
    return {
        "returncode": run.returncode,
        "seconds": run.seconds,
        "peak_rss_mb": run.peak_rss_mb,
        "timed_out": run.timed_out,
        "stderr_lines": len(lines),
        "traceback": any("Traceback" in ln for ln in lines),
        "last_line": lines[-1][:160] if lines else "",
    }


def bench_cases(repo: Path, runs: int, timeout: float, only: str = "") -> dict[str, dict[str, Any]]:
    results: dict[str, dict[str, Any]] = {}
    for name, build in CASES.items():
        if only and only not in name and not name.startswith("a good render"):
            continue
        samples = []
        for _ in range(runs):
            folder = Path(tempfile.mkdtemp(prefix="tarn-inputs-"))
            try:
                args = build(folder)
                out = folder / "out.png"
                command = [sys.executable, "-m", "game", "render", "--out", str(out)]
                command += ["--size", "32x18", *args]
                samples.append(run_child(command, repo, timeout))
            finally:
                shutil.rmtree(folder, ignore_errors=True)
        last = samples[-1]
        results[name] = {
            **last,
            "seconds": statistics.median(s["seconds"] for s in samples),
            "peak_rss_mb": statistics.median(s["peak_rss_mb"] for s in samples),
            "runs": runs,
        }
    return results


def bench_reload(repo: Path, nodes: int, wait: float = 1.0) -> dict[str, Any] | None:
    """Seconds from SIGTERM to exit, ``wait`` s after the played model is saved as a file
    of ``nodes`` nodes; and the child's exit and peak MiB. None without Xvfb."""
    folder = Path(tempfile.mkdtemp(prefix="tarn-reload-"))
    try:
        with xvfb() as server:
            many_nodes_gltf(folder / "m.gltf", 2)
            scene = scene_with_model(folder, "m.gltf")
            big = many_nodes_gltf(folder / "big.tmp", nodes)
            env = {**os.environ, "DISPLAY": server.display}
            command = [sys.executable, "-m", "game", "play", "--no-vsync", "--size", "64x36"]
            child = subprocess.Popen(
                [*command, "--scene", str(scene)],
                cwd=repo,
                env=env,
                stdout=subprocess.PIPE,  # "first frame" is on stdout, a log line on stderr
                stderr=subprocess.STDOUT,
                text=True,
            )
            _wait_for_line(child, "first frame", 60.0)
            time.sleep(1.0)  # watching the model from here
            os.replace(big, folder / "m.gltf")
            time.sleep(wait)
            start = time.monotonic()
            child.send_signal(signal.SIGTERM)
            _, status, usage = os.wait4(child.pid, 0)
            seconds = time.monotonic() - start
            child.returncode = os.waitstatus_to_exitcode(status)
            return {
                "returncode": child.returncode,
                "seconds": seconds,
                "peak_rss_mb": usage.ru_maxrss / 1024.0,
            }
    except XvfbError:
        return None
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _wait_for_line(child: subprocess.Popen, text: str, timeout: float) -> None:
    assert child.stdout is not None
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = child.stdout.readline()
        if not line and child.poll() is not None:
            raise RuntimeError(f"play exited {child.returncode} before its first frame")
        if text in line:
            return
    raise RuntimeError(f"no {text!r} from play in {timeout} s")


MESH_CHILD = """
import resource, sys, time
import numpy as np
sys.path.insert(0, {repo!r})
from engine.resources import meshes
n = {size}
heights = np.random.default_rng(7).random((n, n), dtype=np.float32) * 255
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
start = time.perf_counter()
data = meshes.heightmap(heights)
block = data.interleaved()
seconds = time.perf_counter() - start
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(seconds, (peak - base) / 1024.0, (block.nbytes + data.indices.nbytes) / 2**20)
"""


def bench_meshes(repo: Path, sizes: list[int]) -> list[dict[str, float]]:
    """Build each heightmap mesh in a fresh child: the peak over its baseline is the build's."""
    rows = []
    for size in sizes:
        code = MESH_CHILD.format(repo=str(repo), size=size)
        out = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, check=True
        ).stdout.split()
        seconds, peak, final = (float(v) for v in out)
        rows.append({"size": size, "seconds": seconds, "peak_mb": peak, "mesh_mb": final})
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--timeout", type=float, default=30.0)
    parser.add_argument("--repo", type=Path, default=REPO, help="checkout whose game to run")
    parser.add_argument("--mesh-sizes", default="1025,2049", help="heightmap sides, or ''")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--only", default="", help="run only cases whose name holds this")
    parser.add_argument("--reload-nodes", type=int, default=200_000, help="0: no reload row")
    args = parser.parse_args(argv)
    repo = args.repo.resolve()
    cases = bench_cases(repo, max(1, args.runs), args.timeout, args.only)
    print(f"python -m game render refusing hostile files ({repo}), medians of {args.runs}")
    print(f"{'case':<46}{'exit':>6}{'s':>8}{'peak MiB':>10}  one line, no traceback")
    for name, row in cases.items():
        exit_text = "hung" if row["timed_out"] else str(row["returncode"])
        clean = row["stderr_lines"] <= 1 and not row["traceback"]
        print(
            f"{name:<46}{exit_text:>6}{row['seconds']:>8.2f}{row['peak_rss_mb']:>10.0f}  "
            f"{'yes' if clean else 'NO'}"
        )
    reload = bench_reload(repo, args.reload_nodes) if args.reload_nodes > 0 else None
    if reload is not None:
        name = f"play: {args.reload_nodes:,}-node model saved, SIGTERM"
        print(
            f"{name:<46}{reload['returncode']:>6}{reload['seconds']:>8.2f}"
            f"{reload['peak_rss_mb']:>10.0f}  (seconds from SIGTERM to exit)"
        )
    sizes = [int(s) for s in args.mesh_sizes.split(",") if s.strip()]
    meshes = bench_meshes(repo, sizes) if sizes else []
    if meshes:
        print("\nheightmap mesh build (fresh process each): peak memory over the baseline")
        print(f"{'side':>6}{'s':>8}{'mesh MiB':>10}{'peak MiB':>10}{'peak/mesh':>11}")
        for row in meshes:
            ratio = row["peak_mb"] / row["mesh_mb"]
            print(
                f"{row['size']:>6}{row['seconds']:>8.2f}{row['mesh_mb']:>10.0f}"
                f"{row['peak_mb']:>10.0f}{ratio:>11.2f}"
            )
    if args.json is not None:
        payload = {"repo": str(repo), "cases": cases, "meshes": meshes, "reload": reload}
        args.json.write_text(json.dumps(payload, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
