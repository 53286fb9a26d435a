"""The reflection benchmark runs: every configuration draws and compares with its baseline.

A smoke test of ``tools/bench_features.py`` at a tiny size and one frame (timings are
never asserted: they are the tool's job, on a machine left alone)."""

from __future__ import annotations

from tools.bench_features import bench_copies, bench_features, configs


def test_every_feature_configuration_draws_and_has_a_baseline() -> None:
    rows = bench_features(frames=1, size=(64, 36), rounds=1)
    assert [r["config"] for r in rows] == [c.label for c in configs()]
    for row in rows:
        assert row["frame_ms"] > 0 and row["work_ms"] >= 0
        if row["baseline"]:
            assert row["ratio"] == 1.0
    by_label = {(r["view"], r["config"]): r for r in rows}
    assert by_label[("demo start", "MSAA 4x alone")]["samples"] == 4
    assert by_label[("demo start", "planar reflection")]["drawn_bytes"] > 0
    assert by_label[("gallery sphere", "probe, every frame")]["offscreen_cpu_ms"] > 0


def test_every_copy_is_measured() -> None:
    rows = bench_copies((64, 36), repeats=1)
    hows = {r["how"] for r in rows}
    assert {"glBlitFramebuffer, depth only", "glCopyTexSubImage2D", "read back to the CPU"} <= hows
    assert all(r["ms"] >= 0 for r in rows)


def test_the_shadow_benchmark_runs_and_writes_its_table(tmp_path) -> None:
    import json

    from tools.bench_shadows import VARIANTS, main

    out = tmp_path / "shadows.json"
    assert main(["--sizes", "64x36", "--cubes", "1", "--frames", "1", "--runs", "1",
                 "--json", str(out)]) == 0  # fmt: skip
    results = json.loads(out.read_text())
    assert {"demo 64x36", "cubes 1"} <= set(results)
    assert set(results) - {"demo 64x36", "cubes 1"} <= {"demo + still cube", "demo + one mover"}
    for name in ("demo 64x36", "cubes 1"):
        row = results[name]
        assert set(row) == set(VARIANTS) and min(row.values()) > 0
    assert all(min(row.values()) > 0 for row in results.values())


def test_the_peers_benchmark_runs_tiny_with_panda3d(tmp_path) -> None:
    """tools/bench_peers.py end to end, tiny: every variant's child draws and saves a
    picture that is compared with Tarn's. Panda3D is a benchmark-only extra."""
    import importlib.util
    import json

    import pytest

    if importlib.util.find_spec("panda3d") is None:
        pytest.skip("panda3d is not installed (pip install -e '.[bench]'; CI does not)")
    from tools.bench_peers import VARIANTS, main

    out = tmp_path / "peers.json"
    assert main(["--sizes", "64x36", "--rounds", "1", "--frames", "1", "--count", "20",
                 "--json", str(out), "--out", str(tmp_path)]) == 0  # fmt: skip
    rows = json.loads(out.read_text())["rows"]
    assert {(r["workload"], r["variant"]) for r in rows} == {
        (workload, variant) for workload, variants in VARIANTS.items() for variant in variants
    }
    for row in rows:
        assert row["ms"] > 0
        assert 0.0 <= row["picture_diff"] < 40.0  # the same cubes, lit a little differently
