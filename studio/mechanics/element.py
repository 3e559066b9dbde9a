"""The two-node 3D co-rotational beam element (numba kernels).

Formulation: Battini & Pacoste 2002, "Co-rotational beam elements with warping
effects in instability problems", CMAME 191:1755-1789, Sec. 3, without warping.

- Global DOFs per node: translation u (mm) and a spatial spin w (rad); nodal
  rotations are stored as matrices Rg (rotation from the reference triad) and
  updated multiplicatively, Rg <- expm(skew(dw)) Rg.
- Element reference frame R0 = [x0 y0 z0], x0 = chord, y0 = e1 (thickness
  direction), z0 = e2 = e3 x e1 (width direction). Current nodal frames
  Q_i = Rg_i R0. The current element frame R_r = [r1 r2 r3]: r1 along the
  current chord, r3 = r1 x q / |r1 x q| with q = (Q_1 + Q_2) e_y / 2.
- Local rotations theta_i = log(R_r^T Q_i); local elongation u = l - l0.
- Local linear Euler-Bernoulli element: N = EA/l0 u, torsion GJ/l0, bending
  (4, 2) EI/l0 about y (= e1, the strong axis: I_strong) and about z (= e2,
  the weak axis: I_weak).
- Consistent tangent: B^T K_l B with K_l = B_a^T K_a B_a + K_h (the T_s^{-1}
  transformation of the local rotations and its derivative), the variation of
  the element frame (-Q G^T) and the variation of G itself. The last term is
  derived here from scratch, including the variations of eta = q1/q2 and of
  the eta_ij through the nodal frames (written as d(q_i)/dp = -skew(q_i) P_i),
  so the tangent is the exact derivative of the internal forces; tests check
  it against finite differences.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from studio.mechanics.rotations import dts_inv_t_into, logm_into, ts_inv_into

# local elongation direction in the 12 local DOFs: du = r_hat . dp
# the columns of G^T that can be nonzero (local DOFs uy1, uz1, wx1, wy1, uy2, uz2, wx2, wy2)
_GTCOLS = np.array([1, 2, 3, 4, 7, 8, 9, 10])
_RHAT = np.array([-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0])


@njit(cache=True)
def make_work():
    """Scratch arrays of one element evaluation (allocated once per assembly;
    integer-indexed sub-arrays are free in numba, reshaped views are not)."""
    return (np.empty((10, 3, 3)), np.empty((8, 3)), np.empty((4, 7, 12)), np.empty((1, 7, 7)),
            np.empty((2, 6, 6)), np.empty((12, 12)), np.empty((2, 12)))


@njit(cache=True, inline="always")
def _mm3(A, B, out):
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]


@njit(cache=True, inline="always")
def _mtm3(A, B, out):
    for i in range(3):
        for j in range(3):
            out[i, j] = A[0, i] * B[0, j] + A[1, i] * B[1, j] + A[2, i] * B[2, j]


@njit(cache=True, inline="always")
def element_forces(x1, x2, Rg1, Rg2, R0, l0, EA, GJ, EIy, EIz, fg, Kg, pl, want_k, wk,
                   plt, use_plt):
    """Internal force fg (12) and tangent Kg (12x12, if want_k) of one element.

    pl (7) receives the local deformations [u, theta_1, theta_2] (mm, rad);
    wk is the scratch tuple of make_work(). use_plt: the stresses of the
    tangent's geometric terms come from the local deformations plt (7)
    instead of pl (the solver's mixed Newton; fg is always the element's
    own); else the consistent tangent. Written with explicit loops and no
    allocation: at this size BLAS calls and heap arrays cost more than the flops.
    """
    rhat = _RHAT
    d0 = x2[0] - x1[0]
    d1 = x2[1] - x1[1]
    d2 = x2[2] - x1[2]
    ln2 = d0 * d0 + d1 * d1 + d2 * d2
    ln = math.sqrt(ln2)
    M3, V3, A7, S7, S6, Kloc, V12 = wk
    Q1 = M3[0]
    Q2 = M3[1]
    _mm3(Rg1, R0, Q1)
    _mm3(Rg2, R0, Q2)
    Rr = M3[2]
    r1 = V3[0]
    qg = V3[1]
    r1[0] = d0 / ln
    r1[1] = d1 / ln
    r1[2] = d2 / ln
    for i in range(3):
        qg[i] = 0.5 * (Q1[i, 1] + Q2[i, 1])
    r30 = r1[1] * qg[2] - r1[2] * qg[1]
    r31 = r1[2] * qg[0] - r1[0] * qg[2]
    r32 = r1[0] * qg[1] - r1[1] * qg[0]
    nr = math.sqrt(r30 * r30 + r31 * r31 + r32 * r32)
    r30 /= nr
    r31 /= nr
    r32 /= nr
    Rr[0, 0] = r1[0]
    Rr[1, 0] = r1[1]
    Rr[2, 0] = r1[2]
    Rr[0, 2] = r30
    Rr[1, 2] = r31
    Rr[2, 2] = r32
    Rr[0, 1] = r31 * r1[2] - r32 * r1[1]
    Rr[1, 1] = r32 * r1[0] - r30 * r1[2]
    Rr[2, 1] = r30 * r1[1] - r31 * r1[0]
    Rb1 = M3[3]
    Rb2 = M3[4]
    _mtm3(Rr, Q1, Rb1)
    _mtm3(Rr, Q2, Rb2)
    th1 = V3[2]
    th2 = V3[3]
    logm_into(Rb1, th1)
    logm_into(Rb2, th2)
    # (l^2 - l0^2)/(l + l0) avoids cancelling two nearly equal lengths
    ub = (ln2 - l0 * l0) / (ln + l0)
    pl[0] = ub
    for i in range(3):
        pl[1 + i] = th1[i]
        pl[4 + i] = th2[i]

    q1 = Rr[0, 0] * qg[0] + Rr[1, 0] * qg[1] + Rr[2, 0] * qg[2]
    q2 = Rr[0, 1] * qg[0] + Rr[1, 1] * qg[1] + Rr[2, 1] * qg[2]
    qa0, qa1, qa2 = Rb1[0, 1], Rb1[1, 1], Rb1[2, 1]  # node 1's e_y in the element frame
    qb0, qb1, qb2 = Rb2[0, 1], Rb2[1, 1], Rb2[2, 1]
    eta = q1 / q2
    e11 = qa0 / q2
    e12 = qa1 / q2
    e21 = qb0 / q2
    e22 = qb1 / q2
    # G^T: local spin of the element frame in terms of the local DOF variations
    GT = A7[0]  # rows 0..2 used
    GT[:, :] = 0.0
    GT[0, 2] = eta / ln
    GT[0, 3] = 0.5 * e12
    GT[0, 4] = -0.5 * e11
    GT[0, 8] = -eta / ln
    GT[0, 9] = 0.5 * e22
    GT[0, 10] = -0.5 * e21
    GT[1, 2] = 1.0 / ln
    GT[1, 8] = -1.0 / ln
    GT[2, 1] = -1.0 / ln
    GT[2, 7] = 1.0 / ln
    # B: [r_hat; P], P = [0 I 0 0; 0 0 0 I] - [G^T; G^T] maps to local spins
    B = A7[1]
    for j in range(12):
        B[0, j] = rhat[j]
        for i in range(3):
            B[1 + i, j] = -GT[i, j]
            B[4 + i, j] = -GT[i, j]
    for i in range(3):
        B[1 + i, 3 + i] += 1.0
        B[4 + i, 9 + i] += 1.0

    # local linear element in the additive local rotations
    kx = GJ / l0
    ky = EIy / l0
    kz = EIz / l0
    N = EA / l0 * ub
    ma1 = V3[4]
    ma2 = V3[5]
    tors = kx * (th2[0] - th1[0])
    ma1[0] = -tors
    ma2[0] = tors
    ma1[1] = ky * (4.0 * th1[1] + 2.0 * th2[1])
    ma2[1] = ky * (2.0 * th1[1] + 4.0 * th2[1])
    ma1[2] = kz * (4.0 * th1[2] + 2.0 * th2[2])
    ma2[2] = kz * (2.0 * th1[2] + 4.0 * th2[2])
    T1 = M3[5]
    T2 = M3[6]
    ts_inv_into(th1, T1)
    ts_inv_into(th2, T2)
    fl = V12[0]  # first 7: [N, m1, m2], m_i = T_i^T ma_i conjugate to the local spins
    fl[0] = N
    for i in range(3):
        fl[1 + i] = T1[0, i] * ma1[0] + T1[1, i] * ma1[1] + T1[2, i] * ma1[2]
        fl[4 + i] = T2[0, i] * ma2[0] + T2[1, i] * ma2[1] + T2[2, i] * ma2[2]
    floc = V12[1]
    for j in range(12):
        s = 0.0
        for i in range(7):
            s += B[i, j] * fl[i]
        floc[j] = s
    for b in range(4):
        o = 3 * b
        for i in range(3):
            fg[o + i] = Rr[i, 0] * floc[o] + Rr[i, 1] * floc[o + 1] + Rr[i, 2] * floc[o + 2]
    if not want_k:
        return
    if use_plt:  # the mixed Newton's stresses: fl, floc, ma from plt
        fl[0] = EA / l0 * plt[0]
        tors = kx * (plt[4] - plt[1])
        ma1[0] = -tors
        ma2[0] = tors
        ma1[1] = ky * (4.0 * plt[2] + 2.0 * plt[5])
        ma2[1] = ky * (2.0 * plt[2] + 4.0 * plt[5])
        ma1[2] = kz * (4.0 * plt[3] + 2.0 * plt[6])
        ma2[2] = kz * (2.0 * plt[3] + 4.0 * plt[6])
        for i in range(3):
            fl[1 + i] = T1[0, i] * ma1[0] + T1[1, i] * ma1[1] + T1[2, i] * ma1[2]
            fl[4 + i] = T2[0, i] * ma2[0] + T2[1, i] * ma2[1] + T2[2, i] * ma2[2]
        for j in range(12):
            s = 0.0
            for i in range(7):
                s += B[i, j] * fl[i]
            floc[j] = s

    # K_l = B_a^T K_a B_a + K_h, with B_a = diag(1, T1, T2)
    Kl = S7[0]
    Kl[:, :] = 0.0
    Kl[0, 0] = EA / l0
    Kr = S6[0]
    Kr[:, :] = 0.0
    Kr[0, 0] = kx
    Kr[0, 3] = -kx
    Kr[3, 0] = -kx
    Kr[3, 3] = kx
    Kr[1, 1] = 4.0 * ky
    Kr[1, 4] = 2.0 * ky
    Kr[4, 1] = 2.0 * ky
    Kr[4, 4] = 4.0 * ky
    Kr[2, 2] = 4.0 * kz
    Kr[2, 5] = 2.0 * kz
    Kr[5, 2] = 2.0 * kz
    Kr[5, 5] = 4.0 * kz
    KB = S6[1]  # Kr Ba
    for i in range(6):
        for j in range(3):
            KB[i, j] = Kr[i, 0] * T1[0, j] + Kr[i, 1] * T1[1, j] + Kr[i, 2] * T1[2, j]
            KB[i, 3 + j] = Kr[i, 3] * T2[0, j] + Kr[i, 4] * T2[1, j] + Kr[i, 5] * T2[2, j]
    for i in range(3):
        for j in range(6):
            Kl[1 + i, 1 + j] = T1[0, i] * KB[0, j] + T1[1, i] * KB[1, j] + T1[2, i] * KB[2, j]
            Kl[4 + i, 1 + j] = T2[0, i] * KB[3, j] + T2[1, i] * KB[4, j] + T2[2, i] * KB[5, j]
    H1 = M3[7]
    H2 = M3[8]
    dts_inv_t_into(th1, ma1, H1)
    dts_inv_t_into(th2, ma2, H2)
    for i in range(3):
        for j in range(3):
            Kl[1 + i, 1 + j] += H1[i, 0] * T1[0, j] + H1[i, 1] * T1[1, j] + H1[i, 2] * T1[2, j]
            Kl[4 + i, 4 + j] += H2[i, 0] * T2[0, j] + H2[i, 1] * T2[1, j] + H2[i, 2] * T2[2, j]
    # B^T Kl B with B = S - H: S = [r_hat; I_sel] picks DOFs, H = [0; G^T; G^T].
    # Expanded by hand so only G^T's eight nonzero columns cost flops.
    Ka3 = A7[2]  # cols 0..2: Kl[:, 1:4] + Kl[:, 4:7], so that Kl H = Ka3 G^T
    Kb3 = M3[9]  # the 3x3 core of H^T Kl H (the slot is reused as T below)
    for i in range(7):
        for c in range(3):
            Ka3[i, c] = Kl[i, 1 + c] + Kl[i, 4 + c]
    for c in range(3):
        for e in range(3):
            Kb3[c, e] = Ka3[1 + c, e] + Ka3[4 + c, e]
    W = A7[3]  # Kl H
    for i in range(7):
        for j in range(12):
            W[i, j] = 0.0
    for t in range(8):
        j = _GTCOLS[t]
        g0 = GT[0, j]
        g1 = GT[1, j]
        g2 = GT[2, j]
        for i in range(7):
            W[i, j] = Ka3[i, 0] * g0 + Ka3[i, 1] * g1 + Ka3[i, 2] * g2  # (Kl H)[i, j]
    # Kloc = H^T Kl H
    for a in range(12):
        for b in range(12):
            Kloc[a, b] = 0.0
    for t in range(8):
        b = _GTCOLS[t]
        m0 = Kb3[0, 0] * GT[0, b] + Kb3[0, 1] * GT[1, b] + Kb3[0, 2] * GT[2, b]
        m1 = Kb3[1, 0] * GT[0, b] + Kb3[1, 1] * GT[1, b] + Kb3[1, 2] * GT[2, b]
        m2 = Kb3[2, 0] * GT[0, b] + Kb3[2, 1] * GT[1, b] + Kb3[2, 2] * GT[2, b]
        for u in range(8):
            a = _GTCOLS[u]
            Kloc[a, b] = GT[0, a] * m0 + GT[1, a] * m1 + GT[2, a] * m2
    # - S^T (Kl H) - (H^T Kl) S + S^T Kl S, S rows: 0 -> (-1 @ col 0, +1 @ col 6),
    # 1..3 -> cols 3..5, 4..6 -> cols 9..11
    for j in range(12):
        Kloc[0, j] += W[0, j]
        Kloc[6, j] -= W[0, j]
        for c in range(3):
            Kloc[3 + c, j] -= W[1 + c, j]
            Kloc[9 + c, j] -= W[4 + c, j]
    # (H^T Kl)[a, s] = sum_c GT[c, a] (Kl[1 + c, s] + Kl[4 + c, s])
    for s_ in range(7):
        k0 = Kl[1, s_] + Kl[4, s_]
        k1 = Kl[2, s_] + Kl[5, s_]
        k2 = Kl[3, s_] + Kl[6, s_]
        for t in range(8):
            a = _GTCOLS[t]
            v = GT[0, a] * k0 + GT[1, a] * k1 + GT[2, a] * k2
            if s_ == 0:
                Kloc[a, 0] += v
                Kloc[a, 6] -= v
            elif s_ < 4:
                Kloc[a, 2 + s_] -= v
            else:
                Kloc[a, 5 + s_] -= v
    for r in range(7):
        ca = 3 + r - 1 if r < 4 else 9 + r - 4
        for s_ in range(7):
            cb = 3 + s_ - 1 if s_ < 4 else 9 + s_ - 4
            v = Kl[r, s_]
            if r == 0 and s_ == 0:
                Kloc[0, 0] += v
                Kloc[0, 6] -= v
                Kloc[6, 0] -= v
                Kloc[6, 6] += v
            elif r == 0:
                Kloc[0, cb] -= v
                Kloc[6, cb] += v
            elif s_ == 0:
                Kloc[ca, 0] -= v
                Kloc[ca, 6] += v
            else:
                Kloc[ca, cb] += v

    # variation of the element frame acting on the local forces: -Q G^T,
    # Q = blocks skew(floc_b)
    for b in range(4):
        o = 3 * b
        f0 = floc[o]
        f1 = floc[o + 1]
        f2 = floc[o + 2]
        for t in range(8):
            j = _GTCOLS[t]
            g0 = GT[0, j]
            g1 = GT[1, j]
            g2 = GT[2, j]
            Kloc[o, j] -= -f2 * g1 + f1 * g2
            Kloc[o + 1, j] -= f2 * g0 - f0 * g2
            Kloc[o + 2, j] -= -f1 * g0 + f0 * g1

    # variation of G: -sum_k msum_k dg_k/dp; d(q_a)/dp = -skew(q_a) P_1
    ms0 = fl[1] + fl[4]
    ms1 = fl[2] + fl[5]
    ms2 = fl[3] + fl[6]
    iq22 = 1.0 / (q2 * q2)
    for j in range(12):
        pa0 = B[1, j]
        pa1 = B[2, j]
        pa2 = B[3, j]
        pb0 = B[4, j]
        pb1 = B[5, j]
        pb2 = B[6, j]
        dqa0 = -(qa1 * pa2 - qa2 * pa1)
        dqa1 = -(qa2 * pa0 - qa0 * pa2)
        dqb0 = -(qb1 * pb2 - qb2 * pb1)
        dqb1 = -(qb2 * pb0 - qb0 * pb2)
        dq1 = 0.5 * (dqa0 + dqb0)
        dq2 = 0.5 * (dqa1 + dqb1)
        deta = (dq1 * q2 - q1 * dq2) * iq22
        de11 = (dqa0 * q2 - qa0 * dq2) * iq22
        de12 = (dqa1 * q2 - qa1 * dq2) * iq22
        de21 = (dqb0 * q2 - qb0 * dq2) * iq22
        de22 = (dqb1 * q2 - qb1 * dq2) * iq22
        dl = rhat[j]
        dge = deta / ln - eta * dl / ln2
        Kloc[2, j] -= ms0 * dge
        Kloc[8, j] += ms0 * dge
        Kloc[3, j] -= ms0 * 0.5 * de12
        Kloc[4, j] += ms0 * 0.5 * de11
        Kloc[9, j] -= ms0 * 0.5 * de22
        Kloc[10, j] += ms0 * 0.5 * de21
        if dl != 0.0:
            # g_2, g_3 scale with 1/l: dg = -g dl / l
            for i in range(12):
                Kloc[i, j] += (ms1 * GT[1, i] + ms2 * GT[2, i]) * dl / ln

    # to global: Kg = E Kloc E^T, E = diag(Rr, Rr, Rr, Rr)
    T = M3[9]
    for a in range(4):
        oa = 3 * a
        for b in range(4):
            ob = 3 * b
            for i in range(3):  # T = Kloc_ab Rr^T
                for j in range(3):
                    T[i, j] = (Kloc[oa + i, ob] * Rr[j, 0] + Kloc[oa + i, ob + 1] * Rr[j, 1]
                               + Kloc[oa + i, ob + 2] * Rr[j, 2])
            for i in range(3):
                for j in range(3):
                    Kg[oa + i, ob + j] = (Rr[i, 0] * T[0, j] + Rr[i, 1] * T[1, j]
                                          + Rr[i, 2] * T[2, j])


@njit(cache=True)
def assemble(x, Rg, elements, R0e, l0, EA, GJ, EIy, EIz, rmap, bw, ab, fint, want_k,
             dp, kdp, use_dp, plocal, n0, Bb, Ctb, Db, plt, use_plt, Rre, Lin, store):
    """Internal forces fint (6N) and the bordered free-free tangent of all elements.

    The reduced tangent is K = [[A, B], [C, D]]: A holds the reduced DOFs
    below n0 (everything but the rigid joints' DOFs, numbered last) in
    LAPACK's dgbsv band storage with bw sub- and super-diagonals,
    ab[2 bw + i - j, j] = A[i, j]; the border is dense: Bb (n0, nb) = B,
    Ctb (n0, nb) = C^T, Db (nb, nb) = D. With n0 = the number of reduced DOFs
    (nb = 0) this is the plain band. If use_dp, kdp (nv, 6N) receives K dp
    for each row of dp (nv, 6N: full DOF vectors of prescribed increments;
    elements they do not touch are skipped). plocal (M, 7) receives the local
    deformations of every element. use_plt: the tangent's stresses come
    from the local deformations plt (M, 7) instead of the elements' own (the
    solver's mixed Newton; fint is always the elements' own). store (with
    the tangent): Rre (M, 3, 3) and Lin (M, 24) receive each element's frame
    and what the derivative of its local deformations needs (the nonzeros of
    G^T, T_s^-1 of both ends): linearized_local's input.
    """
    fint[:] = 0.0
    if want_k:
        ab[:, :] = 0.0
        Bb[:, :] = 0.0
        Ctb[:, :] = 0.0
        Db[:, :] = 0.0
    if use_dp:
        kdp[:, :] = 0.0
    fg = np.empty(12)
    Kg = np.empty((12, 12))
    pl = np.empty(7)
    dofs = np.empty(12, dtype=np.int64)
    ra = np.empty(12, dtype=np.int64)
    wk = make_work()
    for e in range(elements.shape[0]):
        na = elements[e, 0]
        nb = elements[e, 1]
        element_forces(x[na], x[nb], Rg[na], Rg[nb], R0e[e], l0[e], EA[e], GJ[e],
                       EIy[e], EIz[e], fg, Kg, pl, want_k or use_dp, wk, plt[e], use_plt)
        plocal[e, :] = pl
        if want_k and store:
            M3 = wk[0]
            GT = wk[2][0]
            Rre[e] = M3[2]
            Lin[e, 0] = GT[0, 2]
            Lin[e, 1] = GT[0, 3]
            Lin[e, 2] = GT[0, 4]
            Lin[e, 3] = GT[0, 9]
            Lin[e, 4] = GT[0, 10]
            Lin[e, 5] = GT[1, 2]
            for i in range(3):
                for j in range(3):
                    Lin[e, 6 + 3 * i + j] = M3[5, i, j]
                    Lin[e, 15 + 3 * i + j] = M3[6, i, j]
        for k in range(6):
            dofs[k] = 6 * na + k
            dofs[6 + k] = 6 * nb + k
        for a in range(12):
            fint[dofs[a]] += fg[a]
        if want_k:
            inband = True
            for a in range(12):
                ra[a] = rmap[dofs[a]]
                if ra[a] < 0 or ra[a] >= n0:
                    inband = False
            if inband:  # most elements: no support, no joint; column by column
                for b in range(12):
                    ib = ra[b]
                    o = 2 * bw - ib
                    for a in range(12):
                        ab[o + ra[a], ib] += Kg[a, b]
            else:
                for a in range(12):
                    ia = ra[a]
                    if ia < 0:
                        continue
                    for b in range(12):
                        ib = ra[b]
                        if ib < 0:
                            continue
                        if ia < n0:
                            if ib < n0:
                                ab[2 * bw + ia - ib, ib] += Kg[a, b]
                            else:
                                Bb[ia, ib - n0] += Kg[a, b]
                        elif ib < n0:
                            Ctb[ib, ia - n0] += Kg[a, b]
                        else:
                            Db[ia - n0, ib - n0] += Kg[a, b]
        if use_dp:
            for v in range(dp.shape[0]):
                touched = False
                for b in range(12):
                    if dp[v, dofs[b]] != 0.0:
                        touched = True
                if not touched:
                    continue
                for a in range(12):
                    s = 0.0
                    for b in range(12):
                        s += Kg[a, b] * dp[v, dofs[b]]
                    kdp[v, dofs[a]] += s


@njit(cache=True)
def apply_increment(x, Rg, d, scale):
    """x += scale d_u; Rg <- expm(scale d_w) Rg, node by node (d: 6N).

    Rodrigues' formula and the 3x3 product written out: no allocation per node."""
    Rn = np.empty((3, 3))
    for n in range(x.shape[0]):
        o = 6 * n
        for k in range(3):
            x[n, k] += scale * d[o + k]
        w0 = scale * d[o + 3]
        w1 = scale * d[o + 4]
        w2 = scale * d[o + 5]
        t2 = w0 * w0 + w1 * w1 + w2 * w2
        if t2 == 0.0:
            continue
        if t2 < 1e-8:
            a = 1.0 - t2 / 6.0 + t2 * t2 / 120.0
            b = 0.5 - t2 / 24.0 + t2 * t2 / 720.0
        else:
            t = math.sqrt(t2)
            a = math.sin(t) / t
            b = (1.0 - math.cos(t)) / t2
        # E = I + a skew(w) + b skew(w)^2, skew^2 = w w^T - |w|^2 I
        e00 = 1.0 + b * (w0 * w0 - t2)
        e11 = 1.0 + b * (w1 * w1 - t2)
        e22 = 1.0 + b * (w2 * w2 - t2)
        e01 = -a * w2 + b * w0 * w1
        e10 = a * w2 + b * w0 * w1
        e02 = a * w1 + b * w0 * w2
        e20 = -a * w1 + b * w0 * w2
        e12 = -a * w0 + b * w1 * w2
        e21 = a * w0 + b * w1 * w2
        for j in range(3):
            r0 = Rg[n, 0, j]
            r1 = Rg[n, 1, j]
            r2 = Rg[n, 2, j]
            Rn[0, j] = e00 * r0 + e01 * r1 + e02 * r2
            Rn[1, j] = e10 * r0 + e11 * r1 + e12 * r2
            Rn[2, j] = e20 * r0 + e21 * r1 + e22 * r2
        for i in range(3):
            for j in range(3):
                Rg[n, i, j] = Rn[i, j]


@njit(cache=True)
def relative_spins(Ra, Rb, out):
    """out (6N): zero translations and, per node, log(Ra Rb^T), the spatial spin
    taking Rb to Ra."""
    M = np.empty((3, 3))
    th = np.empty(3)
    for n in range(Ra.shape[0]):
        for i in range(3):
            for j in range(3):
                M[i, j] = (Ra[n, i, 0] * Rb[n, j, 0] + Ra[n, i, 1] * Rb[n, j, 1]
                           + Ra[n, i, 2] * Rb[n, j, 2])
        logm_into(M, th)
        out[6 * n + 3:6 * n + 6] = th


@njit(cache=True)
def linearized_local(elements, Rre, Lin, d, dpl):
    """dpl (M, 7) <- the first-order change of every element's local
    deformations [u, theta_1, theta_2] under the increment d (6N: global
    translations and spins), from assemble's Rre and Lin at the current
    state: du = r_hat . p, dtheta_i = T_s^-1(theta_i) (w_i - G^T p) in the
    element frame. The mixed Newton's tangent after the increment takes its stresses
    from plocal + scale dpl instead of from the updated state, whose chords
    a rotation lengthens by its square (why: see the solver)."""
    dl = np.empty(12)
    for e in range(elements.shape[0]):
        na = elements[e, 0]
        nb = elements[e, 1]
        for b in range(4):
            o = 6 * (na if b < 2 else nb) + 3 * (b % 2)
            for i in range(3):
                dl[3 * b + i] = (Rre[e, 0, i] * d[o] + Rre[e, 1, i] * d[o + 1]
                                 + Rre[e, 2, i] * d[o + 2])
        g = Lin[e]
        # the element frame's spin: G^T dl (its nonzeros, see element_forces)
        s0 = g[0] * (dl[2] - dl[8]) + g[1] * dl[3] + g[2] * dl[4] + g[3] * dl[9] + g[4] * dl[10]
        s1 = g[5] * (dl[2] - dl[8])
        s2 = g[5] * (dl[7] - dl[1])
        dpl[e, 0] = dl[6] - dl[0]
        a0 = dl[3] - s0
        a1 = dl[4] - s1
        a2 = dl[5] - s2
        b0 = dl[9] - s0
        b1 = dl[10] - s1
        b2 = dl[11] - s2
        for i in range(3):
            dpl[e, 1 + i] = g[6 + 3 * i] * a0 + g[7 + 3 * i] * a1 + g[8 + 3 * i] * a2
            dpl[e, 4 + i] = g[15 + 3 * i] * b0 + g[16 + 3 * i] * b1 + g[17 + 3 * i] * b2
