"""The HUD benchmark runs: a smoke test at a tiny size and a few frames (timings are never
asserted here: they are the tool's job, on a machine left alone)."""

from __future__ import annotations

import json
from pathlib import Path

from tools.bench_hud import bench_hud, main


def test_bench_hud_times_the_pass_and_splits_the_driver_out() -> None:
    row = bench_hud(20, frames=2, size=(64, 36))
    assert row["strings"] == 20 and row["glyphs"] > 20 * 10
    assert row["cpu_ms"] > 0 and row["driver_ms"] >= 0
    assert abs(row["cpu_ms"] - row["driver_ms"] - row["engine_ms"]) < 0.5 and row["wall_ms"] > 0


def test_bench_hud_writes_its_table_as_json(tmp_path: Path, capsys) -> None:
    out = tmp_path / "hud.json"
    assert main(["--counts", "1,3", "--frames", "2", "--runs", "1", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())["rows"]
    assert [(r["strings"], r["changing"]) for r in rows] == [(1, True), (3, True), (3, False)]
    assert "cpu ms" in capsys.readouterr().out
