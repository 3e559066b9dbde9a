"""Simulate the buckling assembly of a design and measure how well it hits the target.

``simulate(design)`` is the one pure function the CLI, the GUI's live solve and
the optimizer's fitness all call: build the design through its strategy
(target ribbons, precursor, loads, joints), solve the framework's frame model
with the co-rotational solver (the central strategy: ribbon 0 alone, the
others its rotations), and compute the errors of eqs. 9-12 at the nodes of
every ribbon and their mean over the ribbons (eq. 21).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from studio.assembly.errors import PAPER_WEIGHTS, ShapeErrors, mean_errors, shape_errors
from studio.assembly.framework import framework_model
from studio.assembly.warm import transfer
from studio.design.document import DesignDocument
from studio.design.strategy import FrameworkBuild, strategy_of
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

    design: object  # a strategy's design (CentralDesign, CagedDesign)
    build: FrameworkBuild
    model: FrameModel
    solution: Solution
    ribbons: tuple[AssembledRibbon, ...]
    errors: ShapeErrors  # mean over the ribbons (eq. 21)
    weights: tuple[float, float, float]
    ribbon_errors: tuple[ShapeErrors, ...] = ()  # each ribbon's (same order as ribbons)
    parts: tuple[np.ndarray, ...] = ()  # model node of each node of each solved ribbon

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


def _joint_frame(points: np.ndarray, i: int) -> np.ndarray:
    """Reference section frame [e1, e2, e3] of a flat ribbon at its node i: the
    bisector of its two chords there, as a chain's own node would have it."""
    t = np.zeros(3)
    if i > 0:
        d = points[i] - points[i - 1]
        t += d / np.linalg.norm(d)
    if i < len(points) - 1:
        d = points[i + 1] - points[i]
        t += d / np.linalg.norm(d)
    e3 = t / np.linalg.norm(t)
    e1 = np.array([-1.0, 0.0, 0.0])  # the flat precursor's section normal E1 = -X
    e2 = np.cross(e3, e1)
    return np.column_stack([e1, e2, e3])


def ribbon_triads(build: FrameworkBuild, sol: Solution, parts) -> list[np.ndarray]:
    """Section frames (N_k + 1, 3, 3) of each solved ribbon at its nodes.

    A joint node has one triad in the model (the frame of its first
    element); each ribbon's own section there is the joint's rotation applied
    to that ribbon's reference frame at the node.
    """
    out = [sol.triads[nodes] for nodes in parts]
    slot = {r: k for k, r in enumerate(build.solved)}
    for joint in build.joints:
        for r, i in joint.members:
            k = slot[r]
            out[k] = out[k].copy()
            T = _joint_frame(build.ribbons[r].precursor.points, i)
            out[k][i] = sol.rotations[parts[k][i]] @ T
    return out


def _assembled(build: FrameworkBuild, sol: Solution, parts, triads
               ) -> tuple[AssembledRibbon, ...]:
    o = np.array([0.0, *build.center])
    slot = {r: k for k, r in enumerate(build.solved)}
    out = []
    for rib, copy in zip(build.ribbons, build.copies, strict=True):
        nodes = parts[slot[copy.source]]
        pts, tri = sol.positions[nodes], triads[slot[copy.source]]
        R = _rotation_x(copy.angle)
        pts = (pts - o) @ R.T + o
        tri = np.einsum("ij,njk->nik", R, tri)
        width = build.ribbons[copy.source].precursor.width
        out.append(AssembledRibbon(rib.index, pts, tri, width, pts[:, 0].copy()))
    return tuple(out)


def document_weights(doc: DesignDocument) -> tuple[float, float, float]:
    """The (w_C, w_e3, w_e1) weights of a project's error measure."""
    w = doc.weights
    return (float(w["w_C"]), float(w["w_e3"]), float(w["w_e1"]))


def simulate(
    design,
    *,
    surface=None,
    start: Simulation | Solution | None = None,
    options: Options | None = None,
    weights: tuple[float, float, float] | None = None,
) -> Simulation:
    """Build, assemble and measure a design of any strategy (mm, MPa, rad).

    ``design``: the strategy's design, or a whole project document (whose error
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
        build = strategy_of(design).build(design, surface)
    except StudioInputError as exc:  # DesignError, or a SurfaceError from a lazy query
        raise SimulationError(str(exc), "design") from exc
    model, parts = framework_model(build, design.material)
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
    center = np.array([0.0, *build.center])
    triads = ribbon_triads(build, sol, parts)
    solved_errors = {}
    for k, r in enumerate(build.solved):
        t = build.ribbons[r].target
        nodes = parts[k]
        solved_errors[r] = shape_errors(
            t.S, t.points, t.e1, t.e3,
            sol.positions[nodes], triads[k][:, :, 0], triads[k][:, :, 2],
            center=center, weights=weights,
            target_theta=t.theta, target_kappa_star=t.kappa1_star,
        )
    # eq. 21: the mean over the ribbons; copies (the central strategy's
    # rotations) have their source's errors, so the mean over the solved ones
    errors = mean_errors([solved_errors[r] for r in build.solved])
    per_ribbon = tuple(solved_errors[c.source] for c in build.copies)
    return Simulation(design, build, model, sol, _assembled(build, sol, parts, triads), errors,
                      tuple(weights), per_ribbon, parts)
