"""``studio optimize`` end to end on the real central problem (tiny budgets)."""

import io
import json
import os
import signal
import threading

import pytest
from aga_helpers import small

from studio.cli import main
from studio.cli.optimize_cmd import ProgressLine
from studio.optimize import RunState, load_checkpoint, run
from studio.optimize.analytic import AnalyticProblem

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


def test_ctrl_c_stops_cleanly_with_checkpoint_and_partial_result(tmp_path, capsys):
    """A real SIGINT to this process once the first checkpoint is written
    (in-process: the solver is already compiled and loaded, so it is cheap)."""
    ckpt, out = tmp_path / "run.ckpt", tmp_path / "out.json"
    done = threading.Event()

    def interrupt_after_first_checkpoint():
        while not ckpt.exists() and not done.wait(0.05):
            pass
        if not done.is_set():
            os.kill(os.getpid(), signal.SIGINT)

    watcher = threading.Thread(target=interrupt_after_first_checkpoint, daemon=True)
    watcher.start()
    argv = ["optimize", "hemisphere", "--generations", "40", *TINY]
    try:
        rc = main([*argv, "--checkpoint", str(ckpt), "--json", str(out)])
    finally:
        done.set()
        watcher.join()
    assert rc == 130
    assert "stopping" in capsys.readouterr().err
    data = json.loads(out.read_text())
    assert data["cancelled"] is True
    assert data["generations_done"] < 40
    assert load_checkpoint(ckpt).generation == data["generations_done"]
    # the handler is gone afterwards: Ctrl-C is Python's again
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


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


def test_optimize_widths_to_stdout(capsys):
    argv = ["optimize", "drum", "--widths", "--generations", "0", *TINY, "--json", "-"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    assert data["names"] == ["y_A", "z_A", "w1", "w2"]
    w1, w2 = data["best"]["x"][2:]
    assert 0.05 <= w1 <= 1 and 0.05 <= w2 <= 1
    assert data["best"]["design"]["widths"] == [w1, w2]
    assert "best delta =" in captured.err  # the summary stays off stdout
