"""`studio bench solve` runs and writes its figures as JSON (no timing asserted)."""

import json

from studio.cli import main


def test_bench_solve_json(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert main(["bench", "solve", "--repeat", "1", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["benchmark"] == "solve"
    assert set(data["cases"]) == {"hemisphere_60", "warm_start_1pct", "drag_update_1pct",
                                  "elastica_50", "hemisphere_60_analytic",
                                  "ellipsoid_framework", "ellipsoid_framework_warm_1pct"}
    for case in data["cases"].values():
        assert case["median_ms"] > 0 and case["steps"] >= 1
    # moving the real design's sample point by 1 % of r warm-starts (no fallback)
    assert data["cases"]["warm_start_1pct"]["warm_start"] is True
    assert data["cases"]["drag_update_1pct"]["warm_start"] is True
    assert "hemisphere_60" in capsys.readouterr().out
