"""The inverse-design problem of any strategy (paper eqs. 12, 17 and 21).

The strategy (studio.design.strategy) names the variables, their bounds and
repair, and maps variables to a design: for the central strategy the sample
point A = (y_A, z_A) (B = -A) and optionally the widths (w1, w2) or the k
controls of a width profile; for the
general caged strategy the representatives of the cutting lines' sample
points under the surface's mirrors and optionally each ribbon's widths.
Designs that cannot be built (a centroid that leaves D, cusps or crosses
itself; cutting lines that cross) are penalised, never solved.

Evaluations are cold solves (no warm start), so a fitness depends only on the
variables, whichever worker computes it and in whatever order.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from studio.design.document import DesignDocument, load_source
from studio.design.errors import DesignError
from studio.design.strategy import strategy_of
from studio.design.surfaces import resolve_surface, surface_spec
from studio.optimize.problem import Evaluation, failed

#: fitness of a design that cannot be built or assembled (1000 %)
PENALTY = 10.0


@dataclass
class DesignProblem:
    """Box-bounded design problem of a project's strategy; picklable plain data."""

    document: DesignDocument
    widths: bool = False
    penalty: float = PENALTY

    def __post_init__(self) -> None:
        surface = resolve_surface(self.document.design.surface)
        space = strategy_of(self.document.design).variables(
            self.document.design, surface, self.widths)
        self.space = space
        self.names = space.names
        self.lower = space.lower
        self.upper = space.upper
        self._surface = None

    def __getstate__(self):
        # the surface is rebuilt in each worker: compiled expressions hold closures
        state = dict(self.__dict__)
        state["_surface"] = None
        return state

    @property
    def surface(self):
        if self._surface is None:
            self._surface = resolve_surface(self.document.design.surface)
        return self._surface

    @property
    def start(self) -> np.ndarray:
        """The document's own design as variables (a seed for the search)."""
        return self.space.start

    def repair(self, x: np.ndarray) -> np.ndarray:
        """Clip to the box and pull sample points into D (the strategy's repair)."""
        d = self.document.design
        return strategy_of(d).repair(d, self.surface, self.space, x)

    def design_at(self, x: np.ndarray):
        """The design of variables x (mm, rad; widths dimensionless)."""
        d = self.document.design
        return strategy_of(d).design_at(d, self.surface, self.space, x)

    def evaluate(self, x: np.ndarray) -> Evaluation:
        """delta-bar (the mean over ribbons, eq. 21) at x; the penalty if it fails."""
        from studio.assembly.simulate import SimulationError, document_weights, simulate

        t0 = time.perf_counter()
        try:
            design = self.design_at(x)
            sim = simulate(design, surface=self.surface, weights=document_weights(self.document))
        except (DesignError, SimulationError) as exc:
            return failed(self, str(exc), wall_time=time.perf_counter() - t0)
        e = sim.errors
        extra = {
            "max_strain": sim.max_strain,
            "stable": sim.stable,
            "iterations": sim.solution.path.total_iterations,
            "wall_time": time.perf_counter() - t0,
        }
        if len(sim.build.solved) > 1:
            extra["ribbon_delta"] = [float(r.delta) for r in sim.ribbon_errors]
        return Evaluation(fitness=float(e.delta), errors=e.to_dict(), extra=extra)

    def identity(self) -> dict:
        """Everything besides the variables that sets a fitness, as JSON data:
        the surface (as named and as resolved), strategy settings, material,
        mesh, error weights and which widths are variables. A checkpoint is
        resumed only on a problem of the same identity."""
        d = self.document.to_dict()
        strategy = dict(d["strategy"])
        # the variables are replaced in every evaluation: their start values
        # in the document do not change a fitness
        for key in ("points", "cuts"):
            if key in strategy:
                strategy[key] = "variables"
        if self.widths:
            strategy["widths"] = "variables"
            if strategy.get("width_profile") is not None:
                strategy["widths"] = None
                strategy["width_profile"] = f"{len(strategy['width_profile'])} variables"
        return {
            "surface": d["surface"],
            "surface_spec": surface_spec(self.surface, d["surface"]),
            "strategy": strategy,
            "material": d["material"],
            "mesh": d["mesh"],
            "weights": d["weights"],
        }

    def describe(self, x: np.ndarray) -> dict:
        """The design variables as JSON data."""
        return strategy_of(self.document.design).describe(self.space, x)


#: the central strategy's problem, under the name older code and checkpoints know
CentralProblem = DesignProblem


def build_problem(source: str, widths: bool = False, elements: int | None = None,
                  width_profile: str | tuple[float, ...] | None = None,
                  controls: int | None = None,
                  min_width: float | None = None) -> DesignProblem:
    """The problem for a preset name or a project file (DesignError if bad).

    ``width_profile`` "moment" starts from the closed form (studio.design.profile)
    with ``controls`` values (default 8), a tuple from those values; either
    makes the k controls variables (``widths`` implied). ``min_width`` (mm)
    sets the design's minimum width first.
    """
    doc = load_source(source)
    over = {}
    if elements is not None:
        over["elements"] = elements
    if min_width is not None:
        over["min_width"] = min_width
    if width_profile is not None:
        if doc.design.strategy != "central":
            raise DesignError("a width profile applies to the central strategy")
        over["widths"] = None
        if not isinstance(width_profile, str):
            over["width_profile"] = tuple(width_profile)
    if over:
        doc = dataclasses.replace(doc, design=dataclasses.replace(doc.design, **over))
    if isinstance(width_profile, str):
        from studio.design.profile import DEFAULT_CONTROLS, moment_profile

        if width_profile != "moment":
            raise DesignError(f"width profile must be 'moment' or values, got {width_profile!r}")
        d = doc.design
        profile = moment_profile(d, resolve_surface(d.surface),
                                 DEFAULT_CONTROLS if controls is None else controls)
        doc = dataclasses.replace(doc, design=dataclasses.replace(d, width_profile=profile))
    return DesignProblem(doc, widths=widths or width_profile is not None)


def best_document(problem: DesignProblem, x: np.ndarray) -> DesignDocument:
    """The project (design document) of the design at x: its file re-solves to
    the fitness the optimizer found (``studio solve FILE``)."""
    return dataclasses.replace(problem.document, design=problem.design_at(x))


def solve_document(problem: DesignProblem, x: np.ndarray) -> dict:
    """The full `studio solve` document of the design at x."""
    from studio.assembly.report import solve_document as _solve_document
    from studio.assembly.simulate import document_weights, simulate

    doc = dataclasses.replace(problem.document, design=problem.design_at(x))
    sim = simulate(doc.design, surface=problem.surface, weights=document_weights(doc))
    return _solve_document(doc, sim, problem.surface)
