"""Nonlinear static solution of a FrameModel along a stable equilibrium path.

Strategy (why: see docs/solver.md and beam-benchmarks.md case G):
- Load factor lam in [0, 1]; support translations and dead loads scale with
  lam, support rotations with g(lam) = lam**rotation_lead (the end rotations
  lead the displacements: for an arc of chord d and end slope a the
  inextensible length needs 1 - d/L ~ a^2/6, so a ~ sqrt(lam) keeps the
  ribbon near a bending-only state and chooses the buckling side from the
  first step).
- Adaptive steps: tiny first step, doubled when Newton converges easily,
  quartered when it fails or the step is rejected; no step moves a support by
  more than a fraction of its adjacent element or turns it by more than
  rot_step. Each step starts with a tangent predictor that carries the
  prescribed increments into the free DOFs (moving only the supports would
  grossly shorten the end elements).
- A converged step is accepted only if it is stable (Cholesky of the
  symmetric part of the reduced tangent succeeds), above the substrate X = 0
  (when the reference lies on it) and does not reverse the direction of
  motion. An unstable state is perturbed along its lowest eigenmode, oriented
  towards +X, and re-converged by a shifted (descent) Newton iteration that
  can only settle in a stable minimum; that is also how a flat ribbon with no
  end rotation is made to buckle upward.
- Warm start from a previous Solution of a nearby design: its displacements
  and rotations as the initial guess at lam = 1, a tangent predictor to the
  new support positions, then Newton; fall back to the full path on failure.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import breadth_first_order

from studio.mechanics.assembly import Prepared, prepare, support_step_limit
from studio.mechanics.element import apply_increment, assemble, linearized_local, relative_spins
from studio.mechanics.linalg import BorderedTangent
from studio.mechanics.model import FrameModel
from studio.mechanics.results import PathRecord, Snapshot, Solution, SolverError
from studio.mechanics.rotations import expm_so3, logm_so3


@njit(cache=True)
def _residual_maxima(r, fe, pdofs, free):
    """max |free residual| (forces, moments) and max |reaction or load| (forces, moments)."""
    a = b = F = Mo = 0.0
    for g in free:
        v = abs(r[g])
        if g % 6 < 3:
            a = max(a, v)
        else:
            b = max(b, v)
    for g in pdofs:
        v = abs(r[g])
        if g % 6 < 3:
            F = max(F, v)
        else:
            Mo = max(Mo, v)
    for g in range(fe.shape[0]):
        v = abs(fe[g])
        if g % 6 < 3:
            F = max(F, v)
        else:
            Mo = max(Mo, v)
    return a, b, F, Mo


@njit(cache=True)
def _stress_gap(plt, pl, EA, l0):
    """Largest difference between the mixed tangent's stresses (from the
    local deformations plt) and the state's own (pl), relative to the
    largest of each kind: axial force, end moments (as rotations: the local
    element is linear in them)."""
    dn = n = dt = t = 0.0
    for e in range(pl.shape[0]):
        k = EA[e] / l0[e]
        dn = max(dn, k * abs(plt[e, 0] - pl[e, 0]))
        n = max(n, k * abs(pl[e, 0]))
        for i in range(1, 7):
            dt = max(dt, abs(plt[e, i] - pl[e, i]))
            t = max(t, abs(pl[e, i]))
    return max(dn / n if n > 0.0 else dn, dt / t if t > 0.0 else dt)


@njit(cache=True)
def _increment_maxima(d_f, free):
    """max |translation| and max |rotation| of a reduced increment."""
    du = dw = 0.0
    for i in range(free.shape[0]):
        v = abs(d_f[i])
        if free[i] % 6 < 3:
            du = max(du, v)
        else:
            dw = max(dw, v)
    return du, dw


@njit(cache=True)
def _chain_tree(order, pred, x, T, chord, rel):
    """Along a breadth-first order from its root (x[root], T[root] set):
    x[b] = x[a] + T[a] chord[b], T[b] = T[a] rel[b] with a = pred[b]."""
    for t in range(1, order.shape[0]):
        b = order[t]
        a = pred[b]
        for i in range(3):
            x[b, i] = x[a, i] + T[a, i, 0] * chord[b, 0] + T[a, i, 1] * chord[b, 1] \
                + T[a, i, 2] * chord[b, 2]
            for j in range(3):
                T[b, i, j] = T[a, i, 0] * rel[b, 0, j] + T[a, i, 1] * rel[b, 1, j] \
                    + T[a, i, 2] * rel[b, 2, j]


def carried_start(start: Solution, model: FrameModel,
                  p: Prepared | None = None) -> tuple[np.ndarray, np.ndarray] | None:
    """(positions (N, 3) mm, nodal rotations (N, 3, 3)) for solving ``model``
    from ``start``, the solution of a nearby design on a different reference
    (precursor), or None when no node is fully clamped or the frame is not
    connected.

    The old shape put on the new reference leaves membrane strains of the
    order of the design change, which Newton does not remove (a ribbon is
    ~1e5 times stiffer in them than in bending). Instead each element keeps
    its local deformation (chord and relative rotation of its end triads in
    its first node's section frame, minus the reference ones; its axial
    strain exactly), re-chained on the new reference from a clamped support
    along a breadth-first tree of the frame, through the joints: the chain
    transfer of studio.assembly.warm, for any frame.
    """
    p = prepare(model) if p is None else p
    root = next((s for s in model.supports if all(s.dofs)), None)
    if root is None:
        return None
    N = p.X.shape[0]
    el = p.elements
    graph = coo_matrix((np.ones(el.shape[0]), (el[:, 0], el[:, 1])), shape=(N, N)).tocsr()
    order, pred = breadth_first_order(graph, root.node, directed=False, return_predecessors=True)
    if order.size != N:
        return None
    x_old, T_old = start.positions, start.triads
    X_old = start.positions - start.displacements
    T0_old = np.einsum("nji,njk->nik", start.rotations, T_old)  # Rg^T (Rg T0)
    b = order[1:]
    a = pred[b]
    chord = np.zeros((N, 3))
    rel = np.zeros((N, 3, 3))
    c_old = np.einsum("nji,nj->ni", T_old[a], x_old[b] - x_old[a])
    c0_old = np.einsum("nji,nj->ni", T0_old[a], X_old[b] - X_old[a])
    c0_new = np.einsum("nji,nj->ni", p.T0[a], p.X[b] - p.X[a])
    c = c_old - c0_old + c0_new
    stretch = np.linalg.norm(c_old, axis=1) / np.linalg.norm(c0_old, axis=1)
    chord[b] = c * (stretch * np.linalg.norm(c0_new, axis=1) / np.linalg.norm(c, axis=1))[:, None]
    Q_old = np.einsum("nji,njk->nik", T_old[a], T_old[b])
    Q0_old = np.einsum("nji,njk->nik", T0_old[a], T0_old[b])
    Q0_new = np.einsum("nji,njk->nik", p.T0[a], p.T0[b])
    rel[b] = Q_old @ np.transpose(Q0_old, (0, 2, 1)) @ Q0_new
    x = np.empty((N, 3))
    T = np.empty((N, 3, 3))
    r = root.node
    x[r] = p.X[r] + np.asarray(root.displacement, dtype=float)
    T[r] = expm_so3(np.asarray(root.rotation, dtype=float)) @ p.T0[r]
    _chain_tree(order.astype(np.int64), pred.astype(np.int64), x, T, chord, rel)
    return x, np.einsum("nij,nkj->nik", T, p.T0)


#: why a step predicted by extrapolation is re-taken with the tangent predictor
UNSTABLE_EXTRAPOLATION = "unstable after the extrapolation predictor"

#: how many times a flat ribbon's path is restarted with a 3x stronger upward bias
IMPERFECTION_RETRIES = 2


@dataclass(frozen=True)
class Options:
    """Solver settings (defaults suit thin ribbons and the benchmarks)."""

    rtol: float = 1e-8  # residual / (reaction and load scale)
    utol: float = 1e-7  # last Newton increment / model length (and rad)
    line_search: float = 100.0  # back off an increment that raises the residual this much
    path_rtol: float = 1e-3  # looser residual test for intermediate steps of the path
    #: the stability test of a converged step assembles the state's own
    #: tangent when the mixed tangent's stresses differ from its own by more
    #: than this (relative to the largest of each kind)
    stress_gap: float = 1e-3
    max_iter: int = 12  # Newton iterations per step (the mixed Newton converges in 2-6)
    max_steps: int = 5000  # attempted steps, accepted or not
    dlam0: float = 3e-4  # first load-factor step
    #: 0.25 before the extrapolation predictor; with it the eq. 22
    #: framework's last steps were held at 0.25 converging in 2 corrections
    dlam_max: float = 0.5
    dlam_min: float = 1e-9
    second_order: bool = True  # add the last step's h^2-scaled correction to the predictor
    cut_back: float = 0.25  # step factor after a failed or rejected step
    easy_iter: int = 7  # a step converging within this many iterations doubles the next
    fast_iter: int = 3  # ... within this many: the next is fast_growth times as large
    fast_growth: float = 4.0
    support_step: float = 2.5  # max support translation per step / adjacent element length
    rot_step: float = 0.5  # max prescribed rotation per step, rad
    rotation_lead: float = 0.5  # rotation factor g = lam**rotation_lead (1: no lead)
    substrate: bool | None = None  # None: enforce X >= -tol iff the reference lies on X = 0
    substrate_tol: float | None = None  # mm; default 1e-3 * mean element length
    require_stable: bool = True
    reject_reversal: bool = True
    perturbation: tuple[float, ...] = (1e-3, 1e-2, 5e-2)  # eigenmode amplitudes / length
    imperfection: float = 1e-3  # upward load bias of flat, unrotated ribbons (deflection / L)
    imperfection_end: float = 0.05  # load factor by which the bias is gone
    warm_start_max_iter: int = 12
    stops: tuple[float, ...] = ()  # load factors to land on and record as snapshots
    max_wall_time: float | None = None  # s
    cancel: Callable[[], bool] | None = None  # polled once per step
    #: rigid joints (nodes of > 2 elements) as a dense border of the band,
    #: solved by Schur complement; False: one reverse Cuthill-McKee band (the
    #: reference path, ~80x slower per factorisation for a 16-arm star)
    bordered: bool = True
    #: after a failed step, cap the next ones (cap_fraction x the failed
    #: size, growing by cap_growth per accepted step) instead of doubling
    #: back into the failure. Why: with the displacement-based Newton the
    #: caged framework's steps failed every third step, 21 iterations each
    #: (the eq. 22 framework: 764 tangents -> 301). None: on for frameworks
    #: (rigid joints) without the mixed Newton, else off (with it the cap
    #: only slowed the path down: the framework took 56 steps instead of 22)
    path_memory: bool | None = None
    cap_fraction: float = 0.5
    cap_growth: float = 1.2
    #: a path step whose residual is still above its start after this many
    #: iterations is cut back (with path memory or the mixed Newton, which
    #: converges in 2-6 when it converges at all)
    stall_iter: int = 4
    #: mixed-integration-point Newton (after Magisano, Leonetti, Garcea
    #: 2017): after an increment the tangent's stresses (axial force, end
    #: moments) come from the local deformations linearized along it, not
    #: from the updated state. Why: a thin ribbon is ~1e6 times stiffer in
    #: stretching than in bending, and a rotated chord comes out too long by
    #: the square of its rotation; the geometric stiffness of that spurious
    #: membrane force slowed Newton to a linear rate and amplified a design's
    #: round-off out-of-plane residual 10-1000x per step until a step
    #: diverged (the hemisphere design: 34 steps and 7 rejected where the
    #: exactly planar analytic ribbon took 20). The residual, the convergence
    #: test and the stability tests are the displacement model's own (the
    #: state's own tangent is assembled for them whenever the mixed one's
    #: stresses differ by more than path_rtol), so the converged states are
    #: the same. The first step from the stress-free reference tries the
    #: consistent tangent first (there the linearized axial force is grossly
    #: compressive, and for a ribbon that tangent diverged; for the eq. 22
    #: framework the consistent one did), then the mixed one at the same
    #: size. The second-order predictor term is not used (two assemblies
    #: per step, no gain).
    mixed_newton: bool = True
    #: with the mixed Newton, predict a step by extrapolating the last
    #: extrapolate + 1 accepted states (positions, rotations and the local
    #: deformations the tangent's stresses come from) as polynomials in the
    #: rotation factor g, instead of the tangent predictor; 0: always the
    #: tangent predictor. Why: along g the shape is close to a quadratic
    #: (the supports' translations lam U = g^2 U exactly), so the quadratic
    #: lands 10-100x closer to the next state than the tangent predictor
    #: (whose first correction was ~25 % of it); taking the stresses from
    #: the same extrapolation rather than linearizing them along that long
    #: increment is what lets Newton converge from there in 1-3 corrections
    #: (hemisphere design: 47 -> 23 linear solves). Not across a fading
    #: imperfection (its load is not smooth in lam at imperfection_end).
    extrapolate: int = 2


def _upward_bias(p: Prepared, c: float, substrate: bool) -> np.ndarray | None:
    """Upward (+X) bias (6N) for a flat ribbon on the substrate whose supports
    do not rotate: nothing else chooses the buckling side. A uniform
    transverse load of 384 EI d / L^4 with d = c L (the clamped-clamped
    deflection it would cause) on every node's tributary length, none on
    prescribed DOFs. Faded out early: once the buckle has grown, the branch
    keeps it, and later states carry none of it."""
    if c <= 0.0 or not substrate or p.has_rotation or p.free_nodes.size == 0:
        return None
    L = p.length
    q = 384.0 * float(np.mean(p.EIz)) * c * L / L**4
    trib = np.zeros(p.X.shape[0])
    np.add.at(trib, p.elements[:, 0], 0.5 * p.l0)
    np.add.at(trib, p.elements[:, 1], 0.5 * p.l0)
    f = np.zeros((p.X.shape[0], 6))
    f[:, 0] = q * trib
    f = f.ravel()
    f[p.pdofs] = 0.0
    return f


def imperfection_load(model: FrameModel,
                      options: Options | None = None) -> tuple[np.ndarray, float] | None:
    """The imperfection solve(model, options) applies: (nodal loads (N, 6):
    forces N, moments N mm, global frame, at full strength at load factor 0,
    the load factor by which they have faded linearly to 0), or None.

    The model's stated bias if it has one; otherwise the solver's own upward
    bias of a flat model on the substrate X = 0 whose supports do not rotate
    (Options.imperfection, imperfection_end), which solve() may retry up to
    IMPERFECTION_RETRIES times at 3x the strength when the path dips below
    the substrate (a stated bias is applied as stated, never retried).
    """
    opt = options or Options()
    if model.bias is not None:
        b = np.asarray(model.bias, dtype=float)
        return (b.reshape(-1, 6).copy(), float(model.bias_end)) if np.any(b) else None
    p = prepare(model, bordered=opt.bordered)
    substrate = p.flat_on_substrate if opt.substrate is None else bool(opt.substrate)
    f = _upward_bias(p, opt.imperfection, substrate)
    return None if f is None else (f.reshape(-1, 6), float(opt.imperfection_end))


class PathSolver:
    """The state of one path-following solution (used by solve() and stability)."""

    def __init__(self, model: FrameModel, options: Options | None = None):
        self.model = model
        self.opt = options or Options()
        p = self.p = prepare(model, bordered=self.opt.bordered)
        N = p.X.shape[0]
        self.x = p.X.copy()
        self.Rg = np.ascontiguousarray(np.broadcast_to(np.eye(3), (N, 3, 3)).copy())
        self.lam = 0.0
        self.g = 0.0
        self.tan = BorderedTangent(p.n0, p.nb, p.bw)
        self.fint = np.zeros(6 * N)
        self.dp = np.zeros(6 * N)
        # the prescribed increments per unit lam (translations) and per unit g
        # (rotations): every tangent assembly also forms K times these two, so
        # the next step's predictor can reuse the converged state's tangent
        self.dp2 = np.zeros((2, 6 * N))
        self.dp2[0, p.pdofs] = np.where(p.protational, 0.0, p.pvals)
        self.dp2[1, p.pdofs] = np.where(p.protational, p.pvals, 0.0)
        self.kdp2 = np.zeros((2, 6 * N))
        self.kdp1 = np.zeros((1, 6 * N))
        self._kstate = (np.empty(0), np.empty(0))  # state of the last tangent assembly
        self._k_own = False  # ... and it was the state's own (not the mixed one)
        self.dlam_step = self.dg_step = 0.0
        self.plocal = np.zeros((p.elements.shape[0], 7))
        M = p.elements.shape[0]
        # the mixed Newton: the tangent's local deformations plt = pl_base +
        # scale dpl, pl_base and the linearization (Rre, Lin) from the state
        # the increment started from; nt_on: plt belongs to the current state
        self.plt = np.zeros((M, 7))
        self.pl_base = np.zeros((M, 7))
        self.dpl = np.zeros((M, 7))
        self.Rre = np.zeros((M, 3, 3))
        self.Lin = np.zeros((M, 24))
        self.nt_on = False
        self.modes = None  # the inverse iteration's block of the lowest eigenvalue
        self.mixed = bool(self.opt.mixed_newton)
        # from the flat reference the linearized axial force of the first
        # step is grossly compressive (the chords' shortening by the bow is
        # second order), and that tangent diverged: without the
        # extrapolation the mixed tangent starts after the first accepted
        # step; with it run_path starts it at once, with the start's stresses
        self.mixed_on = False
        self.ftrans = (p.free % 6) < 3
        self.ptrans = ~p.protational
        # round-off floor of the internal forces: eps * EA * (model length / element)
        self.noise = 30.0 * np.finfo(float).eps * float(np.max(p.EA)) * p.length / p.l0.min()
        self.res = math.inf
        lead = self.opt.rotation_lead if p.has_rotation else 1.0
        self.lead = float(lead)
        self.dlam_u, self.th_max = support_step_limit(p, self.opt.support_step)
        sub = self.opt.substrate
        self.substrate = p.flat_on_substrate if sub is None else bool(sub)
        tol = self.opt.substrate_tol
        self.sub_tol = 1e-3 * float(p.l0.mean()) if tol is None else float(tol)
        self.record = PathRecord()
        self.snapshots: list[Snapshot] = []
        self.f_imp, self.imp_end = self._imperfection()
        self.corr = None  # last accepted step's predictor error, for second_order
        self.corr_h = 1.0
        self._pending = (None, 1.0)
        pm = self.opt.path_memory
        self.memory = (p.joints.size > 0 and not self.mixed) if pm is None else bool(pm)
        #: accepted states of this branch (x, Rg, g, plocal), the last ones,
        #: for the extrapolation predictor; filled by run_path only
        self.history: list[tuple[np.ndarray, np.ndarray, float, np.ndarray]] = []
        self.extrapolated = False  # the last step was predicted by extrapolation
        self.tangent_next = False  # predict the next step with the tangent
        self.path_start = False  # no step of run_path accepted yet

    # ------------------------------------------------------------------ basics
    def load(self, lam: float) -> np.ndarray:
        """Dead loads at lam, plus the imperfection while lam < imp_end."""
        fade = 1.0 - lam / self.imp_end
        if self.f_imp is None or fade <= 0.0:
            return lam * self.p.f_ext
        return lam * self.p.f_ext + fade * self.f_imp

    def _imperfection(self) -> tuple[np.ndarray | None, float]:
        """(the imperfection load (6N) at lam = 0 or None, the load factor by
        which it is gone): the model's stated bias, else the solver's own."""
        m = self.model
        if m.bias is not None:
            f = np.asarray(m.bias, dtype=float).ravel().copy()
            return (f if np.any(f) else None), float(m.bias_end)
        f = _upward_bias(self.p, self.opt.imperfection, self.substrate)
        return f, self.opt.imperfection_end

    def gfun(self, lam: float) -> float:
        return lam if self.lead == 1.0 else lam**self.lead

    def assemble(self, want_k: bool = True, use_dp: bool = False) -> None:
        """Internal forces (and the reduced tangent) at the current state.
        use_dp: K self.dp into self.kdp1 (else K dp2 into kdp2 with the tangent)."""
        p = self.p
        t = self.tan
        if want_k or use_dp:
            self.record.tangents += 1
        if use_dp:
            assemble(self.x, self.Rg, p.elements, p.R0e, p.l0, p.EA, p.GJ, p.EIy, p.EIz,
                     p.rmap, p.bw, t.ab, self.fint, want_k, self.dp[None, :], self.kdp1,
                     True, self.plocal, p.n0, t.B, t.Ct, t.D, self.plt, self.nt_on,
                     self.Rre, self.Lin, self.mixed)
            self._kstate = (np.empty(0), np.empty(0))
            return
        assemble(self.x, self.Rg, p.elements, p.R0e, p.l0, p.EA, p.GJ, p.EIy, p.EIz, p.rmap,
                 p.bw, t.ab, self.fint, want_k, self.dp2, self.kdp2, want_k, self.plocal,
                 p.n0, t.B, t.Ct, t.D, self.plt, self.nt_on and want_k, self.Rre, self.Lin,
                 self.mixed)
        # fint and ab now belong to this state (forces alone: ab is stale)
        self._kstate = (self.x.copy(), self.Rg.copy()) if want_k else (np.empty(0), np.empty(0))
        self._k_own = want_k and not self.nt_on  # ab is this state's own tangent

    def _advance(self, d: np.ndarray, scale: float, again: bool = False) -> None:
        """Apply the increment scale d (6N) to the state of the last tangent
        assembly; for the mixed Newton first linearize the local deformations
        along it (the next tangent's stresses). again: the same increment,
        rescaled, from the same state (a line-search back-off)."""
        if self.mixed_on:
            if not again:
                self.pl_base[:] = self.plocal
                linearized_local(self.p.elements, self.Rre, self.Lin, d, self.dpl)
            np.multiply(self.dpl, scale, out=self.plt)
            self.plt += self.pl_base
            self.nt_on = True
        apply_increment(self.x, self.Rg, d, scale)

    def residual_norm(self, r: np.ndarray, fe: np.ndarray) -> float:
        """Free residual over its tolerance: rtol times the reaction and load
        (fe) scale, forces and moments apart, plus the round-off floor; <= 1 passes."""
        a, b, F, Mo = _residual_maxima(r, fe, self.p.pdofs, self.p.free)
        L = self.p.length
        tol = self.opt.rtol
        fl = self.noise
        self.res = max(a, b)
        return max(a / (tol * max(F, Mo / L) + fl), b / (tol * max(Mo, F * L) + fl * L))

    def _solve(self, rhs: np.ndarray, shift: float = 0.0) -> np.ndarray:
        return self.tan.solve(rhs, shift)

    def _factor(self):
        self.tan.symmetrize()
        return self.tan.cholesky()

    def is_stable(self) -> bool:
        """Cholesky of the symmetric part of the reduced tangent (assembled at
        the current state) succeeds iff it is positive definite."""
        if self.p.free.size == 0:
            return True
        return self._factor() is not None

    def lowest_eigenvalue(self) -> float:
        """Lowest eigenvalue of the symmetric part of the reduced tangent; its
        inverse iteration starts from self.modes when set (a warm start's) and
        leaves its final block there (6N, k: full DOF vectors)."""
        if self.p.free.size == 0:
            return math.inf
        c = self._factor()
        p = self.p
        start = None
        if self.modes is not None and self.modes.shape[0] == 6 * p.X.shape[0]:
            start = self.modes[p.free]
        lmin, V = self.tan.lowest_eigenvalue(c, start=start)
        if V is not None:
            self.modes = np.zeros((6 * p.X.shape[0], V.shape[1]))
            self.modes[p.free] = V
        return lmin

    def lowest_mode(self) -> tuple[float, np.ndarray]:
        """Lowest eigenpair of the symmetric part of the reduced tangent."""
        self.tan.symmetrize()
        return self.tan.lowest_mode()

    def above_substrate(self) -> bool:
        if not self.substrate or self.p.free_nodes.size == 0:
            return True
        return bool(self.x[self.p.free_nodes, 0].min() >= -self.sub_tol)

    def _limit(self, d_f: np.ndarray, frac: float) -> float:
        """Damping factor so one iteration moves no node by more than frac of
        the model length nor turns one by more than 1 rad."""
        du, dw = _increment_maxima(d_f, self.p.free)
        s = 1.0
        if du > frac * self.p.length:
            s = frac * self.p.length / du
        if dw * s > 1.0:
            s = 1.0 / dw
        return s

    # ----------------------------------------------------------------- Newton
    def newton(self, lam: float, max_iter: int, shifted: bool = False,
               loose: bool = False, stall: bool = False) -> tuple[bool, int]:
        """Newton-Raphson at fixed lam from the current state.

        loose: intermediate path state, residual to path_rtol only (the next
        step corrects what is left; the final state and stops use rtol).

        shifted: where the tangent is indefinite, solve with K + mu I (mu above
        the most negative eigenvalue), a descent step that leaves saddles; the
        iteration then converges only to a stable state.
        """
        p = self.p
        opt = self.opt
        fe = self.load(lam)
        last = math.inf
        res0 = None
        d = np.zeros(6 * p.X.shape[0])
        loose_ratio = opt.path_rtol / opt.rtol
        mu = 0.0
        res_prev = math.inf
        back = 0  # back-offs of the current increment (line search)
        polished = False
        xs = Rs = None
        s = 1.0
        for it in range(max_iter + 1):
            self.assemble(want_k=True)
            r = self.fint - fe
            res = self.residual_norm(r, fe)
            if xs is not None and not shifted and back < 6 and (
                    not math.isfinite(res) or res > opt.line_search * res_prev):
                # the full increment blew the residual up: back off along it
                self.x[:] = xs
                self.Rg[:] = Rs
                s *= 0.25
                back += 1
                self._advance(d, s, again=True)
                continue
            if not math.isfinite(res):
                return False, it
            if res0 is None:
                res0 = res
            elif res > 1e10 * max(res0, 1.0):
                return False, it
            elif stall and not shifted and it >= opt.stall_iter and res > res0:
                return False, it  # diverging: a smaller step is cheaper
            shift = 0.0
            if shifted and not self.is_stable():
                # smallest tried shift making sym(K) + mu I definite; the
                # eigenvalue is computed only the first time (it is costly)
                if mu <= 0.0:
                    lmin, _ = self.lowest_mode()
                    mu = max(-2.0 * lmin, 1e-300)
                for _ in range(30):  # is_stable() left the symmetric part in tan
                    if self.tan.cholesky(mu) is not None:
                        break
                    mu *= 4.0
                shift = mu
            if ((res <= 1.0 and (last <= opt.utol or res <= 1e-3)) or (loose and res <= loose_ratio)
                    or (res <= 1e3 and last <= 1e-3 * opt.utol)):  # stalled on round-off
                if (not loose and not shifted and res > 1e-3 and not polished
                        and last > 1e-3 * opt.utol and it < max_iter):
                    # a final state let through by its small increment: one
                    # more correction (the tangent is at hand). Where Newton
                    # happened to land at res ~ 1e-3 or at ~1 decided a
                    # reaction's accuracy (case F's end force: 1e-12 or 3e-9
                    # EI/L, both within rtol), and the extrapolation
                    # predictor changed where it lands
                    polished = True
                    res = 2.0  # fall through to the correction below
            if ((res <= 1.0 and (last <= opt.utol or res <= 1e-3)) or (loose and res <= loose_ratio)
                    or (res <= 1e3 and last <= 1e-3 * opt.utol)):  # stalled on round-off
                if shifted and shift != 0.0:
                    return False, it  # back on the saddle
                if self.nt_on and _stress_gap(self.plt, self.plocal, p.EA, p.l0) > opt.stress_gap:
                    # the stability test needs this state's own tangent where
                    # the mixed tangent's stresses differ from it by more than
                    # path_rtol (the accuracy of a loose path state); below,
                    # the two agree as closely as the state does
                    self.nt_on = False
                    self.assemble(want_k=True)
                return True, it
            if it == max_iter:
                break
            d_f = self._solve(-r[p.free], shift)
            s = self._limit(d_f, 0.05 if shifted else 0.5)
            d[p.free] = d_f
            if not shifted:
                xs = self.x.copy()
                Rs = self.Rg.copy()
            res_prev = res
            back = 0
            self._advance(d, s)
            du, dw = _increment_maxima(d_f, p.free)
            last = s * max(du / p.length, dw)
        return False, max_iter

    def _set_dp(self, dlam: float, dg: float) -> None:
        p = self.p
        self.dp[:] = 0.0
        self.dp[p.pdofs] = np.where(p.protational, dg, dlam) * p.pvals
        self.dlam_step, self.dg_step = dlam, dg

    def predict(self, lam_new: float, general: bool = False) -> None:
        """Tangent predictor: the prescribed increments in self.dp and the load
        change, carried into the free DOFs by the current tangent (reused from
        the last assembly when the state has not moved since). general: self.dp
        is not a combination of the support motions (warm start)."""
        p = self.p
        kx, kR = self._kstate
        if (general or kx.shape != self.x.shape or not np.array_equal(kx, self.x)
                or not np.array_equal(kR, self.Rg)):
            self.assemble(want_k=True, use_dp=general)
        if general:
            kdp = self.kdp1[0]
        else:  # dp = dlam dp2[0] + dg dp2[1]
            kdp = self.dlam_step * self.kdp2[0] + self.dg_step * self.kdp2[1]
        r = self.fint - self.load(lam_new)
        d_f = self._solve(-(r[p.free] + kdp[p.free]))
        d = self.dp.copy()
        d[p.free] = d_f * self._limit(d_f, 0.5)
        self._advance(d, 1.0)

    def _remember(self) -> None:
        """Keep the current (accepted) state for the extrapolation predictor:
        the last extrapolate + 1 of them, none while an imperfection fades."""
        k = self.opt.extrapolate
        if k <= 0 or (self.f_imp is not None and self.lam < self.imp_end):
            return
        self.history.append((self.x.copy(), self.Rg.copy(), self.g, self.plocal.copy()))
        del self.history[:-(k + 1)]

    def extrapolate(self, g_new: float) -> None:
        """Move to the Lagrange extrapolation in g of the remembered states
        (the current one last), the prescribed DOFs by self.dp exactly, and
        give the next tangent the extrapolated local deformations as its
        stresses (the mixed Newton's, see Options.extrapolate)."""
        h = self.history
        s = [e[2] for e in h]
        weights = []
        for j in range(len(h)):
            w = 1.0
            for m in range(len(h)):
                if m != j:
                    w *= (g_new - s[m]) / (s[j] - s[m])
            weights.append(w)
        d = np.zeros(self.x.size * 2)
        dj = np.empty_like(d)
        self.plt[:] = weights[-1] * h[-1][3]
        for j in range(len(h) - 1):
            relative_spins(h[j][1], self.Rg, dj)  # spins taking Rg to state j's
            dj.reshape(-1, 6)[:, :3] = h[j][0] - self.x
            d += weights[j] * dj
            self.plt += weights[j] * h[j][3]
        pd = self.p.pdofs
        d[pd] = self.dp[pd]
        apply_increment(self.x, self.Rg, d, 1.0)
        self.nt_on = True

    def step(self, lam_new: float, loose: bool = False) -> tuple[bool, int]:
        """Predictor and Newton from the current state to lam_new; returns
        (converged, linear solves: the tangent predictor's counts as one)."""
        g_new = self.gfun(lam_new)
        h = lam_new - self.lam
        self._set_dp(h, g_new - self.g)
        self.extrapolated = (self.mixed_on and not self.tangent_next
                             and len(self.history) >= 2
                             and np.array_equal(self.history[-1][0], self.x))
        self.tangent_next = False
        if self.extrapolated:
            self.extrapolate(g_new)
            self.lam, self.g = lam_new, g_new
            self._pending = (None, 1.0)
            return self.newton(lam_new, self.opt.max_iter, loose=loose, stall=True)
        self.predict(lam_new)
        if self.mixed_on and self.path_start:
            # the first step has no states to extrapolate the stresses from:
            # its tangent keeps the start's own (the reference's: none).
            # Linearized along the predictor they are grossly compressive
            # (the chords' shortening by the bow is second order), and from
            # there the mixed Newton diverged and the consistent one took
            # 6-8 iterations; with the start's stresses it takes 3-5
            self.plt[:] = self.pl_base
        xp = self.x.copy()
        Rp = self.Rg.copy()
        applied = None
        if self.opt.second_order and self.corr is not None and not self.mixed:
            # the last step's Newton correction, scaled as h^2: the predictor's
            # second-order error if the path's curvature varies slowly. Kept
            # only where it lowers the residual (two force-only assemblies).
            fe = self.load(lam_new)
            self.assemble(want_k=False)
            r0 = self.residual_norm(self.fint - fe, fe)
            c = self.corr * (h / self.corr_h) ** 2
            c[self.p.pdofs] = 0.0
            apply_increment(self.x, self.Rg, c, 1.0)
            self.assemble(want_k=False)
            if self.residual_norm(self.fint - fe, fe) < r0:
                xp[:] = self.x
                Rp[:] = self.Rg
                applied = c
            else:
                self.x[:] = xp
                self.Rg[:] = Rp
        self.lam, self.g = lam_new, g_new
        # a path step that diverges is cut back: give up early when Newton is
        # quadratic where it converges (mixed) or the steps are capped (memory)
        ok, it = self.newton(lam_new, self.opt.max_iter, loose=loose,
                             stall=self.memory or self.mixed)
        if ok:
            corr = np.zeros(self.x.size * 2)
            relative_spins(self.Rg, Rp, corr)
            corr.reshape(-1, 6)[:, :3] = self.x - xp
            if applied is not None:
                corr += applied  # the whole second-order term of this step
            self._pending = (corr, h)
        return ok, it + 1

    def save(self):
        return self.x.copy(), self.Rg.copy(), self.lam, self.g

    def restore(self, s) -> None:
        self.x[:], self.Rg[:], self.lam, self.g = s[0], s[1], s[2], s[3]
        self.nt_on = False

    # ------------------------------------------------------------ acceptance
    def recover(self) -> bool:
        """From a converged unstable state: perturb along the lowest eigenmode
        towards +X and re-converge with the shifted Newton iteration."""
        p = self.p
        base = self.save()
        for amp in self.opt.perturbation:
            self.restore(base)
            self.assemble(want_k=True)
            lmin, v = self.lowest_mode()
            if lmin >= 0:
                return True
            phi = np.zeros(6 * p.X.shape[0])
            phi[p.free] = v
            xs = phi.reshape(-1, 6)[:, 0]
            s = xs.sum()
            if abs(s) < 1e-12 * np.abs(xs).max(initial=0.0):
                s = xs[np.argmax(np.abs(xs))]
            if s < 0:
                phi = -phi
            m = np.abs(phi.reshape(-1, 6)[:, :3]).max()
            if m == 0.0:
                m = np.abs(phi).max() * p.length
            apply_increment(self.x, self.Rg, phi, amp * p.length / m)
            self.nt_on = False
            ok, _ = self.newton(self.lam, 4 * self.opt.max_iter, shifted=True)
            if ok and self.is_stable() and self.above_substrate():
                return True
        self.restore(base)
        self.assemble(want_k=True)
        return False

    def accept(self, before, prev_inc) -> tuple[bool, str, bool]:
        """Checks of a converged step; may move the state (eigenmode recovery).
        Returns (accepted, reason if not, branch switched)."""
        switched = False
        if self.opt.require_stable and not self.is_stable():
            if self.extrapolated:
                # near a critical point the extrapolation can land beyond
                # it, where the tangent path stops: the step is re-taken
                # with the tangent predictor before any branch is switched
                # (the sliced general-28 took another stable branch at lam
                # 0.0014 otherwise)
                return False, UNSTABLE_EXTRAPOLATION, False
            if not self.recover():
                return False, "unstable and no stable state along the lowest eigenmode", False
            switched = True
            self._measure("eigenmode perturbation towards +X")
        if not self.above_substrate():
            return False, "below the substrate", switched
        if self.opt.reject_reversal and prev_inc is not None and not switched:
            inc = self.x - before[0]
            if float(np.sum(inc * prev_inc)) < 0.0:
                return False, "reverses the direction of motion", switched
        return True, "", switched

    def _measure(self, m: str) -> None:
        if m not in self.record.measures:
            self.record.measures.append(m)

    def _snapshot(self) -> None:
        self.snapshots.append(Snapshot(self.lam, self.x.copy(), self.triads(), self.reactions()))

    # ------------------------------------------------------------------ paths
    def run_path(self, lam_end: float = 1.0, t0: float | None = None) -> None:
        """Follow the path from the current state to lam_end (raises SolverError)."""
        opt = self.opt
        t0 = time.perf_counter() if t0 is None else t0
        if self.lead != 1.0:
            self._measure(f"rotation lead g = lam^{self.lead:g}")
        if self.f_imp is not None:
            if self.model.bias is not None:
                self._measure(f"the model's imperfection load, removed by lam = {self.imp_end:g}")
            else:
                self._measure(f"upward load imperfection {self.opt.imperfection:g} L, "
                              f"removed by lam = {self.opt.imperfection_end:g}")
            if self.lam == 0.0:  # the bias acts at lam = 0: start from its equilibrium
                ok, _ = self.newton(0.0, opt.max_iter)
                if not ok:
                    raise SolverError("no equilibrium under the imperfection load", 0.0, self.res)
        stops = {float(s) for s in opt.stops if self.lam < s < lam_end} | {lam_end}
        if self.f_imp is not None and self.lam < self.imp_end < lam_end:
            stops.add(self.imp_end)  # land exactly where the bias is gone
        stops = sorted(stops)
        self.history.clear()
        self.assemble(want_k=False)  # this state's own local deformations
        self._remember()
        if self.mixed and opt.extrapolate > 0:
            self.mixed_on = True  # the first step with the start's stresses
        self.path_start = True
        dlam = opt.dlam0
        cap = math.inf  # path_memory: bound on the next step after a failed one
        prev_inc = None
        attempts = 0
        reason = "step size below dlam_min"
        while self.lam < lam_end:
            attempts += 1
            if attempts > opt.max_steps:
                raise SolverError("too many steps", self.lam, self.res)
            if opt.cancel is not None and opt.cancel():
                raise SolverError("cancelled", self.lam, self.res)
            if opt.max_wall_time is not None and time.perf_counter() - t0 > opt.max_wall_time:
                raise SolverError("wall-time limit reached", self.lam, self.res)
            lam = self.lam
            target = lam + min(dlam, cap, self.dlam_u, opt.dlam_max)
            if self.th_max > 0.0:
                gmax = self.g + opt.rot_step / self.th_max
                target = min(target, gmax ** (1.0 / self.lead) if gmax < 1.0 else lam_end)
            stop = next(s for s in stops if s > lam)
            clipped = target >= stop - 0.05 * (target - lam)
            if clipped:
                target = stop
            before = self.save()
            ok, it = self.step(target, loose=not clipped)
            if ok:
                ok, reason, switched = self.accept(before, prev_inc)
            else:
                reason = "Newton did not converge"
            if not ok:
                self.restore(before)
                self.record.rejected_steps += 1
                if reason == UNSTABLE_EXTRAPOLATION:
                    self.tangent_next = True
                    continue
                if self.mixed and not self.mixed_on and reason == "Newton did not converge":
                    # the first step from the reference: where the consistent
                    # tangent diverges (the eq. 22 framework, twisted ends)
                    # the mixed one converged at the same size
                    self.mixed_on = True
                    continue
                dlam = opt.cut_back * (target - lam)
                if self.memory:
                    cap = opt.cap_fraction * (target - lam)
                if dlam < opt.dlam_min:
                    raise SolverError(reason, self.lam, self.res)
                continue
            prev_inc = self.x - before[0]
            self.mixed_on = self.mixed
            self.path_start = False
            if switched:
                self.history.clear()  # another branch: its states do not extrapolate
            self._remember()
            self.corr, self.corr_h = (None, 1.0) if switched else self._pending
            self.record.load_factors.append(self.lam)
            self.record.iterations.append(it)
            if self.lam == stop and stop != lam_end and stop in opt.stops:
                self._snapshot()
            step = target - lam
            if self.memory:
                cap *= opt.cap_growth
            if it <= opt.easy_iter:
                grow = opt.fast_growth if it <= opt.fast_iter else 2.0
                dlam = grow * step if not clipped else max(dlam, step)
            elif it > 10:
                dlam = 0.5 * step
            else:
                dlam = step if not clipped else max(dlam, step)

    def warm_start(self, start: Solution) -> bool:
        """Initial guess from a nearby solution; Newton at lam = 1. True if accepted."""
        p = self.p
        if start.positions.shape != self.x.shape:
            return False
        self.x[:] = p.X + start.displacements
        self.Rg[:] = start.rotations
        self.modes = start.modes  # the final eigenvalue's iteration starts from them
        self.nt_on = False
        self.mixed_on = self.mixed  # a deformed start: the linearized forces are good
        moved = np.abs(start.positions - start.displacements - p.X).max() > 1e-9 * p.length
        if moved and start.triads.shape == self.Rg.shape:
            # a start on another reference (not carried over by the caller)
            carried = carried_start(start, self.model, p)
            if carried is not None:
                self.x[:], self.Rg[:] = carried
                self._measure("warm start carried onto the new reference")
        # increments from the guess to the new supports' final state
        self.dp[:] = 0.0
        for s in self.model.supports:
            n = s.node
            for k in range(3):
                if s.dofs[k]:
                    self.dp[6 * n + k] = p.X[n, k] + float(s.displacement[k]) - self.x[n, k]
            if all(s.dofs[3:]):
                target = expm_so3(np.asarray(s.rotation, dtype=float))
                self.dp[6 * n + 3:6 * n + 6] = logm_so3(target @ self.Rg[n].T)
        self.predict(1.0, general=True)
        self.lam = self.g = 1.0
        ok, it = self.newton(1.0, self.opt.warm_start_max_iter)
        if ok and (not self.opt.require_stable or self.is_stable()) and self.above_substrate():
            self.record.load_factors.append(1.0)
            self.record.iterations.append(it + 1)
            self.record.warm_start = True
            self._measure("warm start")
            return True
        return False

    def reset(self) -> None:
        self.nt_on = False
        self.x[:] = self.p.X
        self.Rg[:] = np.eye(3)
        self.lam = self.g = 0.0

    # ---------------------------------------------------------------- results
    def triads(self) -> np.ndarray:
        return np.einsum("nij,njk->nik", self.Rg, self.p.T0)

    def reactions(self) -> np.ndarray:
        r = (self.fint - self.load(self.lam)).reshape(-1, 6)
        return np.array([r[s.node] for s in self.model.supports]).reshape(-1, 6)

    def max_strain(self) -> np.ndarray:
        p = self.p
        pl = self.plocal
        axial = np.abs(pl[:, 0]) / p.l0
        ks = np.maximum(np.abs(4 * pl[:, 2] + 2 * pl[:, 5]), np.abs(2 * pl[:, 2] + 4 * pl[:, 5]))
        kw = np.maximum(np.abs(4 * pl[:, 3] + 2 * pl[:, 6]), np.abs(2 * pl[:, 3] + 4 * pl[:, 6]))
        return axial + kw / p.l0 * p.half_t + ks / p.l0 * p.half_w

    def solution(self) -> Solution:
        kx, kR = self._kstate
        if not (self._k_own and kx.shape == self.x.shape and np.array_equal(kx, self.x)
                and np.array_equal(kR, self.Rg)):
            self.nt_on = False  # the final state's own tangent: its stability and eigenvalue
            self.assemble(want_k=True)
        lmin = self.lowest_eigenvalue()
        return Solution(
            positions=self.x.copy(), triads=self.triads(), reactions=self.reactions(),
            max_strain=self.max_strain(), lowest_eigenvalue=lmin,
            stable=bool(lmin > 0.0), path=self.record,
            displacements=self.x - self.p.X, rotations=self.Rg.copy(),
            snapshots=self.snapshots, n_elements=int(self.p.elements.shape[0]),
            modes=self.modes,
        )


def _bias_retry(ps: PathSolver, model: FrameModel, exc: SolverError, attempt: int) -> bool:
    """Whether solve() restarts this failed path with a 3x stronger upward bias."""
    return (ps.f_imp is not None and model.bias is None and attempt < IMPERFECTION_RETRIES
            and ("substrate" in exc.reason or "unstable" in exc.reason))


def solve(model: FrameModel, options: Options | None = None,
          start: Solution | None = None) -> Solution:
    """Equilibrium of the model at load factor 1 along a stable path.

    start: a Solution of a model with the same nodes/elements count (a nearby
    design) to warm-start from; falls back to the full path if that fails
    (ignored when options.stops asks for intermediate snapshots).
    Raises SolverError when no accepted state at lam = 1 is reached.
    """
    t0 = time.perf_counter()
    ps = PathSolver(model, options)
    done = False
    if start is not None and not ps.opt.stops:
        done = ps.warm_start(start)
        if not done:
            ps.reset()
            ps.record = PathRecord(measures=["warm start failed: full path"],
                                   tangents=ps.record.tangents)
    if not done:
        measures = list(ps.record.measures)
        for attempt in range(IMPERFECTION_RETRIES + 1):
            try:
                try:
                    ps.run_path(1.0, t0)
                except SolverError as exc:
                    if (not ps.mixed or exc.reason in ("cancelled", "wall-time limit reached")
                            or _bias_retry(ps, model, exc, attempt)):
                        raise
                    # what the displacement-based Newton solves stays solved:
                    # near a critical point of the sliced general-28 the mixed
                    # tangent cycled while the consistent one, with its path
                    # memory and second-order predictor, got through
                    opt = dataclasses.replace(ps.opt, mixed_newton=False)
                    measures.append(f"mixed Newton failed ({exc.reason} at lam = "
                                    f"{exc.load_fraction:.3g}): the displacement-based Newton")
                    spent = ps.record.tangents
                    ps = PathSolver(model, opt)
                    ps.record = PathRecord(measures=list(measures), tangents=spent)
                    ps.run_path(1.0, t0)
                break
            except SolverError as exc:
                # a curved flat ribbon with unrotated ends can dip below the
                # substrate before a small upward bias has chosen its side: try
                # again from the flat state with a stronger bias, which is gone
                # by lam = imperfection_end either way
                if not _bias_retry(ps, model, exc, attempt):
                    raise
                opt = dataclasses.replace(ps.opt, imperfection=3.0 * ps.opt.imperfection)
                spent = ps.record.tangents
                ps = PathSolver(model, opt)
                measures.append(f"retried with the upward bias at {opt.imperfection:g} L "
                                f"({exc.reason} at lam = {exc.load_fraction:.3g})")
                ps.record = PathRecord(measures=list(measures), tangents=spent)
        ps.record.imperfection = ps.opt.imperfection
    sol = ps.solution()
    sol.path.wall_time = time.perf_counter() - t0
    return sol
