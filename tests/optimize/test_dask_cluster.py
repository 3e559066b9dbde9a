"""Optimisation on a real Dask cluster on this machine (loopback only).

A ``distributed.LocalCluster`` of two worker processes runs a small real
optimisation (the central hemisphere) and must give the local run's result bit
for bit, also when one of its workers is killed while it evaluates. Scheduler
and workers started as separate processes (``python -m dask scheduler`` /
``dask worker``) show a scheduler that goes away (one line, a checkpoint that
resumes locally) and a worker running other code (refused, naming it and both
versions). No timing is asserted: the machine is shared and loaded.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import dask
import pytest
from distributed import Client, LocalCluster

import studio
from studio.cli import main
from studio.optimize import AGASettings, RunState, load_checkpoint, run
from studio.optimize.analytic import AnalyticProblem
from studio.optimize.cluster import (
    TASK_PREFIX,
    ClusterEvaluator,
    ClusterLostError,
    CodeVersionError,
    code_version,
    source_hash,
)

#: the studio this process imports: workers started here must import the same
STUDIO_ROOT = str(Path(studio.__file__).resolve().parent.parent)
GUI = ("PySide6", "vtk", "vtkmodules", "pyvista", "pyvistaqt")
RUN = {"population": 6, "generations": 2, "seed": 3}

# generous: the first solve in a fresh checkout compiles the numba kernels
pytestmark = pytest.mark.timeout(600)


def same_run(a, b) -> None:
    """Two RunResults are the same run, float for float (reprs are exact;
    NaN, an undefined delta_theta, compares equal to itself this way)."""
    assert [repr(r.deterministic()) for r in a.history] == [
        repr(r.deterministic()) for r in b.history]
    assert a.best_x == b.best_x
    assert repr(_timeless(a.best_evaluation)) == repr(_timeless(b.best_evaluation))
    assert (a.evaluations, a.failures) == (b.evaluations, b.failures)
    assert a.failure_messages == b.failure_messages


def _timeless(ev):
    """An evaluation without its timings (its extra's ``*_time``: CPU seconds)."""
    extra = {k: v for k, v in ev.extra.items() if not k.endswith("_time")}
    return (ev.fitness, ev.errors, ev.ok, ev.message, extra)


@pytest.fixture(scope="module")
def cluster():
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, silence_logs=50) as local:
        yield local


@pytest.fixture(scope="module")
def hemisphere():
    from studio.optimize import design_problem

    return design_problem.build_problem("hemisphere", False, None)


@pytest.fixture(scope="module")
def local_run(hemisphere):
    """The reference: the same run evaluated in this process."""
    return run(hemisphere, AGASettings(workers=1, **RUN))


def test_cluster_run_equals_local_run_bit_for_bit(cluster, hemisphere, local_run):
    reports = []
    result = run(hemisphere, AGASettings(scheduler=cluster.scheduler_address, **RUN),
                 RunState(on_report=reports.append))
    same_run(result, local_run)
    assert [r.generation for r in reports] == [0, 1, 2]  # progress per generation
    assert local_run.evaluations > 10 and local_run.failures < local_run.evaluations
    with Client(cluster) as client:
        # the workers evaluated, and they never loaded Qt or VTK
        loaded = client.run(lambda: sorted(m for m in GUI if m in sys.modules))
        assert len(loaded) == 2 and all(v == [] for v in loaded.values())
        did = client.run(lambda: len(__import__("studio.optimize.cluster").optimize.cluster
                                     ._PROBLEMS))
        assert sum(did.values()) >= 1


def test_a_killed_worker_costs_only_its_designs(cluster, hemisphere, local_run):
    """SIGKILL a worker while it evaluates one of the run's tasks: the scheduler
    re-runs that worker's tasks elsewhere and the run's result is unchanged."""
    with Client(cluster) as client:
        client.wait_for_workers(2, timeout=120)
        pids = client.run(os.getpid)
        killed: dict[str, list[str]] = {}
        stop = threading.Event()

        def kill_a_busy_worker() -> None:
            while not stop.is_set():
                for worker, keys in client.processing().items():
                    mine = [str(k) for k in keys if str(k).startswith(TASK_PREFIX)]
                    if mine and worker in pids:
                        os.kill(pids[worker], signal.SIGKILL)
                        killed[worker] = mine
                        return
                time.sleep(0.005)

        watcher = threading.Thread(target=kill_a_busy_worker, daemon=True)
        watcher.start()
        try:
            result = run(hemisphere, AGASettings(scheduler=cluster.scheduler_address, **RUN))
        finally:
            stop.set()
            watcher.join()
        assert killed, "no worker was caught evaluating"
        same_run(result, local_run)
        # the scheduler's record: the dead worker left with tasks of this run in flight
        (worker,) = killed
        gone = [msg for _, msg in client.get_events("all")
                if msg.get("action") == "remove-worker" and msg.get("worker") == worker]
        assert gone and any(str(k).startswith(TASK_PREFIX) for k in gone[0]["processing-tasks"])
        client.wait_for_workers(2, timeout=120)  # the nanny restarted it


def test_a_design_that_kills_every_worker_is_penalised_alone():
    """Dask gives up on a task whose workers keep dying (KilledWorker, here
    after the first death); its batch is re-run design by design and only the
    killing design fails, as in the local pool."""
    problem = AnalyticProblem(n=2, crash_above=0.9)
    xs = [(0.1, 0.2), (0.95, 0.0), (0.3, 0.3)]
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), LocalCluster(
            n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
            dashboard_address=None, silence_logs=50) as local:
        with ClusterEvaluator(problem, local.scheduler_address, batch=2) as evaluator:
            evs = evaluator.map(xs)
    assert [ev.ok for ev in evs] == [True, False, True]
    assert evs[0] == problem.evaluate(xs[0]) and evs[2] == problem.evaluate(xs[2])
    assert evs[1].message == "the worker process died evaluating it"


def test_every_task_checks_its_workers_code(cluster):
    """A worker that joins after the run's check is refused by its first task:
    here the parent's expected version is another build's, so every worker's
    answer is a refusal naming it, and the run stops in one line."""
    from dataclasses import replace

    problem = AnalyticProblem(n=2)
    with ClusterEvaluator(problem, cluster.scheduler_address) as evaluator:
        ours = evaluator._version
        evaluator._version = replace(ours, source="0" * 64)
        with pytest.raises(CodeVersionError) as err:
            evaluator.map([(0.1, 0.2), (0.3, 0.4)])
        workers = set(cluster.scheduler_info["workers"])
    message = str(err.value)
    assert "\n" not in message
    assert any(message.startswith(f"Dask worker {w} runs other code: {ours} there, ")
               for w in workers)
    assert "source 000000000000" in message


# -- scheduler and workers as separate processes -------------------------------------


def _stop(proc: subprocess.Popen, sig=signal.SIGTERM) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, sig)  # its own session: the nanny and its worker
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(30)


@contextmanager
def dask_scheduler(tmp: Path):
    """``python -m dask scheduler`` on loopback; yields (address, process)."""
    info = tmp / "scheduler.json"
    proc = subprocess.Popen(
        [sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", "0",
         "--no-dashboard", "--scheduler-file", str(info)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not info.exists() or not info.read_text().strip():
            assert proc.poll() is None and time.monotonic() < deadline, "no scheduler"
            time.sleep(0.1)
        yield json.loads(info.read_text())["address"], proc
    finally:
        _stop(proc, signal.SIGKILL)


@contextmanager
def dask_worker(address: str, studio_root: str, nworkers: int = 1):
    """``dask worker`` processes importing the studio found at ``studio_root``."""
    env = dict(os.environ, PYTHONPATH=studio_root)
    proc = subprocess.Popen(
        [sys.executable, "-m", "dask", "worker", address, "--nworkers", str(nworkers),
         "--nthreads", "1", "--no-dashboard", "--death-timeout", "60"],
        # python -m puts the working folder first on sys.path: the studio to import
        cwd=studio_root, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True)
    try:
        with Client(address, timeout=60) as client:
            client.wait_for_workers(nworkers, timeout=120)
        yield proc
    finally:
        _stop(proc)


def test_a_lost_scheduler_stops_the_run_with_a_checkpoint_that_resumes_locally(tmp_path):
    problem = AnalyticProblem(n=6, kind="rastrigin")
    plan = {"population": 16, "generations": 6, "seed": 5}
    straight = run(problem, AGASettings(workers=1, **plan))
    ckpt = tmp_path / "run.ckpt"
    with dask_scheduler(tmp_path) as (address, scheduler), dask_worker(address, STUDIO_ROOT, 2):

        def lose_the_scheduler(report) -> None:
            if report.generation == 2:
                os.killpg(scheduler.pid, signal.SIGKILL)
                scheduler.wait(30)

        settings = AGASettings(workers=1, scheduler=address, checkpoint=str(ckpt), **plan)
        with pytest.raises(ClusterLostError) as err:
            run(problem, settings, RunState(on_report=lose_the_scheduler))
    message = str(err.value)
    assert "\n" not in message
    assert message.startswith(f"the Dask scheduler at {address} went away")
    assert f"the run stopped after generation 2: --resume {ckpt} continues it" in message
    assert load_checkpoint(str(ckpt)).generation == 2
    # the checkpoint continues on this machine to exactly the uninterrupted run
    resumed = run(problem, AGASettings(workers=1, **plan), resume=str(ckpt))
    assert [repr(r.deterministic()) for r in resumed.history] == [
        repr(r.deterministic()) for r in straight.history]
    assert resumed.best_x == straight.best_x


def test_a_worker_running_other_code_is_refused(tmp_path, capsys):
    """A worker importing a studio whose sources differ by one comment line
    (as a node with another checkout would) is refused, named, both versions
    given, before any evaluation; ``studio optimize`` says so in one line."""
    other = tmp_path / "other"
    shutil.copytree(Path(studio.__file__).resolve().parent, other / "studio",
                    ignore=shutil.ignore_patterns("__pycache__"))
    with (other / "studio" / "optimize" / "problem.py").open("a") as f:
        f.write("# another build of the studio\n")
    theirs = source_hash(other / "studio")
    ours = code_version()
    assert theirs != ours.source
    with dask_scheduler(tmp_path) as (address, _), dask_worker(address, str(other)):
        with Client(address) as client:
            (worker,) = client.scheduler_info(n_workers=-1)["workers"]
        rc = main(["optimize", "hemisphere", "--scheduler", address, "--population", "4",
                   "--generations", "1", "--quiet", "--checkpoint", str(tmp_path / "c.ckpt")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    line = err[-1]
    assert line.startswith(f"studio optimize: Dask worker {worker} runs other code: ")
    assert f"source {theirs[:12]}, commit unknown there" in line
    assert f"{ours} here" in line
    assert not (tmp_path / "c.ckpt").exists()  # refused before any evaluation
