"""What the solver returns: the assembled state, its path record, and the error."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from studio.geometry.errors import StudioInputError


class SolverError(StudioInputError, RuntimeError):
    """The solver could not reach the full load with an accepted state.

    ``load_fraction`` is the last accepted load factor, ``residual`` the last
    residual norm (N or N mm), ``reason`` a one-line explanation.
    """

    def __init__(self, reason: str, load_fraction: float, residual: float):
        super().__init__(f"{reason} (load fraction {load_fraction:.4g}, residual {residual:.3g})")
        self.reason = reason
        self.load_fraction = float(load_fraction)
        self.residual = float(residual)


@dataclass
class PathRecord:
    """How the equilibrium path was followed."""

    load_factors: list[float] = field(default_factory=list)  # accepted steps
    #: linear solves per accepted step: Newton corrections, plus one for a
    #: tangent predictor (an extrapolated step has no predictor solve)
    iterations: list[int] = field(default_factory=list)
    #: tangent assemblies of the whole solve, rejected steps, stability
    #: tests and the final state's included (what a solve costs, besides
    #: its factorizations)
    tangents: int = 0
    rejected_steps: int = 0
    measures: list[str] = field(default_factory=list)  # e.g. "rotation lead", "eigenmode +X"
    wall_time: float = 0.0  # s
    warm_start: bool = False  # converged directly from the start solution
    #: Options.imperfection of the path from the flat state that reached the
    #: solution (a retry raises it; see solver.imperfection_load), None after a warm start
    imperfection: float | None = None

    @property
    def total_iterations(self) -> int:
        return int(sum(self.iterations))


@dataclass
class Snapshot:
    """The state at a requested load factor (Options.stops)."""

    load_factor: float
    positions: np.ndarray  # (N, 3) mm
    triads: np.ndarray  # (N, 3, 3) columns e1, e2, e3
    reactions: np.ndarray  # (n_supports, 6) N, N mm


@dataclass
class Solution:
    """An accepted equilibrium at load factor 1 (mm, N, N mm, rad)."""

    positions: np.ndarray  # (N, 3) current node positions
    triads: np.ndarray  # (N, 3, 3) current section frames, columns e1, e2, e3 (e3 along the axis)
    #: (n_supports, 6) force (N) and moment (N mm) each support applies to the
    #: structure at its node, global frame, in the order of model.supports
    reactions: np.ndarray
    max_strain: np.ndarray  # (M,) |axial| + |k_weak| t/2 + |k_strong| w/2 per element
    lowest_eigenvalue: float  # of the symmetric part of the reduced tangent at the final state
    stable: bool
    path: PathRecord
    displacements: np.ndarray  # (N, 3) positions - reference positions
    rotations: np.ndarray  # (N, 3, 3) nodal rotation from the reference triad
    snapshots: list[Snapshot] = field(default_factory=list)
    n_elements: int = 0
    #: (6N, k) the last block of the inverse iteration behind
    #: lowest_eigenvalue (full DOF vectors, zero on prescribed DOFs), or None:
    #: a warm start from this solution begins its own iteration there (the
    #: eq. 22 framework: 10 block solves -> 3)
    modes: np.ndarray | None = None

    @property
    def n_nodes(self) -> int:
        return int(self.positions.shape[0])
