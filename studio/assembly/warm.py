"""Warm starts for a nearby design: carry the last solution's deformation over.

A drag changes the precursor itself (its in-plane curvature, lengths and
orientation), not only the loads. Reusing the old node positions on the new
reference leaves membrane and in-plane bending strains of the order of the
design change, and a ribbon of t = Ls/900 is ~1e5 times stiffer in those
than in out-of-plane bending: Newton then diverges for a 1 % move. Instead
the new guess keeps each element's *local deformation* (its chord and the
relative rotation of its end triads, measured in the section frame of its
first node, minus the reference ones) and re-chains it along the new
reference from a clamped support, through the joints of a framework. What
is left is the design change's effect on the shape, small and smooth, which
Newton removes in a few iterations.

The carry itself is the solver's (studio.mechanics.solver.carried_start,
one implementation for chains and frameworks): ``solve(model, start=sol)``
applies it whenever ``sol`` lies on another reference, inside the solver
where the new model is prepared once. ``simulate`` therefore passes the last
solution as it is; :func:`transfer` is the same carry as a Solution, for
callers that want the guess itself.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from studio.mechanics.assembly import prepare
from studio.mechanics.model import FrameModel
from studio.mechanics.results import Solution
from studio.mechanics.solver import carried_start


def _polar(R: np.ndarray) -> np.ndarray:
    """The nearest rotations (N, 3, 3) to nearly orthonormal matrices R: two
    Newton-Schulz steps X <- X (3 I - X^T X) / 2 towards the polar factor
    (an error e of X^T X - I becomes ~e^2 per step; a solver's rotations are
    off by 1e-14, and an SVD per node cost ten times more)."""
    X = np.asarray(R, dtype=float)
    eye3 = np.eye(3)
    for _ in range(2):
        X = 0.5 * X @ (3.0 * eye3 - np.einsum("nji,njk->nik", X, X))
    return X


def orthonormal_start(sol: Solution) -> Solution:
    """``sol`` with its nodal rotations and section frames projected back onto
    rotations (the nearest; positions unchanged).

    Why: the carry re-chains each element's relative rotation along the frame,
    a product of N matrices, and takes the old reference frames as the old
    rotations' transposes times the old frames. A start that is orthonormal
    only to 1e-14 gives a carried guess off by ~N times that, and the next
    drag update starts from that guess's solution: measured on the
    hemisphere, the far support's rotation was off by 4e-14, 5e-12, 5e-10 ...
    5e-3 rad after seven warm starts in a row, until the warm start failed
    and the drag fell back to a cold solve. Projected, it stays at 1e-15.
    """
    return dataclasses.replace(sol, rotations=_polar(sol.rotations), triads=_polar(sol.triads))


def transfer(prev: Solution, prev_model: FrameModel, model: FrameModel) -> Solution | None:
    """A start for solving ``model`` from ``prev`` (the solution of
    ``prev_model``, a nearby design with the same nodes and elements): the
    positions (mm) and rotations of each element's carried local deformation.
    None when the node counts differ, no node of ``model`` is fully clamped
    or its frame is not connected."""
    if prev_model.n_nodes != model.n_nodes or prev.positions.shape[0] != model.n_nodes:
        return None
    p = prepare(model)
    carried = carried_start(orthonormal_start(prev), model, p)
    if carried is None:
        return None
    x, R = carried
    return dataclasses.replace(
        prev, positions=x, triads=np.einsum("nij,njk->nik", R, p.T0), displacements=x - p.X,
        rotations=R,
    )
