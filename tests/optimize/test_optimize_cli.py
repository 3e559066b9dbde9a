"""``studio optimize`` end to end on the real central problem (tiny budgets)."""

import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from aga_helpers import small

from studio.cli import main
from studio.cli.optimize_cmd import ProgressLine
from studio.optimize import RunState, load_checkpoint, run
from studio.optimize.analytic import AnalyticProblem

ROOT = Path(__file__).resolve().parents[2]
TINY = ["--population", "4", "--workers", "1", "--elements", "12", "--quiet"]


def test_optimize_writes_best_history_and_solve(tmp_path, capsys):
    out = tmp_path / "out.json"
    rc = main(["optimize", "hemisphere", "--generations", "1", *TINY, "--json", str(out)])
    assert rc == 0
    data = json.loads(out.read_text())
    assert data["names"] == ["y_A", "z_A"]
    assert [h["generation"] for h in data["history"]] == [0, 1]
    assert data["settings"]["population"] == 4
    assert data["problem"] == {"source": "hemisphere", "widths": False, "elements": 12}
    best = data["best"]
    assert best["evaluation"]["ok"]
    assert set(best["evaluation"]["errors"]) >= {"delta", "delta_C", "delta_e3", "delta_e1"}
    # the solve document is of the best design and reproduces its error exactly
    assert data["solve"]["errors"]["delta"] == pytest.approx(best["evaluation"]["fitness"])
    assert data["history"][-1]["best"] == best["evaluation"]["fitness"]
    assert "best delta =" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["optimize", "no-such-surface", *TINY], "no-such-surface"),
        (["optimize", "hemisphere", *TINY, "--population", "1"], "population"),
        (["optimize", "hemisphere", "--resume", "missing.ckpt", *TINY], "no checkpoint"),
    ],
)
def test_bad_input_is_one_line(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("studio optimize:") and message in err
    assert "Traceback" not in err


def test_progress_line_per_generation_on_a_pipe():
    stream = io.StringIO()
    run(AnalyticProblem(n=2), small(generations=3), RunState(on_report=ProgressLine(stream)))
    lines = stream.getvalue().splitlines()
    assert len(lines) == 4
    assert lines[0].startswith("generation 0/3  best ")
    assert lines[-1].startswith("generation 3/3") and lines[-1].endswith("ETA 0s")
    assert all(" %  mean " in line and "failures 0" in line for line in lines)


def test_ctrl_c_stops_cleanly_with_checkpoint_and_partial_result(tmp_path):
    ckpt, out = tmp_path / "run.ckpt", tmp_path / "out.json"
    cmd = [
        sys.executable,
        "-m",
        "studio",
        "optimize",
        "hemisphere",
        "--generations",
        "40",
        *TINY,
        "--checkpoint",
        str(ckpt),
        "--json",
        str(out),
    ]
    proc = subprocess.Popen(
        cmd,
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    try:
        # wait for the first generation's checkpoint (a safety limit, not a timing check)
        deadline = time.monotonic() + 300
        while not ckpt.exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.2)
        assert ckpt.exists(), proc.stderr.read().decode()
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stderr.decode()
    assert b"Traceback" not in stderr
    data = json.loads(out.read_text())
    assert data["cancelled"] is True
    assert data["generations_done"] < 40
    assert load_checkpoint(ckpt).generation == data["generations_done"]


def test_bench_optimize_reports_rate(tmp_path, capsys):
    import argparse

    from studio.cli.bench_optimize import add_arguments, run_bench

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    out = tmp_path / "bench.json"
    args = parser.parse_args(
        [
            "--generations",
            "1",
            "--population",
            "4",
            "--workers",
            "1",
            "--elements",
            "12",
            "--quiet",
            "--json",
            str(out),
        ]
    )
    assert run_bench(args) == 0
    figures = json.loads(out.read_text())
    assert figures["evaluations"] >= 4
    assert figures["evaluations_per_second"] == pytest.approx(
        figures["evaluations"] / figures["wall_time"]
    )
    assert figures["workers"] == 1 and figures["surface"] == "hemisphere"
    assert "evaluations/s" in capsys.readouterr().out
