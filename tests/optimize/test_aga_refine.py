"""Local refinement after the GA: kept only when it lowers δ̄."""

import pytest
from aga_helpers import RecordingMap, small

from studio.optimize import run
from studio.optimize.analytic import AnalyticProblem


@pytest.mark.parametrize("method", ["Nelder-Mead", "Powell"])
def test_refinement_polishes_a_smooth_minimum(sphere, method):
    ga = run(sphere, small(generations=4))
    recorder = RecordingMap()
    refined = run(sphere, small(generations=4, refine=True, refine_method=method), map_fn=recorder)
    r = refined.refined
    assert r.kept and r.method == method
    assert r.before == pytest.approx(ga.best_fitness)
    assert r.after < r.before / 2
    assert refined.best_fitness == pytest.approx(r.after)
    assert 0 < r.evaluations <= 60
    assert refined.evaluations <= ga.evaluations + r.evaluations
    # refinement evaluates serially, one design per call
    assert all(len(c) == 1 for c in recorder.calls[-5:])


def test_refinement_that_cannot_improve_is_not_kept():
    # a staircase: flat around the GA's best, so no local step lowers δ̄
    problem = AnalyticProblem(n=2, kind="steps", step=0.05, centre=(0.0, 0.0))
    result = run(problem, small(generations=3, refine=True, refine_budget=20))
    r = result.refined
    assert not r.kept
    assert r.after == r.before == result.best_fitness
    assert result.best_x == result.history[-1].best_x
