"""Warm starts for a nearby design: carry the last solution's deformation over.

A drag changes the precursor itself (its in-plane curvature, lengths and
orientation), not only the loads. Reusing the old node positions on the new
reference leaves membrane and in-plane bending strains of the order of the
design change, and a ribbon of t = Ls/900 is ~1e5 times stiffer in those
than in out-of-plane bending: Newton then diverges for a 1 % move. Instead
the new guess keeps each element's *local deformation* (its chord and the
relative rotation of its end triads, measured in the section frame of its
first node, minus the reference ones) and re-chains it along the new
reference from the L end. What is left is the design change's effect on the
shape, small and smooth, which Newton removes in a few iterations.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from studio.mechanics.assembly import prepare
from studio.mechanics.model import FrameModel
from studio.mechanics.results import Solution
from studio.mechanics.rotations import expm_so3


def _is_chain(model: FrameModel) -> bool:
    el = np.asarray(model.elements)
    n = el.shape[0]
    return bool(np.array_equal(el, np.column_stack([np.arange(n), np.arange(1, n + 1)])))


def transfer(prev: Solution, prev_model: FrameModel, model: FrameModel) -> Solution | None:
    """A start for solving ``model`` from ``prev`` (the solution of
    ``prev_model``), or None when the two are not chains of equal length with
    node 0 clamped."""
    if (prev_model.n_nodes != model.n_nodes or not _is_chain(model)
            or not _is_chain(prev_model)):
        return None
    first = [s for s in model.supports if s.node == 0]
    if not first:
        return None
    p0, p1 = prepare(prev_model), prepare(model)
    T, x = prev.triads, prev.positions
    T0a, T0b = p0.T0, p1.T0

    def local(Tn, pts):
        chord = np.einsum("nji,nj->ni", Tn[:-1], np.diff(pts, axis=0))
        rel = np.einsum("nji,njk->nik", Tn[:-1], Tn[1:])
        return chord, rel

    c_old, Q_old = local(T, x)
    c0_old, Q0_old = local(T0a, p0.X)
    c0_new, Q0_new = local(T0b, p1.X)
    chord = c_old - c0_old + c0_new
    # keep each element's axial strain exactly: the membrane is the stiff part
    stretch = np.linalg.norm(c_old, axis=1) / np.linalg.norm(c0_old, axis=1)
    chord *= (stretch * np.linalg.norm(c0_new, axis=1) / np.linalg.norm(chord, axis=1))[:, None]
    rel = Q_old @ np.transpose(Q0_old, (0, 2, 1)) @ Q0_new

    n = model.n_nodes
    Tn = np.empty((n, 3, 3))
    xn = np.empty((n, 3))
    s = first[0]
    Tn[0] = expm_so3(np.asarray(s.rotation, dtype=float)) @ T0b[0]
    xn[0] = p1.X[0] + np.asarray(s.displacement, dtype=float)
    for k in range(n - 1):  # a product of rotations along the chain: inherently sequential
        xn[k + 1] = xn[k] + Tn[k] @ chord[k]
        Tn[k + 1] = Tn[k] @ rel[k]
    return dataclasses.replace(
        prev, positions=xn, triads=Tn, displacements=xn - p1.X,
        rotations=np.einsum("nij,nkj->nik", Tn, T0b),
    )
