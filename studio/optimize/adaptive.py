"""Adaptive crossover and mutation probabilities (Srinivas & Patnaik 1994).

S&P state the rule for maximisation; we minimise δ̄, so "better" means lower
and the scale runs from the population's best ``f_min`` to its mean ``f_avg``:

    pc = k1 · (f' − f_min) / (f_avg − f_min)   if f' ≤ f_avg, else k3
    pm = k2 · (f  − f_min) / (f_avg − f_min)   if f  ≤ f_avg, else k4

f' is the better (lower) fitness of a crossover pair, f the fitness of the
individual about to be mutated. Good solutions are protected (the best gets
pc = 0 and pm at the floor), poor ones are disrupted. Defaults k1 = k3 = 1.0,
k2 = k4 = 0.5 are S&P's.

Choices of ours, all in :func:`population_stats` and the two rules below:
- The statistics use only the individuals whose evaluation succeeded. A
  failed design carries the penalty (e.g. 10 = 1000 %), and a few of them
  would drag f_avg so far up that every real design looked "good" and
  almost nothing would cross or mutate. Failed individuals count as worse
  than average (k3, k4).
- A converged population (f_avg − f_min ≤ tol · f_avg) makes S&P's ratio 0/0. We
  then use k3 and k4 for everyone: the population has lost its diversity and
  needs disruption; elitism keeps the best anyway.
- pm never drops below ``pm_floor`` (0.005) so even the best individual's
  copies keep exploring its neighbourhood.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PopulationStats:
    """Best and mean fitness of the successfully evaluated individuals."""

    f_min: float  # nan when no individual succeeded
    f_avg: float
    n_ok: int

    def converged(self, tol: float) -> bool:
        """True when the spread f_avg − f_min is below ``tol`` of f_avg."""
        if self.n_ok == 0:
            return True
        # relative to f_avg, plus an absolute floor for a population at 0
        return self.f_avg - self.f_min <= tol * abs(self.f_avg) + 1e-15


def population_stats(fitness: np.ndarray, ok: np.ndarray) -> PopulationStats:
    """f_min and f_avg over the individuals with ``ok`` True."""
    f = np.asarray(fitness, dtype=float)[np.asarray(ok, dtype=bool)]
    if f.size == 0:
        return PopulationStats(float("nan"), float("nan"), 0)
    return PopulationStats(float(f.min()), float(f.mean()), int(f.size))


def _adaptive(
    f: float, ok: bool, stats: PopulationStats, k_low: float, k_high: float, tol: float
) -> float:
    if not ok or stats.converged(tol) or f > stats.f_avg:
        return k_high
    # clip: a successful f can sit below f_min only through rounding
    ratio = (f - stats.f_min) / (stats.f_avg - stats.f_min)
    return k_low * min(max(ratio, 0.0), 1.0)


def crossover_probability(
    f_pair: float,
    ok: bool,
    stats: PopulationStats,
    k1: float = 1.0,
    k3: float = 1.0,
    tol: float = 1e-12,
) -> float:
    """pc for a pair whose better fitness is ``f_pair`` (``ok`` False when
    neither parent's evaluation succeeded)."""
    return _adaptive(f_pair, ok, stats, k1, k3, tol)


def mutation_probability(
    f: float,
    ok: bool,
    stats: PopulationStats,
    k2: float = 0.5,
    k4: float = 0.5,
    floor: float = 0.005,
    tol: float = 1e-12,
) -> float:
    """pm for an individual of fitness ``f``, never below ``floor``."""
    return max(_adaptive(f, ok, stats, k2, k4, tol), floor)
