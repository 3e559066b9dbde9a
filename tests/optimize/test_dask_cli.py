"""``studio optimize --scheduler``: refusals in one line, before any evaluation,
and pause/cancel/checkpoint of a run on a LocalCluster as in a local run."""

from __future__ import annotations

import json
import socket
import threading

import pytest
from aga_helpers import deterministic
from distributed import LocalCluster

from studio.cli import main
from studio.optimize import AGASettings, RunState, load_checkpoint, run
from studio.optimize.analytic import AnalyticProblem

pytestmark = pytest.mark.timeout(300)

TINY = ["hemisphere", "--population", "4", "--generations", "1", "--quiet"]


def _refusal(capsys, argv) -> str:
    rc = main(["optimize", *argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    return err[-1]


@pytest.mark.parametrize(("argv", "message"), [
    (["--scheduler", "tcp://host name:8786"],
     "studio optimize: scheduler must be an address like tcp://HOST:8786, got "
     "'tcp://host name:8786'"),
    (["--batch", "4"], "studio optimize: --batch sets the designs per task of --scheduler"),
    (["--scheduler", "tcp://127.0.0.1:8786", "--batch", "0"],
     "studio optimize: batch must be in [1, 10000], got 0"),
])
def test_bad_cluster_options_are_one_line(capsys, tmp_path, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    assert _refusal(capsys, [*TINY, *argv]) == message


def test_an_unreachable_scheduler_is_one_line_and_evaluates_nothing(capsys, tmp_path,
                                                                   monkeypatch):
    monkeypatch.chdir(tmp_path)
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    line = _refusal(capsys, [*TINY, "--scheduler", f"tcp://127.0.0.1:{port}"])
    assert line.startswith(f"studio optimize: cannot reach the Dask scheduler at "
                           f"tcp://127.0.0.1:{port}: ")
    assert not (tmp_path / "studio-optimize.ckpt").exists()


def test_pause_cancel_and_resume_work_on_a_cluster_as_locally(tmp_path):
    problem = AnalyticProblem(n=4, kind="rastrigin")
    plan = {"population": 16, "generations": 5, "seed": 2}
    straight = run(problem, AGASettings(workers=1, **plan))
    ckpt = tmp_path / "run.ckpt"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, silence_logs=50) as cluster:
        state = RunState()
        held = []

        def control(report) -> None:
            if report.generation == 1:
                state.request_pause()

                def release() -> None:  # resume once the run really holds
                    held.append(state.holding.wait(60))
                    state.resume()

                threading.Thread(target=release, daemon=True).start()
            if report.generation == 3:
                state.request_cancel()

        state.add_callback(control)
        part = run(problem, AGASettings(scheduler=cluster.scheduler_address, chunk=1,
                                        checkpoint=str(ckpt), **plan), state)
    assert held == [True]
    assert part.cancelled and part.generations_done == 3
    assert deterministic(part.history) == deterministic(straight.history[:4])
    assert load_checkpoint(str(ckpt)).generation == 3
    resumed = run(problem, AGASettings(workers=1, **plan), resume=str(ckpt))
    assert deterministic(resumed.history) == deterministic(straight.history)
    assert resumed.best_x == straight.best_x


def test_bench_optimize_compares_the_cluster_with_the_local_pool(tmp_path, capsys):
    out = tmp_path / "bench.json"
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, silence_logs=50) as cluster:
        rc = main(["bench", "optimize", "--generations", "1", "--population", "4",
                   "--workers", "1", "--elements", "12", "--quiet", "--json", str(out),
                   "--scheduler", cluster.scheduler_address, "--batch", "3"])
    assert rc == 0
    figures = json.loads(out.read_text())
    fig = figures["cluster"]
    assert fig["same_result"] is True
    assert fig["evaluations"] == figures["evaluations"] > 0
    assert (fig["threads"], fig["batch"]) == (1, 3)
    assert fig["task_round_trip"] > 0 and fig["evaluations_per_second"] > 0
    assert fig["ratio_to_local"] == pytest.approx(
        fig["evaluations_per_second"] / fig["local_evaluations_per_second"])
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert line.startswith(f"on {cluster.scheduler_address} (1 worker thread, at most 3 "
                           "designs a task): ")
    assert "same result" in line
