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
import time
from dataclasses import dataclass

import numpy as np

from studio.assembly.errors import PAPER_WEIGHTS, ShapeErrors, mean_errors, shape_errors
from studio.assembly.framework import framework_model
from studio.assembly.warm import orthonormal_start
from studio.design.document import DesignDocument
from studio.design.strategy import FrameworkBuild, strategy_of
from studio.design.surfaces import resolve_surface
from studio.geometry.errors import StudioInputError
from studio.mechanics.model import FrameModel
from studio.mechanics.results import Solution, SolverError
from studio.mechanics.solver import Options, PathSolver, solve

#: most warm-started solves one continuation may take (intermediate designs
#: and the design itself) before it gives up and the design is solved cold
MAX_SUBSTEPS = 8
#: the smallest sub-step, as a fraction of the whole move
MIN_SUBSTEP = 1.0 / 32.0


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
    #: warm-started solves of intermediate designs this solve continued through
    substeps: int = 0
    #: a start was given, but the design was solved cold (from the flat precursor)
    fallback: bool = False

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


def _warm_only(model: FrameModel, options: Options | None, guess: Solution) -> Solution | None:
    """The solver's warm start from ``guess`` alone (no full path behind it):
    the solution, or None when Newton at load factor 1 does not reach an
    accepted (stable, above the substrate) state. A guess on another
    reference is carried onto the new precursor by the solver (see
    studio.assembly.warm)."""
    t0 = time.perf_counter()
    ps = PathSolver(model, options)
    if not ps.warm_start(orthonormal_start(guess)):
        return None
    sol = ps.solution()
    sol.path.wall_time = time.perf_counter() - t0
    return sol


def _moved_handles(strategy, before, after, surface) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(name, position in ``before``, in ``after``) of the handles that moved (mm),
    one per group of symmetry partners (the strategy moves the partners along)."""
    old = {h.name: h for h in strategy.handles(before, surface)}
    out, covered = [], set()
    for h in strategy.handles(after, surface):
        o = old.get(h.name)
        if not h.free or o is None or h.name in covered:
            continue
        p0, p1 = np.asarray(o.position, float), np.asarray(h.position, float)
        if np.any(np.abs(p1 - p0) > 1e-12 * (1.0 + np.abs(p1))):
            out.append((h.name, p0, p1))
            covered.update(h.partners)
    return out


def _between(strategy, design, surface, moved, t: float):
    """``design`` with each moved handle at the fraction ``t`` of its way from
    where it was: an intermediate design of the move (0 < t < 1)."""
    for name, p0, p1 in moved:
        design = strategy.move_handle(design, surface, name, p0 + t * (p1 - p0))
    return design


def _continued(start: Simulation, design, surface, model: FrameModel,
               options: Options | None) -> tuple[Solution | None, int]:
    """Solve ``design`` (its model ``model``) warm from ``start``, continuing
    along the move when the direct warm start fails.

    A warm start converges to the nearby equilibrium only when the move is
    small; when it does not, the move is cut into sub-steps (intermediate
    designs with the moved handles part of the way, through the strategy's
    own move_handle), each warm-started from the last, the step halved
    after a failure and grown after a success. Returns (the solution or None
    when the continuation gave up, the intermediate designs solved).
    """
    sol = _warm_only(model, options, start.solution)
    if sol is not None:
        return sol, 0
    if type(start.design) is not type(design):  # another strategy: no way between them
        return None, 0
    strategy = strategy_of(design)
    try:
        moved = _moved_handles(strategy, start.design, design, surface)
    except StudioInputError:
        return None, 0
    if not moved:
        return None, 0
    prev_sol, prev_model = start.solution, start.model
    done, step, solves, substeps = 0.0, 0.5, 1, 0
    while solves < MAX_SUBSTEPS and step >= MIN_SUBSTEP:
        t = min(1.0, done + step)
        if t > 1.0 - 1e-12:
            t, m = 1.0, model
        else:
            try:
                inner = _between(strategy, design, surface, moved, t)
                m, _ = framework_model(strategy.build(inner, surface), design.material)
            except StudioInputError:  # an intermediate design that cannot be built
                step *= 0.5
                continue
        solves += 1
        got = None if m.n_nodes != prev_model.n_nodes else _warm_only(
            m, options, prev_sol)
        if got is None:
            step *= 0.5
            continue
        if t == 1.0:
            return got, substeps
        prev_sol, prev_model, done = got, m, t
        substeps += 1
        step = min(2.0 * step, 1.0 - done)
    return None, substeps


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
    design with the same mesh, to warm-start the solver. From a Simulation,
    a warm start that does not converge continues along the move in
    sub-steps (intermediate designs, each warm-started from the last; the
    result's ``substeps``); only when that gives up (or from a bare
    Solution, when its warm start fails) is the design solved along the
    full path from flat (the result's ``fallback``).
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
    substeps, sol = 0, None
    try:
        if (isinstance(start, Simulation) and start.model.n_nodes == model.n_nodes
                and not (options is not None and options.stops)):
            sol, substeps = _continued(start, design, surface, model, options)
            if sol is None:  # the continuation gave up: the full path from flat
                sol = solve(model, options)
        else:
            warm = start.solution if isinstance(start, Simulation) else start
            if warm is not None and warm.n_nodes != model.n_nodes:
                warm = None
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
                      tuple(weights), per_ribbon, parts, substeps=substeps,
                      fallback=start is not None and not sol.path.warm_start)
