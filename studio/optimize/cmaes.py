"""CMA-ES (DEAP's ``deap.cma.Strategy``) on the same Problem, evaluator and records as the AGA.

Why: the AGA's adaptive scheme protects its best so strongly that the
population is copies of it within 5–17 generations; with 30–70 variables it
then hardly improves. CMA-ES learns a search distribution (mean, step size,
covariance) from the ranking of every generation and keeps improving as long
as the ranking is informative (docs/optimizer.md, "AGA or CMA-ES").

How it fits the run of studio.optimize.aga (a subclass of its search):

- Generation 0 is the AGA's: ``population`` uniform draws with failed ones
  redrawn, from the same seed, so both methods start from the same designs.
  The distribution starts at the weighted mean of its best μ = λ/2 designs
  (CMA's own recombination weights), step ``cma_sigma`` (a fraction of the
  box), covariance the identity.
- CMA works in box units u ∈ [0, 1]^n. Bounds: a sample is reflected at the
  box faces (u → u mod 2, folded back), mapped to the box, then repaired by
  the problem, and that design is evaluated; the strategy learns from the
  unreflected sample. Reflection is continuous, needs no penalty scale, and
  reaches an optimum on a face (the hemisphere's y_A = 0).
- λ = ``population`` samples per generation, drawn with ``random.Random.gauss``
  from the run's one generator (not numpy's global one, which DEAP's
  ``generate`` uses): deterministic for a seed, checkpointed with the rest.
- Failed evaluations (fitness = penalty) are ranked after every successful
  one, and among themselves by their distance to the old mean (the nearest
  first). The update uses the μ best ranks only, so with at least μ
  successes a failure never enters the covariance; with fewer, the failures
  nearest the mean fill in, which pulls the distribution back towards where
  designs succeeded instead of out along the failures. The penalty value
  itself never enters the update: CMA uses ranks only.
- ``restart_diversity`` > 0: when a generation's spread falls below it, the
  run restarts as the AGA does (elite kept, the rest drawn about the best
  design) and the distribution starts again from that population, with step
  ``restart_spread``. A distribution that has
  become numerically unusable (non-finite, σ·√λ_max below 1e-12 or above 1e6
  boxes, or its mean more than 1e6 boxes away) restarts at the best design
  with step ``cma_sigma``.
"""

from __future__ import annotations

import logging

import numpy as np
from deap import cma, creator

from studio.optimize.aga import _key, _Search

log = logging.getLogger(__name__)

#: σ·√(largest eigenvalue of C) below this (box units) can no longer move a design
_COLLAPSED = 1e-12
#: a step or mean beyond this many boxes has lost the box (overflow ahead)
_BROKEN = 1e6


def reflect(u: np.ndarray) -> np.ndarray:
    """Box units folded into [0, 1] by reflection at the faces."""
    v = np.mod(np.asarray(u, dtype=float), 2.0)
    return np.where(v > 1.0, 2.0 - v, v)


class CMASearch(_Search):
    """The run's search with CMA-ES generations instead of AGA variation."""

    def __init__(self, problem, settings, state, evaluator, checkpoint):
        self.strategy: cma.Strategy | None = None
        self.span = np.asarray(problem.upper, dtype=float) - np.asarray(problem.lower, dtype=float)
        super().__init__(problem, settings, state, evaluator, checkpoint)

    # -- state ------------------------------------------------------------------

    def _restore(self, ck) -> None:
        super()._restore(ck)
        st = ck.strategy
        self.strategy = self._new_strategy(np.asarray(st["centroid"]), st["sigma"],
                                           np.asarray(st["C"]))
        self.strategy.pc = np.asarray(st["pc"], dtype=float)
        self.strategy.ps = np.asarray(st["ps"], dtype=float)
        self.strategy.update_count = int(st["update_count"])

    def strategy_state(self) -> dict | None:
        s = self.strategy
        if s is None:
            return None
        return {
            "centroid": [float(v) for v in s.centroid],
            "sigma": float(s.sigma),
            "C": [[float(v) for v in row] for row in s.C],
            "pc": [float(v) for v in s.pc],
            "ps": [float(v) for v in s.ps],
            "update_count": int(s.update_count),
        }

    def step_size(self) -> float | None:
        return None if self.strategy is None else float(self.strategy.sigma)

    # -- the distribution ------------------------------------------------------------

    def _new_strategy(self, centroid, sigma: float, cmatrix=None) -> cma.Strategy:
        kw = {"lambda_": self.settings.population}
        if cmatrix is not None:
            # DEAP's __init__ takes B and D from eigh(C) exactly as update()
            # does, so a restored strategy samples bit for bit as the saved one
            kw["cmatrix"] = np.array(cmatrix, dtype=float)
        return cma.Strategy(centroid=np.asarray(centroid, dtype=float), sigma=float(sigma), **kw)

    def _units(self, x) -> np.ndarray:
        span = np.where(self.span > 0, self.span, 1.0)
        return np.where(self.span > 0, (np.asarray(x, dtype=float) - self.lower) / span, 0.0)

    def _ranked(self, genotypes: list[np.ndarray], population: list, centre) -> list[int]:
        """Indices best first: successes by fitness, then failures by distance to ``centre``."""
        def key(i: int):
            ind = population[i]
            if self.ok(ind):
                return (0, float(ind.fitness.values[0]), i)
            return (1, float(np.sum((genotypes[i] - centre) ** 2)), i)

        return sorted(range(len(population)), key=key)

    def start_strategy(self, sigma: float | None = None) -> None:
        """A new distribution at the weighted mean of the population's μ best,
        step ``sigma`` (default ``cma_sigma``)."""
        sigma = self.settings.cma_sigma if sigma is None else sigma
        genotypes = [self._units(ind) for ind in self.population]
        # the strategy's weights, taken from a throwaway of the right size
        probe = self._new_strategy(np.zeros(len(self.lower)), self.settings.cma_sigma)
        order = self._ranked(genotypes, self.population, np.full(len(self.lower), 0.5))
        best = np.array([genotypes[i] for i in order[: probe.mu]])
        centroid = probe.weights @ best
        self.strategy = self._new_strategy(centroid, sigma)

    def collapsed(self) -> bool:
        s = self.strategy
        if not (np.isfinite(s.sigma) and np.all(np.isfinite(s.C))
                and np.all(np.isfinite(s.diagD))):
            return True
        step = float(s.sigma * np.max(s.diagD))
        return not _COLLAPSED <= step <= _BROKEN or float(np.max(np.abs(s.centroid))) > _BROKEN

    # -- generations -------------------------------------------------------------------

    def initial_generation(self) -> bool:
        if not super().initial_generation():
            return False
        self.start_strategy()
        return True

    def restart(self) -> bool:
        if not super().restart():
            return False
        # a local restart: the new population is a cloud of restart_spread
        # about the best, and so is the new distribution
        self.start_strategy(self.settings.restart_spread)
        return True

    def sample(self) -> tuple[list[np.ndarray], list]:
        """λ genotypes (box units) from the distribution and their repaired designs."""
        s = self.strategy
        n = len(self.lower)
        z = np.array([[self.rng.gauss(0.0, 1.0) for _ in range(n)]
                      for _ in range(self.settings.population)])
        genotypes = list(s.centroid + s.sigma * (z @ s.BD.T))
        designs = [
            creator.Individual(self.repaired(self.lower + self.span * reflect(u)))
            for u in genotypes
        ]
        return genotypes, designs

    def tell(self, genotypes: list[np.ndarray], population: list) -> None:
        """Update the distribution from the ranks of the evaluated samples."""
        s = self.strategy
        order = self._ranked(genotypes, population, s.centroid)
        ranked = []
        for rank, i in enumerate(order):
            ind = creator.Individual(float(v) for v in genotypes[i])
            # DEAP sorts by fitness: the rank is the whole of what it learns from
            ind.fitness.values = (float(rank),)
            ranked.append(ind)
        with np.errstate(all="ignore"):  # a broken update is caught just below
            s.update(ranked)
        if self.collapsed():
            log.info("the CMA-ES distribution collapsed at generation %d: restarting",
                     self.generation + 1)
            self.counters["restarts"] += 1
            self.strategy = self._new_strategy(self._units(_key(self.hof[0])),
                                               self.settings.cma_sigma)

    def next_generation(self) -> tuple[bool, float | None, float | None]:
        if self.restart_due():
            return self.restart(), None, None
        genotypes, offspring = self.sample()
        if not self.evaluate_invalid(offspring):
            return False, None, None
        self.population = offspring
        # the hall of fame first: a collapse restarts from the best so far
        self.hof.update(self.population)
        self.tell(genotypes, offspring)
        return True, None, None
