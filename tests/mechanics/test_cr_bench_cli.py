"""`studio bench solve` runs and writes its figures as JSON (no timing asserted)."""

import json
from pathlib import Path

from studio.cli import main

ROOT = Path(__file__).resolve().parents[2]


def test_bench_solve_json(tmp_path, capsys):
    out = tmp_path / "bench.json"
    # this checkout as its own baseline: the worker's models and states must
    # be exactly ours (the same solver solves the same arrays)
    assert main(["bench", "solve", "--repeat", "1", "--json", str(out),
                 "--baseline", str(ROOT)]) == 0
    data = json.loads(out.read_text())
    assert data["benchmark"] == "solve"
    assert set(data["cases"]) == {"hemisphere_60", "warm_start_1pct", "drag_update_1pct",
                                  "elastica_50", "hemisphere_60_analytic",
                                  "paraboloid_best", "sinusoid_best", "hemisphere_point",
                                  "ellipsoid_framework", "ellipsoid_framework_warm_1pct",
                                  "arch_framework", "arch_framework_warm_1pct"}
    for case in data["cases"].values():
        assert case["median_ms"] > 0 and case["steps"] >= 1
        assert case["iterations_per_step"] == case["newton_iterations"] / case["steps"]
    # moving the real design's sample point by 1 % of r warm-starts (no fallback)
    assert data["cases"]["warm_start_1pct"]["warm_start"] is True
    assert data["cases"]["drag_update_1pct"]["warm_start"] is True
    # the sliced arch (issue 13): 7 slices of 60 elements and a connector, warm
    # after its 1 % move
    assert data["cases"]["arch_framework"]["n_elements"] > 7 * 60
    assert data["cases"]["arch_framework_warm_1pct"]["warm_start"] is True
    compared = {k for k, c in data["cases"].items() if "baseline" in c}
    assert compared == {"hemisphere_60", "elastica_50", "hemisphere_60_analytic",
                        "paraboloid_best", "sinusoid_best", "hemisphere_point"}
    for key in compared:
        c = data["cases"][key]
        assert c["baseline"]["max_position_difference_mm"] == 0.0
        assert c["baseline"]["newton_iterations"] == c["newton_iterations"]
        assert c["speedup_cpu"] > 0
    printed = capsys.readouterr().out
    assert "hemisphere_60" in printed and "speed-up" in printed


def test_bench_solve_refuses_a_baseline_without_a_solver(tmp_path, capsys):
    assert main(["bench", "solve", "--repeat", "1", "--baseline", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--baseline" in err[0] and "studio/mechanics/solver.py" in err[0]
