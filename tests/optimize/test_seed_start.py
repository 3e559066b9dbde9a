"""seed_start: the problem's own design is one of the initial population."""

import dataclasses

import numpy as np
import pytest
from aga_helpers import RecordingMap, small

from studio.optimize import run
from studio.optimize.analytic import AnalyticProblem


@dataclasses.dataclass(frozen=True)
class StartedProblem(AnalyticProblem):
    """The analytic problem with a designer's start, as DesignProblem has."""

    start: tuple = (0.29,) * 8


@pytest.mark.parametrize("method", ["aga", "cmaes"])
def test_the_start_is_drawn_first_and_a_run_never_ends_worse(method):
    problem = StartedProblem(n=8, centre=(0.3,) * 8)
    seen = RecordingMap()
    result = run(problem, small(seed_start=True, method=method, generations=2), map_fn=seen)
    first = np.asarray(seen.designs[0], dtype=float)
    np.testing.assert_allclose(first, problem.start)
    assert result.best_fitness <= problem.evaluate(np.asarray(problem.start)).fitness


def test_without_it_the_first_design_is_a_random_draw():
    problem = StartedProblem(n=8, centre=(0.3,) * 8)
    seen = RecordingMap()
    run(problem, small(generations=1), map_fn=seen)
    assert not np.allclose(np.asarray(seen.designs[0], dtype=float), problem.start)
