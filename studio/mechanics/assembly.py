"""From a FrameModel to the arrays the kernels work on: element and nodal
reference frames, stiffnesses, the DOF numbering and the supports.

Numbering: a chain numbered along itself keeps its order; a framework with
rigid joints (nodes shared by more than two elements, at most MAX_JOINTS of
them) numbers the chains between the joints first (reverse Cuthill-McKee of
the graph without the joints keeps each arm consecutive, a band of ~11 DOF)
and the joints' DOFs last, as a dense border of the band (solved by a Schur
complement, studio.mechanics.linalg.BorderedTangent); any other model is
numbered by reverse Cuthill-McKee. Why: RCM of a 16-arm star interleaves the
arms and gives a half bandwidth of ~16 x 6 DOF, ~80x the cost of one ribbon
per banded factorisation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, reverse_cuthill_mckee

from studio.mechanics.model import FrameModel


@dataclass
class Prepared:
    """Plain arrays derived once from a FrameModel (mm, N, MPa, rad)."""

    X: np.ndarray  # (N, 3) reference positions
    elements: np.ndarray  # (M, 2) int64
    R0e: np.ndarray  # (M, 3, 3) element reference frames [chord, e1, e2]
    T0: np.ndarray  # (N, 3, 3) nodal reference triads, columns e1, e2, e3
    l0: np.ndarray  # (M,)
    EA: np.ndarray
    GJ: np.ndarray
    EIy: np.ndarray  # about e1: E I_strong
    EIz: np.ndarray  # about e2: E I_weak
    half_t: np.ndarray
    half_w: np.ndarray
    rmap: np.ndarray  # (6N,) reduced index of each DOF, -1 if prescribed
    free: np.ndarray  # (nf,) global DOF of each reduced index
    bw: int  # half bandwidth of the band block A of the reduced tangent
    n0: int  # reduced DOFs in the band block; the rest (nb) is the joints' border
    nb: int  # border size: free DOFs of the joint nodes (0: plain band)
    joints: np.ndarray  # (nj,) rigid joints: nodes of more than two elements
    pdofs: np.ndarray  # (np,) prescribed global DOFs
    pvals: np.ndarray  # (np,) their value at full load: displacement or rotation component
    protational: np.ndarray  # (np,) bool, rotation DOF
    f_ext: np.ndarray  # (6N,) dead loads at load factor 1
    support_nodes: np.ndarray  # (ns,) int
    free_nodes: np.ndarray  # nodes with no support
    length: float  # characteristic length of the model
    has_rotation: bool  # some support rotates
    flat_on_substrate: bool  # every reference node on the plane X = 0


def _frames(X: np.ndarray, elements: np.ndarray, e1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    chord = X[elements[:, 1]] - X[elements[:, 0]]
    l0 = np.linalg.norm(chord, axis=1)
    if np.any(l0 <= 0.0):
        raise ValueError("an element has zero length")
    x0 = chord / l0[:, None]
    y0 = e1 - np.sum(e1 * x0, axis=1)[:, None] * x0
    ny = np.linalg.norm(y0, axis=1)
    if np.any(ny < 1e-6):
        raise ValueError("e1 is parallel to an element's chord")
    y0 /= ny[:, None]
    z0 = np.cross(x0, y0)
    return np.stack([x0, y0, z0], axis=2), l0


def _node_triads(n_nodes: int, elements: np.ndarray, R0e: np.ndarray) -> np.ndarray:
    """Nodal reference triads [e1, e2, e3]: the mean of the two element frames
    at an interior chain node (so e3 is the bisecting tangent), otherwise the
    frame of the first element at the node."""
    T = np.zeros((n_nodes, 3, 3))
    count = np.zeros(n_nodes, dtype=int)
    first = np.full(n_nodes, -1)
    Te = R0e[:, :, [1, 2, 0]]  # element frames as [e1, e2, e3]
    for end in (0, 1):
        nodes = elements[:, end]
        np.add.at(count, nodes, 1)
        np.add.at(T, nodes, Te)
    for e in range(elements.shape[0] - 1, -1, -1):  # lowest element index wins
        first[elements[e, 0]] = e
        first[elements[e, 1]] = e
    out = Te[np.maximum(first, 0)].copy()
    two = np.flatnonzero(count == 2)
    two = two[np.einsum("ni,ni->n", T[two, :, 2], T[two, :, 2]) >= 1.0]  # turn < 90 deg
    if two.size:
        U, _, Vt = np.linalg.svd(T[two])  # nearest rotations to the mean frames
        R = U @ Vt
        ok = np.linalg.det(R) > 0
        out[two[ok]] = R[ok]
    return out


#: most joint nodes numbered as a dense border (6 DOF each); beyond, plain RCM
MAX_JOINTS = 64


def _node_order(N: int, el: np.ndarray,
                bordered: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(node order, joint nodes, the joints numbered last as the border)."""
    M = el.shape[0]
    degree = np.bincount(el.ravel(), minlength=N)
    joints = np.flatnonzero(degree > 2)
    if bordered and 0 < joints.size <= MAX_JOINTS:
        keep = degree <= 2
        keep[joints] = False
        inner = keep[el[:, 0]] & keep[el[:, 1]]
        e = el[inner]
        graph = coo_matrix((np.ones(e.shape[0]), (e[:, 0], e[:, 1])), shape=(N, N)).tocsr()
        graph = graph + graph.T
        order = np.asarray(reverse_cuthill_mckee(graph, symmetric_mode=True))
        order = order[keep[order]]  # the joints (isolated in this graph) go last
        # each chain consecutive, and numbered towards the joint it meets: the
        # border's columns of the band are then nonzero only at the ends of
        # their chains, so the triangular solves of the Schur complement
        # (linalg.BorderedTangent) touch a few rows instead of all of them
        _, label = connected_components(graph, directed=False)
        order = order[np.argsort(label[order], kind="stable")]
        near = np.zeros(N, dtype=bool)
        at_joint = ~keep[el]
        near[el[at_joint[:, 1], 0]] = True
        near[el[at_joint[:, 0], 1]] = True
        cuts = np.flatnonzero(np.diff(label[order])) + 1
        for a, b in zip(np.r_[0, cuts], np.r_[cuts, order.size], strict=True):
            if near[order[a]] and not near[order[b - 1]]:
                order[a:b] = order[a:b][::-1].copy()
        return np.concatenate([order, joints]), joints, joints
    none = np.empty(0, dtype=np.int64)
    # a chain numbered along itself is already optimal
    if np.abs(el[:, 0] - el[:, 1]).max() <= 1:
        return np.arange(N), joints, none
    graph = coo_matrix((np.ones(M), (el[:, 0], el[:, 1])), shape=(N, N)).tocsr()
    order = reverse_cuthill_mckee(graph + graph.T, symmetric_mode=True)
    return np.asarray(order), joints, none


def prepare(model: FrameModel, bordered: bool = True) -> Prepared:
    """Validate a FrameModel and derive the solver's arrays.

    bordered: number rigid joints last as a dense border (False: plain
    reverse Cuthill-McKee band for every model, the reference path)."""
    X = np.ascontiguousarray(model.nodes, dtype=float)
    el = np.ascontiguousarray(model.elements, dtype=np.int64)
    N = X.shape[0]
    M = el.shape[0]
    if X.ndim != 2 or X.shape[1] != 3 or el.ndim != 2 or el.shape[1] != 2 or M == 0:
        raise ValueError("nodes must be (N, 3) and elements (M, 2), M >= 1")
    if el.min() < 0 or el.max() >= N or np.any(el[:, 0] == el[:, 1]):
        raise ValueError("element node index out of range or repeated")
    e1 = np.broadcast_to(np.asarray(model.e1, dtype=float), (M, 3))
    R0e, l0 = _frames(X, el, e1)
    R0e = np.ascontiguousarray(R0e)
    T0 = np.ascontiguousarray(_node_triads(N, el, R0e))

    def arr(v):
        return np.ascontiguousarray(np.broadcast_to(np.asarray(v, dtype=float), (M,)))

    E, G = arr(model.E), arr(model.G)
    A, Iw, Is, J = arr(model.A), arr(model.I_weak), arr(model.I_strong), arr(model.J)
    half_t = arr(model.half_t) if model.half_t is not None else np.sqrt(3.0 * Iw / A)
    half_w = arr(model.half_w) if model.half_w is not None else np.sqrt(3.0 * Is / A)

    # supports: prescribed DOFs and their full-load values
    pd, pv, prot = [], [], []
    snodes = []
    has_rot = False
    for s in model.supports:
        if not 0 <= s.node < N:
            raise ValueError(f"support node {s.node} out of range")
        snodes.append(s.node)
        disp = np.asarray(s.displacement, dtype=float).reshape(3)
        rot = np.asarray(s.rotation, dtype=float).reshape(3)
        for k in range(6):
            if s.dofs[k]:
                pd.append(6 * s.node + k)
                pv.append(disp[k] if k < 3 else rot[k - 3])
                prot.append(k >= 3)
        if np.any(rot != 0.0):
            has_rot = True
    pdofs = np.array(pd, dtype=np.int64)
    if len(set(pd)) != len(pd):
        raise ValueError("a DOF is prescribed twice")

    order, joints, border = _node_order(N, el, bordered)
    prescribed = np.zeros(6 * N, dtype=bool)
    prescribed[pdofs] = True
    all_dofs = (6 * np.asarray(order, dtype=np.int64)[:, None] + np.arange(6)).ravel()
    free = all_dofs[~prescribed[all_dofs]]
    rmap = np.full(6 * N, -1, dtype=np.int64)
    rmap[free] = np.arange(free.size)
    jdofs = (6 * border[:, None] + np.arange(6)).ravel()
    nb = int(np.count_nonzero(~prescribed[jdofs]))
    n0 = int(free.size) - nb
    if nb and n0 == 0:  # nothing but joints is free: no band to border
        return prepare(model, bordered=False)
    dofs = np.concatenate([6 * el[:, :1] + np.arange(6), 6 * el[:, 1:] + np.arange(6)], axis=1)
    rd = rmap[dofs]
    rd = np.where(rd < n0, rd, -1)  # the bandwidth of the band block A only
    has = (rd >= 0).any(axis=1)
    hi = np.where(rd >= 0, rd, -1).max(axis=1)
    lo = np.where(rd >= 0, rd, np.iinfo(np.int64).max).min(axis=1)
    bw = int((hi - lo)[has].max()) if has.any() else 1

    f_ext = np.zeros(6 * N)
    if model.loads is not None:
        f_ext = np.asarray(model.loads, dtype=float).reshape(N, 6).ravel().copy()
    if model.bias is not None:
        b = np.asarray(model.bias, dtype=float)
        if b.shape != (N, 6) or not np.all(np.isfinite(b)):
            raise ValueError(f"bias must be finite and (N, 6) = ({N}, 6), got {b.shape}")
        if not 0.0 < model.bias_end <= 1.0:
            raise ValueError(f"bias_end must be in (0, 1], got {model.bias_end}")

    ext = X.max(axis=0) - X.min(axis=0)
    length = float(max(np.linalg.norm(ext), l0.sum() / max(1, M) * 2))
    support_nodes = np.array(sorted(set(snodes)), dtype=np.int64)
    mask = np.ones(N, dtype=bool)
    mask[support_nodes] = False
    return Prepared(
        X=X, elements=el, R0e=R0e, T0=T0, l0=l0,
        EA=E * A, GJ=G * J, EIy=E * Is, EIz=E * Iw, half_t=half_t, half_w=half_w,
        rmap=rmap, free=free, bw=max(bw, 1), n0=n0, nb=nb,
        joints=joints, pdofs=pdofs,
        pvals=np.array(pv, dtype=float), protational=np.array(prot, dtype=bool),
        f_ext=f_ext, support_nodes=support_nodes, free_nodes=np.flatnonzero(mask),
        length=length, has_rotation=has_rot,
        flat_on_substrate=bool(np.all(np.abs(X[:, 0]) <= 1e-9 * length)),
    )


def support_step_limit(p: Prepared, frac: float) -> tuple[float, float]:
    """(largest load-factor increment that moves no support by more than frac
    of its shortest adjacent element, largest prescribed rotation angle)."""
    lim = np.inf
    th_max = 0.0
    if p.pdofs.size == 0:
        return lim, th_max
    nodes = p.pdofs // 6
    lmin = np.full(p.X.shape[0], np.inf)
    np.minimum.at(lmin, p.elements[:, 0], p.l0)
    np.minimum.at(lmin, p.elements[:, 1], p.l0)
    for n in np.unique(nodes):
        sel = nodes == n
        u = np.linalg.norm(p.pvals[sel & ~p.protational])
        if u > 0:
            lim = min(lim, frac * lmin[n] / u)
        th_max = max(th_max, float(np.linalg.norm(p.pvals[sel & p.protational])))
    return lim, th_max
