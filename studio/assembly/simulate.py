"""Simulate the buckling assembly of a design and measure how well it hits the target.

``simulate(design)`` is the one pure function the CLI, the GUI's live solve and
the optimizer's fitness all call: build the design (target ribbons, precursor,
loads), solve ribbon 0 with the co-rotational solver, turn the result into
the n assembled ribbons, and compute the errors of eqs. 9-12 at the nodes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from studio.assembly.errors import PAPER_WEIGHTS, ShapeErrors, shape_errors
from studio.assembly.frame import ribbon_model
from studio.assembly.warm import transfer
from studio.design.central import CentralDesign
from studio.design.document import DesignDocument
from studio.design.ribbons import DesignBuild, build_central
from studio.design.surfaces import resolve_surface
from studio.geometry.errors import StudioInputError
from studio.mechanics.model import FrameModel
from studio.mechanics.results import Solution, SolverError
from studio.mechanics.solver import Options, solve


class SimulationError(StudioInputError, RuntimeError):
    """A design that cannot be built or assembled; ``stage`` is "design" or "solver"."""

    def __init__(self, message: str, stage: str, load_fraction: float | None = None):
        super().__init__(message)
        self.stage = stage
        self.load_fraction = load_fraction


@dataclass(frozen=True)
class AssembledRibbon:
    """One assembled ribbon at its nodes (mm): positions, section frames, width."""

    index: int
    points: np.ndarray  # (N+1, 3)
    triads: np.ndarray  # (N+1, 3, 3), columns e1, e2, e3
    width: np.ndarray  # (N+1,) w'(S)
    u1: np.ndarray  # (N+1,) out-of-plane displacement U1 = X (the precursor lies on X = 0)


@dataclass(frozen=True)
class Simulation:
    """A design, its frame model, the solver's answer and the shape errors."""

    design: CentralDesign
    build: DesignBuild
    model: FrameModel
    solution: Solution
    ribbons: tuple[AssembledRibbon, ...]
    errors: ShapeErrors
    weights: tuple[float, float, float]

    @property
    def max_strain(self) -> float:
        """Largest fibre strain over all elements (axial + bending), dimensionless."""
        return float(np.max(self.solution.max_strain))

    @property
    def stable(self) -> bool:
        return bool(self.solution.stable)

    @property
    def elastic_strain(self) -> float:
        """The material's elastic-limit strain (dimensionless), e.g. 0.03 for polyimide."""
        return float(self.design.material.elastic_strain)

    @property
    def elastic(self) -> bool:
        """Whether the largest fibre strain stays within the material's elastic range."""
        return self.max_strain <= self.elastic_strain

    @property
    def warnings(self) -> list[str]:
        """One line per reason the result is not to be trusted as it stands."""
        out = []
        if not self.elastic:
            out.append(
                f"the largest fibre strain {100 * self.max_strain:.3g} % leaves the elastic "
                f"range of the material (material.elastic_strain {100 * self.elastic_strain:.3g}"
                " %): the ribbon would yield, and the linear elastic model no longer holds"
            )
        return out


def _rotation_x(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _assembled(build: DesignBuild, sol: Solution) -> tuple[AssembledRibbon, ...]:
    o = np.array([0.0, *build.center])
    width = build.ribbons[0].precursor.width
    out = []
    for rib in build.ribbons:
        R = _rotation_x(rib.angle)
        pts = (sol.positions - o) @ R.T + o
        tri = np.einsum("ij,njk->nik", R, sol.triads)
        out.append(AssembledRibbon(rib.index, pts, tri, width, pts[:, 0].copy()))
    return tuple(out)


def document_weights(doc: DesignDocument) -> tuple[float, float, float]:
    """The (w_C, w_e3, w_e1) weights of a project's error measure."""
    w = doc.weights
    return (float(w["w_C"]), float(w["w_e3"]), float(w["w_e1"]))


def simulate(
    design: CentralDesign | DesignDocument,
    *,
    surface=None,
    start: Simulation | Solution | None = None,
    options: Options | None = None,
    weights: tuple[float, float, float] | None = None,
) -> Simulation:
    """Build, assemble and measure a central design (mm, MPa, rad).

    ``design``: the strategy design, or a whole project document (whose error
    weights then apply unless ``weights`` is given; default the paper's).
    ``start``: a previous Simulation (best: its deformation is carried onto
    the new precursor, see studio.assembly.warm) or Solution of a nearby
    design with the same mesh, to warm-start the solver (it falls back to the
    full path when the warm start does not converge to an accepted state).
    Raises SimulationError naming the stage that failed.
    """
    if isinstance(design, DesignDocument):
        if weights is None:
            weights = document_weights(design)
        design = design.design
    if weights is None:
        weights = PAPER_WEIGHTS
    try:
        if surface is None:
            surface = resolve_surface(design.surface)
        build = build_central(design, surface)
    except StudioInputError as exc:  # DesignError, or a SurfaceError from a lazy query
        raise SimulationError(str(exc), "design") from exc
    rib0 = build.ribbons[0]
    model = ribbon_model(rib0, design.material)
    warm = start.solution if isinstance(start, Simulation) else start
    if isinstance(start, Simulation):
        # carry the last shape's local deformation onto the new precursor
        warm = transfer(start.solution, start.model, model) or warm
    if warm is not None and warm.n_nodes != model.n_nodes:
        warm = None
    try:
        sol = solve(model, options, start=warm)
    except SolverError as exc:
        raise SimulationError(f"the assembly did not converge: {exc}", "solver",
                              exc.load_fraction) from exc
    t = rib0.target
    errors = shape_errors(
        t.S, t.points, t.e1, t.e3,
        sol.positions, sol.triads[:, :, 0], sol.triads[:, :, 2],
        center=np.array([0.0, *build.center]), weights=weights,
        target_theta=t.theta, target_kappa_star=t.kappa1_star,
    )
    return Simulation(design, build, model, sol, _assembled(build, sol), errors, tuple(weights))
