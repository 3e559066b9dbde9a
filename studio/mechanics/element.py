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
  derived here exactly, including the variation of eta = q1/q2 (Battini keeps
  only the length variation), so the tangent is the exact derivative of the
  internal forces; tests check it against finite differences.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from studio.mechanics.rotations import dts_inv_t, expm_so3, logm_so3, ts_inv

# local elongation direction in the 12 local DOFs: du = r_hat . dp
_RHAT = np.array([-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0])


@njit(cache=True)
def element_forces(x1, x2, Rg1, Rg2, R0, l0, EA, GJ, EIy, EIz, fg, Kg, pl, want_k):
    """Internal force fg (12) and tangent Kg (12x12, if want_k) of one element.

    pl (7) receives the local deformations [u, theta_1, theta_2] (mm, rad).
    """
    rhat = _RHAT
    d = x2 - x1
    ln2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
    ln = math.sqrt(ln2)
    r1 = d / ln
    Q1 = Rg1 @ R0
    Q2 = Rg2 @ R0
    qg = 0.5 * (Q1[:, 1] + Q2[:, 1])
    r3 = np.cross(r1, qg)
    r3 /= math.sqrt(r3[0] * r3[0] + r3[1] * r3[1] + r3[2] * r3[2])
    r2 = np.cross(r3, r1)
    Rr = np.empty((3, 3))
    Rr[:, 0] = r1
    Rr[:, 1] = r2
    Rr[:, 2] = r3
    Rb1 = Rr.T @ Q1
    Rb2 = Rr.T @ Q2
    th1 = logm_so3(Rb1)
    th2 = logm_so3(Rb2)
    # (l^2 - l0^2)/(l + l0) avoids cancelling two nearly equal lengths
    ub = (ln2 - l0 * l0) / (ln + l0)
    pl[0] = ub
    pl[1:4] = th1
    pl[4:7] = th2

    q1 = r1[0] * qg[0] + r1[1] * qg[1] + r1[2] * qg[2]
    q2 = r2[0] * qg[0] + r2[1] * qg[1] + r2[2] * qg[2]
    qa = Rb1[:, 1].copy()  # node 1's e_y in the element frame
    qb = Rb2[:, 1].copy()
    eta = q1 / q2
    e11 = qa[0] / q2
    e12 = qa[1] / q2
    e21 = qb[0] / q2
    e22 = qb[1] / q2
    # G^T: local spin of the element frame in terms of the local DOF variations
    GT = np.zeros((3, 12))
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
    B = np.zeros((7, 12))
    B[0, :] = rhat
    for i in range(3):
        for j in range(12):
            B[1 + i, j] = -GT[i, j]
            B[4 + i, j] = -GT[i, j]
        B[1 + i, 3 + i] += 1.0
        B[4 + i, 9 + i] += 1.0

    # local linear element in the additive local rotations
    kx = GJ / l0
    ky = EIy / l0
    kz = EIz / l0
    N = EA / l0 * ub
    ma1 = np.empty(3)
    ma2 = np.empty(3)
    tors = kx * (th2[0] - th1[0])
    ma1[0] = -tors
    ma2[0] = tors
    ma1[1] = ky * (4.0 * th1[1] + 2.0 * th2[1])
    ma2[1] = ky * (2.0 * th1[1] + 4.0 * th2[1])
    ma1[2] = kz * (4.0 * th1[2] + 2.0 * th2[2])
    ma2[2] = kz * (2.0 * th1[2] + 4.0 * th2[2])
    T1 = ts_inv(th1)
    T2 = ts_inv(th2)
    m1 = T1.T @ ma1  # moments conjugate to the local spins
    m2 = T2.T @ ma2
    fl = np.empty(7)
    fl[0] = N
    fl[1:4] = m1
    fl[4:7] = m2
    floc = B.T @ fl
    for b in range(4):
        fg[3 * b:3 * b + 3] = Rr @ floc[3 * b:3 * b + 3]
    if not want_k:
        return

    # K_l = B_a^T K_a B_a + K_h
    Kr = np.zeros((6, 6))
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
    Ba = np.zeros((6, 6))
    Ba[0:3, 0:3] = T1
    Ba[3:6, 3:6] = T2
    Kl = np.zeros((7, 7))
    Kl[0, 0] = EA / l0
    Kl[1:7, 1:7] = Ba.T @ Kr @ Ba
    Kl[1:4, 1:4] += dts_inv_t(th1, ma1) @ T1
    Kl[4:7, 4:7] += dts_inv_t(th2, ma2) @ T2
    Kloc = B.T @ Kl @ B

    # variation of the element frame acting on the local forces: -Q G^T
    Qf = np.zeros((12, 3))
    for b in range(4):
        f0 = floc[3 * b]
        f1 = floc[3 * b + 1]
        f2 = floc[3 * b + 2]
        Qf[3 * b, 1] = -f2
        Qf[3 * b, 2] = f1
        Qf[3 * b + 1, 0] = f2
        Qf[3 * b + 1, 2] = -f0
        Qf[3 * b + 2, 0] = -f1
        Qf[3 * b + 2, 1] = f0
    Kloc -= Qf @ GT

    # variation of G: -sum_k msum_k dg_k/dp
    ms = m1 + m2
    dqa = np.empty((3, 12))  # d(qa)/dp = -skew(qa) P_1
    dqb = np.empty((3, 12))
    for j in range(12):
        pa0 = B[1, j]
        pa1 = B[2, j]
        pa2 = B[3, j]
        pb0 = B[4, j]
        pb1 = B[5, j]
        pb2 = B[6, j]
        dqa[0, j] = -(qa[1] * pa2 - qa[2] * pa1)
        dqa[1, j] = -(qa[2] * pa0 - qa[0] * pa2)
        dqb[0, j] = -(qb[1] * pb2 - qb[2] * pb1)
        dqb[1, j] = -(qb[2] * pb0 - qb[0] * pb2)
    iq22 = 1.0 / (q2 * q2)
    for j in range(12):
        dq1 = 0.5 * (dqa[0, j] + dqb[0, j])
        dq2 = 0.5 * (dqa[1, j] + dqb[1, j])
        deta = (dq1 * q2 - q1 * dq2) * iq22
        de11 = (dqa[0, j] * q2 - qa[0] * dq2) * iq22
        de12 = (dqa[1, j] * q2 - qa[1] * dq2) * iq22
        de21 = (dqb[0, j] * q2 - qb[0] * dq2) * iq22
        de22 = (dqb[1, j] * q2 - qb[1] * dq2) * iq22
        dl = rhat[j]
        dge = deta / ln - eta * dl / ln2
        Kloc[2, j] -= ms[0] * dge
        Kloc[8, j] += ms[0] * dge
        Kloc[3, j] -= ms[0] * 0.5 * de12
        Kloc[4, j] += ms[0] * 0.5 * de11
        Kloc[9, j] -= ms[0] * 0.5 * de22
        Kloc[10, j] += ms[0] * 0.5 * de21
        if dl != 0.0:
            # g_2, g_3 scale with 1/l: dg = -g dl / l
            for i in range(12):
                Kloc[i, j] += (ms[1] * GT[1, i] + ms[2] * GT[2, i]) * dl / ln

    # to global: Kg = E Kloc E^T, E = diag(Rr, Rr, Rr, Rr)
    for a in range(4):
        for b in range(4):
            blk = Rr @ Kloc[3 * a:3 * a + 3, 3 * b:3 * b + 3] @ Rr.T
            Kg[3 * a:3 * a + 3, 3 * b:3 * b + 3] = blk


@njit(cache=True)
def assemble(x, Rg, elements, R0e, l0, EA, GJ, EIy, EIz, rmap, bw, ab, fint, want_k,
             dp, kdp, use_dp, plocal):
    """Internal forces fint (6N) and the banded free-free tangent ab of all elements.

    ab uses LAPACK general-band storage with bw sub- and super-diagonals:
    ab[bw + i - j, j] = K[i, j] for reduced DOFs i, j (rmap >= 0). If use_dp,
    kdp (6N) receives K dp (dp: full DOF vector of prescribed increments).
    plocal (M, 7) receives the local deformations of every element.
    """
    fint[:] = 0.0
    if want_k:
        ab[:, :] = 0.0
    if use_dp:
        kdp[:] = 0.0
    fg = np.empty(12)
    Kg = np.empty((12, 12))
    pl = np.empty(7)
    dofs = np.empty(12, dtype=np.int64)
    for e in range(elements.shape[0]):
        na = elements[e, 0]
        nb = elements[e, 1]
        element_forces(x[na], x[nb], Rg[na], Rg[nb], R0e[e], l0[e], EA[e], GJ[e],
                       EIy[e], EIz[e], fg, Kg, pl, want_k or use_dp)
        plocal[e, :] = pl
        for k in range(6):
            dofs[k] = 6 * na + k
            dofs[6 + k] = 6 * nb + k
        for a in range(12):
            fint[dofs[a]] += fg[a]
        if want_k:
            for a in range(12):
                ia = rmap[dofs[a]]
                if ia < 0:
                    continue
                for b in range(12):
                    ib = rmap[dofs[b]]
                    if ib >= 0:
                        ab[bw + ia - ib, ib] += Kg[a, b]
        if use_dp:
            for a in range(12):
                s = 0.0
                for b in range(12):
                    s += Kg[a, b] * dp[dofs[b]]
                kdp[dofs[a]] += s


@njit(cache=True)
def apply_increment(x, Rg, d, scale):
    """x += scale d_u; Rg <- expm(scale d_w) Rg, node by node (d: 6N)."""
    for n in range(x.shape[0]):
        for k in range(3):
            x[n, k] += scale * d[6 * n + k]
        w = scale * d[6 * n + 3:6 * n + 6]
        if w[0] != 0.0 or w[1] != 0.0 or w[2] != 0.0:
            Rg[n] = expm_so3(w) @ Rg[n]


@njit(cache=True)
def symmetric_upper_band(ab, bw, out):
    """Upper band (Cholesky layout) of the symmetric part of a general band."""
    n = ab.shape[1]
    for j in range(n):
        for i in range(max(0, j - bw), j + 1):
            out[bw + i - j, j] = 0.5 * (ab[bw + i - j, j] + ab[bw + j - i, i])
