"""Settings of one optimisation run (the AGA or CMA-ES): plain, picklable,
JSON-able data."""

from __future__ import annotations

import math
import numbers
import os
from dataclasses import asdict, dataclass, fields, replace

import numpy as np

#: the fields that shape the search itself; a resumed run takes these from its
#: checkpoint so that it continues exactly the run that wrote it
ALGORITHM_FIELDS = (
    "population",
    "seed",
    "k1",
    "k2",
    "k3",
    "k4",
    "pm_floor",
    "converged_tol",
    "eta_crossover",
    "eta_mutation",
    "tournament",
    "init_resample",
    "elite",
    "method",
    "restart_diversity",
    "restart_spread",
    "cma_sigma",
    "seed_start",
)

#: the search methods: the paper's adaptive GA, and CMA-ES (studio.optimize.cmaes)
METHODS = ("aga", "cmaes")


#: upper bounds: each keeps a run's memory and process count sane (a
#: population is held with its evaluation cache; every worker is a process
#: of ~150 MB with the solver loaded). The paper's run is 50 x 50 on 2 workers.
MAX_POPULATION = 10_000
MAX_GENERATIONS = 100_000
MAX_WORKERS = 256
MAX_REFINE_BUDGET = 100_000


_OPTIONAL_INT = ("workers", "chunk", "batch")
_OPTIONAL_BOOL = ("in_process",)


def _is_int(v) -> bool:
    # numbers.Integral: numpy integers too; bool is an int to Python, not here
    return isinstance(v, numbers.Integral) and not isinstance(v, (bool, np.bool_))


@dataclass(frozen=True)
class AGASettings:
    """Parameters of a run; the defaults are the paper's AGA (50 x 50)."""

    population: int = 50
    generations: int = 50  # generations after the initial population
    seed: int = 1
    workers: int | None = None  # None: os.cpu_count()
    # None: evaluate in this process exactly when workers == 1; False: always
    # in worker processes (a GUI keeps the solves off its own process)
    in_process: bool | None = None
    # Srinivas & Patnaik's constants (see studio.optimize.adaptive)
    k1: float = 1.0
    k2: float = 0.5
    k3: float = 1.0
    k4: float = 0.5
    pm_floor: float = 0.005
    converged_tol: float = 1e-12
    # distribution indices of SBX crossover and polynomial mutation: ~15-20
    # keeps children near their parents, as is usual for a few real variables
    eta_crossover: float = 15.0
    eta_mutation: float = 20.0
    tournament: int = 3
    # redraws of initial designs whose evaluation failed (invalid designs)
    init_resample: int = 5
    elite: int = 1  # best individuals copied unchanged into the next generation
    checkpoint: str | None = None  # path written after every generation
    refine: bool = False  # local search from the GA's best, kept only if better
    refine_method: str = "Nelder-Mead"  # or "Powell"
    refine_budget: int = 60  # evaluations of the local search
    # evaluations sent to the map at a time; cancel and pause are checked
    # between chunks. None: 2 per worker
    chunk: int | None = None
    mp_context: str = "spawn"  # or "forkserver"; never "fork" (a GUI parent's Qt)
    method: str = "aga"  # or "cmaes"
    # restart (keep the elite, reseed the rest about the best design) when a
    # generation's spread (studio.optimize.diversity, box units) falls below
    # this; 0: never
    restart_diversity: float = 0.0
    restart_spread: float = 0.1  # standard deviation of the reseeded designs, box units
    # CMA-ES: initial step size as a fraction of the box (a uniform draw in
    # the box has a spread of 0.29 per variable)
    cma_sigma: float = 0.3
    # the problem's own design (its project's variables) is one of the initial
    # population, so a run never ends worse than where the designer started
    seed_start: bool = False
    # a running Dask scheduler (tcp://HOST:8786) evaluates instead of local
    # processes (studio.optimize.cluster); results are the same either way
    scheduler: str | None = None
    # designs per Dask task; None: studio.optimize.cluster.DEFAULT_BATCH
    batch: int | None = None

    def __post_init__(self) -> None:
        self._check_types()
        for name in ("k1", "k2", "k3", "k4", "pm_floor", "converged_tol"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)!r}")
        for name in ("eta_crossover", "eta_mutation"):
            if not 0.0 < getattr(self, name) <= 1000.0:
                raise ValueError(f"{name} must be in (0, 1000], got {getattr(self, name)!r}")
        if self.population < 2:
            raise ValueError("population must be at least 2")
        if self.population > MAX_POPULATION:
            raise ValueError(f"population must be at most {MAX_POPULATION}, got {self.population}")
        if self.generations < 0:
            raise ValueError("generations must be >= 0")
        if self.generations > MAX_GENERATIONS:
            raise ValueError(
                f"generations must be at most {MAX_GENERATIONS}, got {self.generations}")
        if self.workers is not None and self.workers > MAX_WORKERS:
            raise ValueError(f"workers must be at most {MAX_WORKERS}, got {self.workers}")
        if not 0 <= self.refine_budget <= MAX_REFINE_BUDGET:
            raise ValueError(f"refine_budget must be in [0, {MAX_REFINE_BUDGET}]")
        if self.chunk is not None and self.chunk < 1:
            raise ValueError("chunk must be >= 1")
        if self.batch is not None and not 1 <= self.batch <= MAX_POPULATION:
            raise ValueError(f"batch must be in [1, {MAX_POPULATION}], got {self.batch}")
        if self.scheduler is not None:
            from studio.optimize.cluster import check_address

            object.__setattr__(self, "scheduler", check_address(self.scheduler))
        if not 0 <= self.elite < self.population:
            raise ValueError("elite must be in [0, population)")
        if self.init_resample < 0:
            raise ValueError("init_resample must be >= 0")
        if self.tournament < 1:
            raise ValueError("tournament size must be >= 1")
        if self.workers is not None and self.workers < 1:
            raise ValueError("workers must be >= 1")
        if self.in_process and self.n_workers > 1:
            raise ValueError("in_process needs workers == 1")
        if self.refine_method not in ("Nelder-Mead", "Powell"):
            raise ValueError("refine_method must be 'Nelder-Mead' or 'Powell'")
        if self.mp_context not in ("spawn", "forkserver"):
            raise ValueError("mp_context must be 'spawn' or 'forkserver'")
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {', '.join(METHODS)}, got {self.method!r}")
        if not 0.0 <= self.restart_diversity < 1.0:
            raise ValueError(
                f"restart_diversity must be in [0, 1), got {self.restart_diversity!r}")
        if not 0.0 < self.restart_spread <= 1.0:
            raise ValueError(f"restart_spread must be in (0, 1], got {self.restart_spread!r}")
        if not 0.0 < self.cma_sigma <= 1.0:
            raise ValueError(f"cma_sigma must be in (0, 1], got {self.cma_sigma!r}")

    def _check_types(self) -> None:
        """Every field of the kind its default has: settings also come from
        checkpoint files, and a string where a number belongs would fail
        deep inside the run instead of here."""
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in _OPTIONAL_INT:
                ok = v is None or _is_int(v)
            elif f.name in _OPTIONAL_BOOL:
                ok = v is None or isinstance(v, (bool, np.bool_))
            elif f.name in ("checkpoint", "scheduler"):
                ok = v is None or isinstance(v, str)
            elif isinstance(f.default, bool):
                ok = isinstance(v, (bool, np.bool_))
            elif isinstance(f.default, int):
                ok = _is_int(v)
            elif isinstance(f.default, float):
                ok = (isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_))
                      and math.isfinite(v))
            else:
                ok = isinstance(v, type(f.default))
            if not ok:
                raise ValueError(f"{f.name} has the wrong type or value: {v!r}")

    @property
    def n_workers(self) -> int:
        """The number of evaluation processes (1: in-process)."""
        return self.workers if self.workers is not None else max(1, os.cpu_count() or 1)

    @property
    def chunk_size(self) -> int:
        return self.chunk if self.chunk is not None else 2 * self.n_workers

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> AGASettings:
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in names})

    def with_algorithm_of(self, other: AGASettings) -> AGASettings:
        """These settings with the search-shaping fields taken from ``other``."""
        return replace(self, **{name: getattr(other, name) for name in ALGORITHM_FIELDS})
