"""The generation loop on analytic problems: convergence, reproducibility,
cache, failures, repair, the pluggable map."""

import json
import logging

import numpy as np
import pytest
from aga_helpers import RecordingMap, deterministic, small

from studio.optimize import AGASettings, run
from studio.optimize.analytic import AnalyticProblem


def test_finds_the_minimum_of_a_sphere(sphere):
    result = run(sphere, small(population=30, generations=30))
    first = result.history[0].best
    assert result.best_fitness < 1e-3 < first
    assert np.allclose(result.best_x, sphere.centre, atol=0.06)
    # the hall of fame never gets worse
    bests = [rec.best for rec in result.history]
    assert all(b2 <= b1 for b1, b2 in zip(bests, bests[1:], strict=False))
    assert [rec.generation for rec in result.history] == list(range(31))
    assert not result.cancelled
    assert result.best_evaluation.ok
    assert result.best_design == sphere.describe(np.array(result.best_x))


def test_same_seed_same_history_whatever_the_workers(rastrigin):
    serial = run(rastrigin, small())
    pooled = run(rastrigin, small(workers=2))
    injected = run(rastrigin, small(), map_fn=RecordingMap())
    assert deterministic(pooled.history) == deterministic(serial.history)
    assert deterministic(injected.history) == deterministic(serial.history)
    assert pooled.best_x == serial.best_x


def test_different_seeds_differ(rastrigin):
    a = run(rastrigin, small(seed=1))
    b = run(rastrigin, small(seed=2))
    assert a.history[0].best_x != b.history[0].best_x


def test_global_random_state_is_left_alone(rastrigin):
    import random

    random.seed(123)
    expected = random.random()
    random.seed(123)
    run(rastrigin, small(generations=2))
    assert random.random() == expected


def test_each_design_is_evaluated_once(rastrigin):
    recorder = RecordingMap()
    result = run(rastrigin, small(population=20, generations=10), map_fn=recorder)
    designs = recorder.designs
    assert len(designs) == len(set(designs)) == result.evaluations
    # S&P protect good designs, so many offspring are unchanged clones
    assert result.history[-1].cache_hits > 0
    assert result.evaluations < 20 * 11


def test_failures_get_the_penalty_and_do_not_stop_the_run(caplog):
    problem = AnalyticProblem(n=2, kind="sphere", centre=(0.5, 0.0), fail_above=0.6)
    with caplog.at_level(logging.INFO, logger="studio.optimize"):
        result = run(problem, small(population=20, generations=8))
    assert result.failures > 0
    assert result.failure_messages == {"in the failing region": result.failures}
    assert result.history[-1].failures == result.failures
    assert result.best_evaluation.ok
    assert result.best_x[0] <= 0.6
    assert len(result.history) == 9
    assert any("in the failing region" in r.getMessage() for r in caplog.records)


def test_a_raising_problem_is_penalised_in_workers_too():
    problem = AnalyticProblem(n=2, kind="sphere", centre=(0.0, 0.0), raise_above=0.0)
    result = run(problem, small(population=12, generations=2, workers=2))
    assert result.failures > 0
    (message,) = result.failure_messages
    assert message.startswith("evaluate raised RuntimeError")
    assert result.best_x[0] <= 0.0


def test_every_evaluated_design_is_repaired():
    problem = AnalyticProblem(n=3, kind="sphere", centre=(0.9, 0.9, 0.0), disc=0.5)
    recorder = RecordingMap()
    result = run(problem, small(population=20, generations=8), map_fn=recorder)
    radii = [np.hypot(x[0], x[1]) for x in recorder.designs]
    assert max(radii) <= 0.5 * (1 + 1e-12)
    assert result.failures == 0  # evaluate rejects points outside the disc
    # the optimum is where the disc is closest to (0.9, 0.9)
    assert np.hypot(*result.best_x[:2]) == pytest.approx(0.5, abs=0.05)


def test_result_is_strict_json(rastrigin):
    result = run(rastrigin, small(generations=2, refine=True, refine_budget=10))
    text = json.dumps(result.to_dict(), allow_nan=False)
    data = json.loads(text)
    assert data["history"][0]["pc_mean"] is None
    assert data["best"]["variables"] == dict(zip(rastrigin.names, result.best_x, strict=True))
    assert data["settings"]["population"] == 16
    assert data["refined"]["method"] == "Nelder-Mead"


def test_bad_settings_are_rejected():
    with pytest.raises(ValueError):
        AGASettings(population=1)
    with pytest.raises(ValueError):
        AGASettings(elite=50, population=50)
    with pytest.raises(ValueError):
        AGASettings(mp_context="fork")


def test_a_design_that_kills_its_worker_is_penalised_alone():
    problem = AnalyticProblem(n=2, kind="sphere", centre=(0.0, 0.0), crash_above=0.6)
    result = run(problem, small(population=8, generations=1, workers=2, seed=3))
    assert result.failure_messages.get("the worker process died evaluating it", 0) >= 1
    assert result.best_evaluation.ok
    assert len(result.history) == 2


def test_workers_start_without_the_gui_parent_modules():
    import os

    from aga_helpers import ModulesProblem

    pytest.importorskip("PySide6.QtCore")  # the parent is a "GUI" process
    result = run(ModulesProblem(), small(population=8, generations=1, workers=2))
    extra = result.best_evaluation.extra
    assert extra["pid"] != os.getpid()  # evaluated in a worker
    assert extra["gui_modules"] == []


def test_failed_initial_draws_are_redrawn():
    # half of the box fails
    problem = AnalyticProblem(n=2, kind="sphere", centre=(-0.5, 0.0), fail_above=0.0)
    once = run(problem, small(population=16, generations=0, init_resample=0))
    redrawn = run(problem, small(population=16, generations=0, init_resample=5))
    assert once.history[0].n_ok < 16
    assert redrawn.history[0].n_ok > once.history[0].n_ok
    # the redraws are evaluations, and the failed ones count
    assert redrawn.evaluations > 16
    assert redrawn.failures == redrawn.evaluations - redrawn.history[0].n_ok


@pytest.mark.parametrize(("in_process", "same_pid"), [(None, True), (False, False)])
def test_one_worker_in_this_process_or_in_a_pool(in_process, same_pid):
    import os

    from aga_helpers import ModulesProblem

    result = run(ModulesProblem(), small(population=6, generations=1, in_process=in_process))
    assert (result.best_evaluation.extra["pid"] == os.getpid()) is same_pid
