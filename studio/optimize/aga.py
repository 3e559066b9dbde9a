"""The adaptive genetic algorithm on DEAP and its run function.

The generation loop follows DEAP's ``eaSimple``/``varAnd``, with three
changes: crossover and mutation probabilities adapt per pair and per
individual (studio.optimize.adaptive), the best ``elite`` designs pass
unchanged into the next generation, and varied designs are repaired by the
problem before evaluation. Only individuals with invalid fitness are
evaluated, and an exact-design cache means identical clones are never
solved twice. Every generation records its diversity
(studio.optimize.diversity); with ``restart_diversity`` a collapsed
population restarts about its best. The loop, evaluation, records and
checkpoints are shared with CMA-ES (studio.optimize.cmaes), a subclass of
the search here.

Reproducibility: all randomness comes from one ``random.Random(seed)``. DEAP's
operators draw from the global ``random`` module, so the variation step swaps
our generator's state into it and back (under a lock). Evaluations are pure
functions of the design and the map preserves order, so the history is the
same whatever the number of workers, and a resumed run continues exactly.
"""

from __future__ import annotations

import contextlib
import logging
import random
import threading
import time
from collections import Counter
from collections.abc import Iterator

import numpy as np
from deap import base, creator, tools

from studio.optimize.adaptive import (
    crossover_probability,
    mutation_probability,
    population_stats,
)
from studio.optimize.checkpoint import (
    Checkpoint,
    check_problem,
    load_checkpoint,
    problem_identity,
    save_checkpoint,
)
from studio.optimize.cluster import ClusterEvaluator, ClusterLostError
from studio.optimize.diversity import population_diversity
from studio.optimize.evaluation_map import Evaluator, MapFn
from studio.optimize.problem import Evaluation, Problem, failed
from studio.optimize.refine import refine as local_refine
from studio.optimize.result import GenerationRecord, Refinement, RunResult
from studio.optimize.settings import AGASettings
from studio.optimize.state import GenerationReport, RunState, State

log = logging.getLogger(__name__)

# at module level so that individuals (pickled to workers, rebuilt from
# checkpoints) have their classes in every process
if not hasattr(creator, "FitnessMin"):
    creator.create("FitnessMin", base.Fitness, weights=(-1.0,))
if not hasattr(creator, "Individual"):
    creator.create("Individual", list, fitness=creator.FitnessMin)

#: guards the global ``random`` state while our generator is swapped into it
_GLOBAL_RANDOM_LOCK = threading.Lock()


@contextlib.contextmanager
def _deap_random(rng: random.Random) -> Iterator[None]:
    """Let DEAP's operators (which call the global ``random``) draw from ``rng``."""
    with _GLOBAL_RANDOM_LOCK:
        saved = random.getstate()
        random.setstate(rng.getstate())
        try:
            yield
        finally:
            rng.setstate(random.getstate())
            random.setstate(saved)


def _key(ind) -> tuple[float, ...]:
    return tuple(float(v) for v in ind)


def make_toolbox(problem: Problem, settings: AGASettings) -> base.Toolbox:
    """SBX crossover, polynomial mutation (bounded) and tournament selection."""
    low = [float(v) for v in problem.lower]
    up = [float(v) for v in problem.upper]
    toolbox = base.Toolbox()
    toolbox.register(
        "mate", tools.cxSimulatedBinaryBounded, eta=settings.eta_crossover, low=low, up=up
    )
    # one gene in n on average: the adaptive pm decides *whether* an
    # individual mutates, indpb only which of its genes move
    toolbox.register(
        "mutate",
        tools.mutPolynomialBounded,
        eta=settings.eta_mutation,
        low=low,
        up=up,
        indpb=1.0 / len(low),
    )
    toolbox.register("select", tools.selTournament, tournsize=settings.tournament)
    return toolbox


class _Search:
    """The mutable state of one run; ``run`` drives it generation by generation."""

    def __init__(self, problem, settings, state, evaluator, checkpoint):
        self.problem = problem
        self.settings = settings
        self.state = state
        self.evaluator = evaluator
        self.toolbox = make_toolbox(problem, settings)
        self.lower = np.asarray(problem.lower, dtype=float)
        self.upper = np.asarray(problem.upper, dtype=float)
        self.rng = random.Random(settings.seed)
        self.cache: dict[tuple[float, ...], Evaluation] = {}
        self.counters = Counter(evaluations=0, failures=0, cache_hits=0)
        self.failure_messages: Counter[str] = Counter()
        self.history: list[GenerationRecord] = []
        self.population: list = []
        self.hof = tools.HallOfFame(max(1, settings.elite))
        self.wall_offset = 0.0
        self.generation = -1
        self.identity = problem_identity(problem)  # what a resume must match
        if checkpoint is not None:
            self._restore(checkpoint)
        self.t_start = time.perf_counter()
        self.session_start_generation = self.generation

    # -- state --------------------------------------------------------------

    def _restore(self, ck: Checkpoint) -> None:
        self.generation = ck.generation
        self.population = ck.population
        self.hof = ck.hall_of_fame
        self.history = list(ck.history)
        self.rng.setstate(ck.rng_state)
        self.cache = dict(ck.cache)
        self.counters = Counter(ck.counters)
        self.failure_messages = Counter(ck.failure_messages)
        self.wall_offset = ck.wall_time

    def wall_time(self) -> float:
        return self.wall_offset + (time.perf_counter() - self.t_start)

    def save(self, path: str) -> None:
        save_checkpoint(
            path,
            Checkpoint(
                generation=self.generation,
                population=self.population,
                hall_of_fame=self.hof,
                history=self.history,
                rng_state=self.rng.getstate(),
                settings=self.settings.to_dict(),
                cache=self.cache,
                counters=dict(self.counters),
                failure_messages=dict(self.failure_messages),
                wall_time=self.wall_time(),
                names=tuple(self.problem.names),
                lower=tuple(float(v) for v in self.lower),
                upper=tuple(float(v) for v in self.upper),
                problem=self.identity,
                strategy=self.strategy_state(),
            ),
        )

    def strategy_state(self) -> dict | None:
        """The method's own state beyond the population (None for the AGA)."""
        return None

    # -- evaluation -------------------------------------------------------------

    def hold(self) -> bool:
        """Wait out a pause; False when the run is to stop."""
        if self.state.cancelled():
            return False
        if self.state.paused():
            log.info("paused")
            wait = getattr(self.state, "wait_while_paused", None)
            if wait is not None:
                wait()
            else:  # a minimal state without an event to wait on: poll it
                while self.state.paused() and not self.state.cancelled():
                    time.sleep(0.1)
            log.info("resumed")
        return not self.state.cancelled()

    def evaluate_designs(self, xs: list[tuple[float, ...]]) -> bool:
        """Evaluate the designs not yet in the cache, in chunks; False if stopped."""
        todo = list(dict.fromkeys(x for x in xs if x not in self.cache))
        self.counters["cache_hits"] += len(xs) - len(todo)
        # a cluster sizes its chunks by its own worker threads, not this machine's
        hint = getattr(self.evaluator, "chunk_hint", None)
        step = max(1, self.settings.chunk or hint or self.settings.chunk_size)
        for start in range(0, len(todo), step):
            if not self.hold():
                return False
            chunk = todo[start : start + step]
            for x, ev in zip(chunk, self.evaluator.map(chunk), strict=True):
                self.cache[x] = ev
                self.counters["evaluations"] += 1
                if not ev.ok:
                    self.counters["failures"] += 1
                    self.failure_messages[ev.message] += 1
                    log.info("evaluation failed at %s: %s", x, ev.message)
        return True

    def evaluate_invalid(self, population: list) -> bool:
        invalid = [ind for ind in population if not ind.fitness.valid]
        if not self.evaluate_designs([_key(ind) for ind in invalid]):
            return False
        for ind in invalid:
            ind.fitness.values = (float(self.cache[_key(ind)].fitness),)
        return True

    def ok(self, ind) -> bool:
        return self.cache[_key(ind)].ok

    # -- variation ------------------------------------------------------------------

    def repaired(self, x) -> list[float]:
        z = np.clip(np.asarray(x, dtype=float), self.lower, self.upper)
        return [float(v) for v in self.problem.repair(z)]

    def random_individual(self):
        box = zip(self.lower, self.upper, strict=True)
        return creator.Individual(self.repaired([self.rng.uniform(lo, up) for lo, up in box]))

    def initial_generation(self) -> bool:
        """Draw and evaluate the initial population; False if stopped.

        Draws whose evaluation failed are redrawn up to ``init_resample``
        times: in the central problem about half of the box gives invalid
        centroid lines, which fail in milliseconds, and a start from valid
        designs only is worth far more than those evaluations cost.
        """
        keep = []
        start = getattr(self.problem, "start", None)
        if self.settings.seed_start and start is not None:
            keep = [creator.Individual(self.repaired(start))]
        population = self.draw_population(keep)
        if population is None:
            return False
        self.population = population
        return True

    def draw_population(self, keep: list, draw=None) -> list | None:
        """``keep`` plus designs from ``draw()`` (default: uniform in the box)
        up to the population size, evaluated, failed draws redrawn; None if stopped."""
        draw = draw or self.random_individual
        population = list(keep) + [draw() for _ in range(self.settings.population - len(keep))]
        if not self.evaluate_invalid(population):
            return None
        for _ in range(self.settings.init_resample):
            bad = [i for i, ind in enumerate(population) if i >= len(keep) and not self.ok(ind)]
            if not bad:
                break
            for i in bad:
                population[i] = draw()
            if not self.evaluate_invalid(population):
                return None
        return population

    def individual_near(self, centre) -> list:
        """A repaired design drawn normally about ``centre``, standard deviation
        ``restart_spread`` of the box in every variable."""
        c = np.asarray(centre, dtype=float)
        step = self.settings.restart_spread * (self.upper - self.lower)
        z = np.array([self.rng.gauss(0.0, 1.0) for _ in range(len(c))])
        return creator.Individual(self.repaired(c + step * z))

    # -- restarts ---------------------------------------------------------------

    def restart_due(self) -> bool:
        """True when the last generation's spread fell below ``restart_diversity``."""
        threshold = self.settings.restart_diversity
        if threshold <= 0 or not self.history:
            return False
        spread = self.history[-1].diversity
        return spread is not None and spread < threshold

    def restart(self) -> bool:
        """Keep the elite, reseed the rest about the best design; False if stopped.

        A collapsed population is copies of its best, so crossover has nothing
        to combine and only the rare mutation moves; a cloud of designs about
        the best (``restart_spread`` of the box) gives crossover material
        again, and the elite is never lost. Measured on 30-variable spheres:
        reseeding uniformly in the box instead made the AGA worse than no
        restart at all (docs/optimizer.md).
        """
        keep = [self.toolbox.clone(ind) for ind in self.hof[: max(1, self.settings.elite)]]
        centre = _key(self.hof[0])
        population = self.draw_population(keep, lambda: self.individual_near(centre))
        if population is None:
            return False
        self.counters["restarts"] += 1
        log.info("restart %d at generation %d: spread %.3g below %.3g",
                 self.counters["restarts"], self.generation + 1, self.history[-1].diversity,
                 self.settings.restart_diversity)
        self.population = population
        return True

    def next_generation(self) -> tuple[bool, float | None, float | None]:
        """Make and evaluate the next population: (done, mean pc, mean pm);
        done is False when stopped before the generation was complete."""
        if self.restart_due():
            return self.restart(), None, None
        offspring, pc_mean, pm_mean = self.vary(self.population)
        if not self.evaluate_invalid(offspring):
            return False, None, None
        self.population = offspring
        return True, pc_mean, pm_mean

    def vary(self, population: list) -> tuple[list, float, float]:
        """Selection, adaptive crossover and mutation, repair: the next
        generation's non-elite part, with the mean pc and pm used."""
        s, tb = self.settings, self.toolbox
        stats = population_stats(
            [ind.fitness.values[0] for ind in population], [self.ok(ind) for ind in population]
        )
        n = s.population - s.elite
        pcs: list[float] = []
        pms: list[float] = []
        with _deap_random(self.rng):
            offspring = [tb.clone(ind) for ind in tb.select(population, n)]
            # the parents' fitness decides pc and pm (offspring have none yet)
            parents = [(ind.fitness.values[0], self.ok(ind)) for ind in offspring]
            for i in range(1, n, 2):
                # the better parent of the pair; a successful one beats a failed one
                f_pair, ok_pair = min(parents[i - 1], parents[i], key=lambda p: (not p[1], p[0]))
                pc = crossover_probability(f_pair, ok_pair, stats, s.k1, s.k3, s.converged_tol)
                pcs.append(pc)
                if random.random() < pc:
                    tb.mate(offspring[i - 1], offspring[i])
                    del offspring[i - 1].fitness.values, offspring[i].fitness.values
            for i, ind in enumerate(offspring):
                pm = mutation_probability(
                    *parents[i], stats, s.k2, s.k4, s.pm_floor, s.converged_tol
                )
                pms.append(pm)
                if random.random() < pm:
                    before = list(ind)
                    tb.mutate(ind)
                    if list(ind) != before:
                        del ind.fitness.values
        for ind in offspring:
            if not ind.fitness.valid:
                ind[:] = self.repaired(ind)
        elites = [tb.clone(ind) for ind in self.hof[: s.elite]]
        mean = lambda v: float(np.mean(v)) if v else None  # noqa: E731
        return elites + offspring, mean(pcs), mean(pms)

    # -- records ------------------------------------------------------------------

    def record(self, pc_mean: float | None, pm_mean: float | None) -> GenerationRecord:
        fits = np.array([ind.fitness.values[0] for ind in self.population])
        oks = np.array([self.ok(ind) for ind in self.population])
        good = fits[oks]
        spread, distinct = population_diversity(
            [_key(ind) for ind in self.population], self.lower, self.upper)
        best = self.hof[0]
        best_ev = self.cache[_key(best)]
        rec = GenerationRecord(
            generation=self.generation,
            best=float(best.fitness.values[0]),
            best_errors=dict(best_ev.errors),
            best_x=_key(best),
            gen_best=float(good.min()) if good.size else None,
            mean=float(good.mean()) if good.size else None,
            std=float(good.std()) if good.size else None,
            n_ok=int(oks.sum()),
            evaluations=self.counters["evaluations"],
            failures=self.counters["failures"],
            cache_hits=self.counters["cache_hits"],
            pc_mean=pc_mean,
            pm_mean=pm_mean,
            wall_time=self.wall_time(),
            diversity=spread,
            distinct=distinct,
            sigma=self.step_size(),
            restarts=self.counters["restarts"],
        )
        self.history.append(rec)
        return rec

    def step_size(self) -> float | None:
        """The search distribution's step size (None for the AGA)."""
        return None

    def report(self, rec: GenerationRecord) -> None:
        s = self.settings
        done = rec.generation - self.session_start_generation
        elapsed = time.perf_counter() - self.t_start
        remaining = max(0, s.generations - rec.generation)
        eta = elapsed / done * remaining if done > 0 else float("nan")
        best_ev = self.cache[rec.best_x]
        log.info(
            "generation %d/%d: best %.4g %% mean %s evaluations %d failures %d "
            "diversity %.3g distinct %d%s",
            rec.generation,
            s.generations,
            100 * rec.best,
            "-" if rec.mean is None else f"{100 * rec.mean:.4g} %",
            rec.evaluations,
            rec.failures,
            rec.diversity,
            rec.distinct,
            "" if rec.sigma is None else f" sigma {rec.sigma:.3g}",
        )
        self.state.report(
            GenerationReport(
                generation=rec.generation,
                generations=s.generations,
                best_fitness=rec.best,
                best_errors=dict(rec.best_errors),
                mean_fitness=float("nan") if rec.mean is None else rec.mean,
                evaluations=rec.evaluations,
                failures=rec.failures,
                wall_time=rec.wall_time,
                best_x=rec.best_x,
                best_evaluation=best_ev,
                best_design=self.problem.describe(np.asarray(rec.best_x)),
                eta=eta,
                diversity=rec.diversity,
                distinct=rec.distinct,
                restarts=rec.restarts,
            )
        )

    def finish_generation(self, pc_mean, pm_mean) -> None:
        self.hof.update(self.population)
        rec = self.record(pc_mean, pm_mean)
        if self.settings.checkpoint:
            self.save(self.settings.checkpoint)
        self.report(rec)

    def best(self) -> tuple[tuple[float, ...], Evaluation]:
        """The best design so far, also when cancelled before a full generation."""
        if len(self.hof):
            x = _key(self.hof[0])
            return x, self.cache[x]
        if self.cache:
            x = min(self.cache, key=lambda k: (not self.cache[k].ok, self.cache[k].fitness))
            return x, self.cache[x]
        x = tuple(self.repaired(0.5 * (self.lower + self.upper)))
        return x, failed(self.problem, "cancelled before any evaluation")


def run(
    problem: Problem,
    settings: AGASettings | None = None,
    state: State | None = None,
    *,
    resume: str | None = None,
    map_fn: MapFn | None = None,
) -> RunResult:
    """Minimise ``problem`` with the adaptive GA, or with CMA-ES when
    ``settings.method == "cmaes"`` (studio.optimize.cmaes); returns when done
    or cancelled.

    ``state`` receives a :class:`GenerationReport` after every generation and
    is polled for cancel/pause between evaluation chunks (default: a fresh
    :class:`RunState`). ``resume`` is a checkpoint path: the run continues it
    (taking the search-shaping settings, population size, seed, constants,
    from the checkpoint) up to ``settings.generations``. ``map_fn`` replaces
    the process pool with any order-preserving ``map(fn, iterable)``.
    """
    settings = settings or AGASettings()
    search_class = _Search
    state = state if state is not None else RunState()
    checkpoint = None
    if resume is not None:
        checkpoint = load_checkpoint(resume)
        check_problem(checkpoint, problem)
        stored = AGASettings.from_dict(checkpoint.settings)
        if any(getattr(stored, f) != getattr(settings, f)
               for f in ("population", "seed", "method")):
            log.warning("resuming with the checkpoint's method, population and seed")
        settings = settings.with_algorithm_of(stored)
    if settings.method == "cmaes":
        from studio.optimize.cmaes import CMASearch

        search_class = CMASearch
    workers = 1 if map_fn is not None else settings.n_workers
    cancelled = False
    if settings.scheduler is not None and map_fn is None:
        evaluator = ClusterEvaluator(problem, settings.scheduler, settings.batch)
    else:
        evaluator = Evaluator(problem, workers, map_fn, settings.mp_context, settings.in_process)
    search = None
    try:
        with evaluator:
            search = search_class(problem, settings, state, evaluator, checkpoint)
            best_x, best_ev, refined, cancelled = _drive(search, settings, state, checkpoint)
    except ClusterLostError as exc:
        raise ClusterLostError(_stopped_note(str(exc), search, settings)) from None

    return RunResult(
        best_x=best_x,
        best_evaluation=best_ev,
        best_design=problem.describe(np.asarray(best_x)),
        names=tuple(problem.names),
        history=list(search.history),
        evaluations=search.counters["evaluations"],
        failures=search.counters["failures"],
        wall_time=search.wall_time(),
        cancelled=cancelled,
        settings=settings.to_dict(),
        refined=refined,
        failure_messages=dict(search.failure_messages),
    )


def _stopped_note(message: str, search: _Search | None, settings: AGASettings) -> str:
    """``message`` with where the stopped run can be continued from."""
    done = -1 if search is None else search.generation
    if done < 0:
        return f"{message}; the run stopped before its first generation was complete"
    if not settings.checkpoint:
        return f"{message}; the run stopped after generation {done} (no checkpoint was asked for)"
    return (f"{message}; the run stopped after generation {done}: --resume "
            f"{settings.checkpoint} continues it, on this machine too")


def _drive(search: _Search, settings: AGASettings, state: State, checkpoint):
    """The generations and the refinement: (best x, its evaluation, refinement, cancelled)."""
    cancelled = False
    if checkpoint is None:
        if search.initial_generation():
            search.generation = 0
            search.finish_generation(None, None)
        else:
            cancelled = True
    for gen in range(search.generation + 1, settings.generations + 1):
        # pause and cancel also between generations that need no new
        # evaluation (all cached), which would otherwise never look
        if cancelled or not search.hold():
            cancelled = True
            break
        done, pc_mean, pm_mean = search.next_generation()
        if not done:
            cancelled = True
            break
        search.generation = gen
        search.finish_generation(pc_mean, pm_mean)

    best_x, best_ev = search.best()
    refined: Refinement | None = None
    if settings.refine and not cancelled and best_ev.ok:
        refined, x, ev = _refine(search, best_x, best_ev)
        if refined.kept and ev is not None:
            best_x, best_ev = x, ev
        cancelled = state.cancelled()
    return best_x, best_ev, refined, cancelled


def _refine(search: _Search, x0, ev0) -> tuple[Refinement, tuple[float, ...], Evaluation | None]:
    def evaluate(x: tuple[float, ...]) -> Evaluation:
        # serial, through the same evaluator: workers are warm, the GUI
        # process never has to load the solver
        search.evaluate_designs([x])
        return search.cache[x] if x in search.cache else failed(search.problem, "cancelled")

    s = search.settings
    summary, x, ev = local_refine(
        search.problem,
        x0,
        ev0.fitness,
        evaluate,
        method=s.refine_method,
        budget=s.refine_budget,
        cancelled=search.state.cancelled,
    )
    log.info(
        "refinement (%s, %d evaluations): %.4g %% -> %.4g %%%s",
        summary.method,
        summary.evaluations,
        100 * summary.before,
        100 * summary.after,
        "" if summary.kept else " (not kept)",
    )
    return summary, x, ev
