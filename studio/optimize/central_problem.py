"""The inverse-design problem of the central strategy (paper eqs. 12 and 17).

Variables: the sample point A = (y_A, z_A) of the L half (B = -A), and with
``widths`` the normalised widths (w1, w2) of Sec. 2.5.1. A and -A give
different ribbons (L->A->O->-A->R against L->-A->O->A->R), so the design space
is not a quarter disc; the mirror y -> -y of a surface of revolution maps a
ribbon onto its mirror image with the same errors, so the half disc y_A >= 0
holds every distinct design. Points outside D are pulled inside (repair), and
designs whose centroid cusps or crosses itself are penalised, never solved.

Evaluations are cold solves (no warm start), so a fitness depends only on the
variables, whichever worker computes it and in whatever order.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from studio.design.central import WIDTH_MAX, WIDTH_MIN, CentralDesign
from studio.design.document import DesignDocument, load_source
from studio.design.errors import DesignError
from studio.design.surfaces import resolve_surface, surface_spec
from studio.design.validity import repair_points
from studio.optimize.problem import Evaluation, failed

#: fitness of a design that cannot be built or assembled (1000 %)
PENALTY = 10.0


@dataclass
class CentralProblem:
    """Box-bounded central design problem; picklable plain data."""

    document: DesignDocument
    widths: bool = False
    penalty: float = PENALTY

    def __post_init__(self) -> None:
        surface = resolve_surface(self.document.design.surface)
        boundary = np.asarray(surface.domain.boundary, dtype=float)
        c = np.asarray(surface.domain.center, dtype=float)
        names = ["y_A", "z_A"]
        lower = [c[0], boundary[:, 1].min()]
        upper = [boundary[:, 0].max(), boundary[:, 1].max()]
        if self.widths:
            names += ["w1", "w2"]
            lower += [WIDTH_MIN, WIDTH_MIN]
            upper += [WIDTH_MAX, WIDTH_MAX]
        self.names = tuple(names)
        self.lower = np.array(lower, dtype=float)
        self.upper = np.array(upper, dtype=float)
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

    def repair(self, x: np.ndarray) -> np.ndarray:
        """Clip to the box, then pull the sample point into D (2 % margin)."""
        x = np.clip(np.asarray(x, dtype=float), self.lower, self.upper)
        (y, z), = repair_points([x[:2]], self.surface)
        out = x.copy()
        out[:2] = (y, z)
        return out

    def design_at(self, x: np.ndarray) -> CentralDesign:
        """The central design of variables x (mm; widths dimensionless)."""
        x = np.asarray(x, dtype=float)
        over = {"points": ((float(x[0]), float(x[1])),)}
        if self.widths:
            over["widths"] = (float(x[2]), float(x[3]))
        return dataclasses.replace(self.document.design, **over)

    def evaluate(self, x: np.ndarray) -> Evaluation:
        """delta-bar of the assembled design at x; the penalty if it fails."""
        from studio.assembly.simulate import SimulationError, document_weights, simulate

        t0 = time.perf_counter()
        try:
            design = self.design_at(x)
            sim = simulate(design, surface=self.surface, weights=document_weights(self.document))
        except (DesignError, SimulationError) as exc:
            return failed(self, str(exc), wall_time=time.perf_counter() - t0)
        e = sim.errors
        return Evaluation(
            fitness=float(e.delta),
            errors=e.to_dict(),
            extra={
                "max_strain": sim.max_strain,
                "stable": sim.stable,
                "iterations": sim.solution.path.total_iterations,
                "wall_time": time.perf_counter() - t0,
            },
        )

    def identity(self) -> dict:
        """Everything besides the variables that sets a fitness, as JSON data:
        the surface (as named and as resolved), strategy settings, material,
        mesh, error weights and which widths are variables. A checkpoint is
        resumed only on a problem of the same identity."""
        d = self.document.to_dict()
        strategy = dict(d["strategy"])
        # the variables are replaced in every evaluation: their start values
        # in the document do not change a fitness
        strategy["points"] = "variables"
        if self.widths:
            strategy["widths"] = "variables"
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
        x = np.asarray(x, dtype=float)
        out = {"points": [[float(x[0]), float(x[1])]]}
        if self.widths:
            out["widths"] = [float(x[2]), float(x[3])]
        return out


def build_problem(source: str, widths: bool = False, elements: int | None = None) -> CentralProblem:
    """The problem for a preset name or a project file (DesignError if bad)."""
    doc = load_source(source)
    if elements is not None:
        doc = dataclasses.replace(doc, design=dataclasses.replace(doc.design, elements=elements))
    return CentralProblem(doc, widths=widths)


def solve_document(problem: CentralProblem, x: np.ndarray) -> dict:
    """The full `studio solve` document of the design at x."""
    from studio.assembly.report import solve_document as _solve_document
    from studio.assembly.simulate import document_weights, simulate

    doc = dataclasses.replace(problem.document, design=problem.design_at(x))
    sim = simulate(doc.design, surface=problem.surface, weights=document_weights(doc))
    return _solve_document(doc, sim, problem.surface)
