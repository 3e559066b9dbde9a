"""What a run returns: the per-generation history and the best design."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

from studio.optimize.problem import Evaluation, _jsonable


@dataclass(frozen=True)
class GenerationRecord:
    """One generation of the history. Everything but ``wall_time`` is a
    deterministic function of the seed, so histories can be compared exactly."""

    generation: int
    best: float  # δ̄ of the best design so far (hall of fame)
    best_errors: dict[str, float]
    best_x: tuple[float, ...]
    gen_best: float | None  # best δ̄ within this generation (None when all failed)
    mean: float | None  # mean δ̄ of this generation's successful designs
    std: float | None
    n_ok: int  # successful individuals in this generation
    evaluations: int  # cumulative problem evaluations
    failures: int  # cumulative failed evaluations
    cache_hits: int  # cumulative designs answered from the cache
    pc_mean: float | None  # mean adaptive crossover probability used (None at 0)
    pm_mean: float | None  # mean adaptive mutation probability
    wall_time: float  # s since the start of the run
    # added later, so with defaults: a history from an older checkpoint loads
    diversity: float | None = None  # spread of this generation (studio.optimize.diversity)
    distinct: int | None = None  # different designs in this generation
    sigma: float | None = None  # CMA-ES step size after this generation (box units)
    restarts: int = 0  # cumulative restarts of the search (restart_diversity)

    def to_dict(self) -> dict:
        return _jsonable(asdict(self))

    def deterministic(self) -> dict:
        """The record without its wall time, for exact comparisons."""
        d = asdict(self)
        d.pop("wall_time")
        return d


@dataclass(frozen=True)
class Refinement:
    """The local search after the GA."""

    method: str
    before: float  # δ̄ of the GA's best
    after: float  # best δ̄ the local search found
    evaluations: int
    kept: bool  # True when it lowered δ̄ and replaced the GA's best
    x_before: tuple[float, ...]
    x_after: tuple[float, ...]
    message: str = ""

    def to_dict(self) -> dict:
        return _jsonable(asdict(self))


@dataclass(frozen=True)
class RunResult:
    """The outcome of :func:`studio.optimize.run`."""

    best_x: tuple[float, ...]
    best_evaluation: Evaluation
    best_design: dict  # problem.describe(best_x)
    names: tuple[str, ...]
    history: list[GenerationRecord]
    evaluations: int
    failures: int
    wall_time: float  # s
    cancelled: bool
    settings: dict
    refined: Refinement | None = None
    failure_messages: dict[str, int] = field(default_factory=dict)  # message -> count

    @property
    def best_fitness(self) -> float:
        return float(self.best_evaluation.fitness)

    @property
    def generations_done(self) -> int:
        return self.history[-1].generation if self.history else -1

    def to_dict(self) -> dict:
        return {
            "best": {
                "x": list(self.best_x),
                "variables": dict(zip(self.names, self.best_x, strict=True)),
                "design": _jsonable(self.best_design),
                "evaluation": self.best_evaluation.to_dict(),
            },
            "names": list(self.names),
            "history": [r.to_dict() for r in self.history],
            "generations_done": self.generations_done,
            "evaluations": self.evaluations,
            "failures": self.failures,
            "failure_messages": dict(self.failure_messages),
            "wall_time": self.wall_time,
            "cancelled": self.cancelled,
            "settings": _jsonable(self.settings),
            "refined": None if self.refined is None else self.refined.to_dict(),
        }
