"""Shared helpers of the optimiser tests: cheap analytic problems only."""

import pytest

from studio.optimize.analytic import AnalyticProblem


@pytest.fixture
def sphere():
    return AnalyticProblem(n=3, kind="sphere", centre=(0.3, -0.2, 0.5))


@pytest.fixture
def rastrigin():
    return AnalyticProblem(n=3, kind="rastrigin")
