"""The adaptive probabilities on a small population computed by hand."""

import numpy as np
import pytest

from studio.optimize.adaptive import (
    crossover_probability,
    mutation_probability,
    population_stats,
)

# four successful designs and one failure carrying the penalty 10
FITNESS = np.array([0.1, 0.2, 0.3, 0.6, 10.0])
OK = np.array([True, True, True, True, False])
K = {"k1": 0.8, "k3": 0.9}
KM = {"k2": 0.4, "k4": 0.3, "floor": 0.005}


def test_stats_ignore_failed_designs():
    stats = population_stats(FITNESS, OK)
    # f_min = 0.1, f_avg = (0.1 + 0.2 + 0.3 + 0.6) / 4 = 0.3; the penalty is left out
    assert stats.f_min == pytest.approx(0.1)
    assert stats.f_avg == pytest.approx(0.3)
    assert stats.n_ok == 4


@pytest.mark.parametrize(
    ("f", "ok", "expected"),
    [
        (0.1, True, 0.0),  # the best pair is not disrupted
        (0.2, True, 0.8 * (0.2 - 0.1) / (0.3 - 0.1)),  # = 0.4
        (0.3, True, 0.8),  # at the mean: k1
        (0.6, True, 0.9),  # worse than the mean: k3
        (10.0, False, 0.9),  # failed: k3
    ],
)
def test_crossover_probability(f, ok, expected):
    stats = population_stats(FITNESS, OK)
    assert crossover_probability(f, ok, stats, **K) == pytest.approx(expected)


@pytest.mark.parametrize(
    ("f", "ok", "expected"),
    [
        (0.1, True, 0.005),  # the best: only the floor
        (0.2, True, 0.4 * 0.5),  # = 0.2
        (0.25, True, 0.4 * 0.75),  # = 0.3
        (0.6, True, 0.3),  # worse than the mean: k4
        (10.0, False, 0.3),  # failed: k4
    ],
)
def test_mutation_probability(f, ok, expected):
    stats = population_stats(FITNESS, OK)
    assert mutation_probability(f, ok, stats, **KM) == pytest.approx(expected)


def test_converged_population_uses_the_high_constants():
    stats = population_stats(np.array([0.2, 0.2, 0.2]), np.array([True, True, True]))
    assert stats.converged(1e-12)
    assert crossover_probability(0.2, True, stats, **K) == pytest.approx(0.9)
    assert mutation_probability(0.2, True, stats, **KM) == pytest.approx(0.3)


def test_all_failed_population():
    stats = population_stats(np.array([10.0, 10.0]), np.array([False, False]))
    assert stats.n_ok == 0
    assert crossover_probability(10.0, False, stats, **K) == pytest.approx(0.9)
    assert mutation_probability(10.0, False, stats, **KM) == pytest.approx(0.3)


def test_defaults_are_srinivas_patnaik():
    stats = population_stats(FITNESS, OK)
    assert crossover_probability(0.6, True, stats) == 1.0  # k3
    assert crossover_probability(0.3, True, stats) == pytest.approx(1.0)  # k1
    assert mutation_probability(0.6, True, stats) == 0.5  # k4
    assert mutation_probability(0.3, True, stats) == pytest.approx(0.5)  # k2


def test_converged_tolerance_is_relative_to_the_mean():
    # spread f_avg - f_min = 0.0001 on f_avg = 0.2001: 5e-4 of the mean
    stats = population_stats(np.array([0.2, 0.2, 0.2003]), np.array([True, True, True]))
    assert not stats.converged(1e-12)
    assert stats.converged(1e-3)
    assert crossover_probability(0.2, True, stats, **K) == 0.0  # S&P: the best is kept
    assert crossover_probability(0.2, True, stats, **K, tol=1e-3) == pytest.approx(0.9)
