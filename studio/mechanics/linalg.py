"""Banded (and bordered banded) linear algebra of the reduced tangent, through
LAPACK directly (the scipy.linalg front ends cost more than the
factorisations at this size).

Storage (Fortran order, so LAPACK takes the arrays without copying):
- general band for dgbsv: K[i, j] at ab[2 bw + i - j, j], shape (3 bw + 1, n);
- symmetric upper band for dpbtrf: K[i, j] (i <= j) at abu[bw + i - j, j].
- a framework's tangent K = [[A, B], [C, D]] (BorderedTangent): A (n0 x n0)
  in the band arrays, the rigid joints' nb DOFs as a dense border
  B (n0 x nb), C^T (n0 x nb) and D (nb x nb).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sps
from numba import njit
from scipy.linalg import eig_banded, lapack
from scipy.sparse.linalg import eigsh, splu


def band_arrays(n: int, bw: int) -> tuple[np.ndarray, np.ndarray]:
    """Zeroed general-band and symmetric-upper-band arrays."""
    return np.zeros((3 * bw + 1, n), order="F"), np.zeros((bw + 1, n), order="F")


@njit(cache=True)
def _lu_factor_nopivot(ab, bw, lu):
    """Banded LU without pivoting (Doolittle) of ab into lu (ab unchanged).

    The reduced tangent of a structure is close to symmetric and, away from
    critical points, definite: pivoting is not needed, as in skyline FE
    solvers. Returns False on a tiny pivot (the caller then pivots).
    Only the band's 2 bw + 1 rows are used (the top bw rows of the storage
    are LAPACK's room for pivoting fill), and each column is copied in just
    before its first update: one pass over the memory instead of a copy of
    the whole storage and then the factorization (a framework's band is
    ~0.8 MB, larger than the cache)."""
    n = ab.shape[1]
    d = 2 * bw
    big = 0.0
    for k in range(n):
        big = max(big, abs(ab[d, k]))
    tiny = 1e-13 * big
    for j in range(min(n, bw + 1)):
        for r in range(bw, 3 * bw + 1):
            lu[r, j] = ab[r, j]
    col = np.empty(bw)  # multipliers of column k, apart from lu (no aliasing)
    for k in range(n):
        jn = k + bw + 1  # the column that enters the active window
        if jn < n:
            for r in range(bw, 3 * bw + 1):
                lu[r, jn] = ab[r, jn]
        piv = lu[d, k]
        if abs(piv) <= tiny:
            return False
        m = min(n - 1, k + bw) - k
        for t in range(m):
            v = lu[d + 1 + t, k] / piv
            lu[d + 1 + t, k] = v
            col[t] = v
        for j in range(k + 1, k + m + 1):
            ukj = lu[d + k - j, j]
            if ukj != 0.0:
                o = d + k + 1 - j
                for t in range(m):
                    lu[o + t, j] -= col[t] * ukj
    return True


@njit(cache=True)
def _lu_solve_factored(lu, bw, x):
    """x <- K^-1 x in place, column by column, from _lu_factor_nopivot's lu (x: (n, k))."""
    n = lu.shape[1]
    d = 2 * bw
    for c in range(x.shape[1]):
        for k in range(n):  # L y = b (unit lower)
            xk = x[k, c]
            if xk != 0.0:
                for i in range(k + 1, min(n - 1, k + bw) + 1):
                    x[i, c] -= lu[d + i - k, k] * xk
        for k in range(n - 1, -1, -1):  # U x = y
            x[k, c] /= lu[d, k]
            xk = x[k, c]
            for i in range(max(0, k - bw), k):
                x[i, c] -= lu[d + i - k, k] * xk


@njit(cache=True)
def _lower_solve(lu, bw, x):
    """x <- L^-1 x in place (x: (n, k)) with L the unit lower factor of
    _lu_factor_nopivot; rows before a column's first nonzero cost nothing."""
    n = lu.shape[1]
    d = 2 * bw
    for c in range(x.shape[1]):
        for k in range(n):
            xk = x[k, c]
            if xk != 0.0:
                for i in range(k + 1, min(n - 1, k + bw) + 1):
                    x[i, c] -= lu[d + i - k, k] * xk


@njit(cache=True)
def _upper_solve(lu, bw, x):
    """x <- U^-1 x in place (x: (n, k)), U the upper factor of _lu_factor_nopivot."""
    n = lu.shape[1]
    d = 2 * bw
    for c in range(x.shape[1]):
        for k in range(n - 1, -1, -1):
            x[k, c] /= lu[d, k]
            xk = x[k, c]
            for i in range(max(0, k - bw), k):
                x[i, c] -= lu[d + i - k, k] * xk


@njit(cache=True)
def _upper_t_solve(lu, bw, x):
    """x <- U^-T x in place (x: (n, k)); rows before a column's first nonzero
    cost nothing (U^T is lower triangular)."""
    n = lu.shape[1]
    d = 2 * bw
    for c in range(x.shape[1]):
        for k in range(n):
            if x[k, c] != 0.0:
                x[k, c] /= lu[d, k]
                xk = x[k, c]
                for j in range(k + 1, min(n - 1, k + bw) + 1):
                    x[j, c] -= lu[d + k - j, j] * xk


@njit(cache=True)
def _dense_solve(S, g):
    """g <- S^-1 g by Gaussian elimination with partial pivoting, S overwritten
    (the Schur complement: nb x nb, a few dozen); False if S is singular."""
    n = S.shape[0]
    for k in range(n):
        p = k
        for i in range(k + 1, n):
            if abs(S[i, k]) > abs(S[p, k]):
                p = i
        if S[p, k] == 0.0:
            return False
        if p != k:
            for j in range(n):
                S[k, j], S[p, j] = S[p, j], S[k, j]
            g[k], g[p] = g[p], g[k]
        for i in range(k + 1, n):
            f = S[i, k] / S[k, k]
            if f != 0.0:
                for j in range(k + 1, n):
                    S[i, j] -= f * S[k, j]
                g[i] -= f * g[k]
    for k in range(n - 1, -1, -1):
        v = g[k]
        for j in range(k + 1, n):
            v -= S[k, j] * g[j]
        g[k] = v / S[k, k]
    return True


@njit(cache=True)
def _rows_copy(B):
    """A C-ordered copy of a border block and the mask of its nonzero rows.

    The border's sweeps below run row by row over all its columns at once
    and skip inactive rows: a column-by-column sweep spends its time testing
    the zeros of every column (~0.2 ms per sweep at 7 joints)."""
    n0, nb = B.shape
    out = np.empty((n0, nb))
    active = np.zeros(n0, dtype=np.bool_)
    for c in range(nb):
        for i in range(n0):
            v = B[i, c]
            out[i, c] = v
            if v != 0.0:
                active[i] = True
    return out, active


@njit(cache=True)
def _lower_rows(lu, bw, x, active):
    """x <- L^-1 x (L of _lu_factor_nopivot), x (n, k) C-ordered; active
    marks the rows that may be nonzero, updated as the sweep fills them."""
    n = lu.shape[1]
    d = 2 * bw
    k_ = x.shape[1]
    for k in range(n):
        if not active[k]:
            continue
        for i in range(k + 1, min(n - 1, k + bw) + 1):
            m = lu[d + i - k, k]
            if m != 0.0:
                active[i] = True
                for c in range(k_):
                    x[i, c] -= m * x[k, c]


@njit(cache=True)
def _upper_t_rows(lu, bw, x, active):
    """x <- U^-T x (U of _lu_factor_nopivot), as _lower_rows."""
    n = lu.shape[1]
    d = 2 * bw
    k_ = x.shape[1]
    for k in range(n):
        if not active[k]:
            continue
        p = lu[d, k]
        for c in range(k_):
            x[k, c] /= p
        for j in range(k + 1, min(n - 1, k + bw) + 1):
            u = lu[d + k - j, j]
            if u != 0.0:
                active[j] = True
                for c in range(k_):
                    x[j, c] -= u * x[k, c]


@njit(cache=True)
def _band_ut_rows(cf, x, active):
    """x <- U^-T x for the upper Cholesky factor cf in LAPACK's band storage
    (U[i, j] at cf[kd + i - j, j]), as _lower_rows."""
    kd = cf.shape[0] - 1
    n = cf.shape[1]
    k_ = x.shape[1]
    for k in range(n):
        if not active[k]:
            continue
        p = cf[kd, k]
        for c in range(k_):
            x[k, c] /= p
        for j in range(k + 1, min(n - 1, k + kd) + 1):
            u = cf[kd + k - j, j]
            if u != 0.0:
                active[j] = True
                for c in range(k_):
                    x[j, c] -= u * x[k, c]


@njit(cache=True)
def _schur_update(S, W, V, rows):
    """S -= W^T V over the given rows (the others are zero in W or V); a row
    of a chain end is nonzero only in its own joint's columns."""
    nb = S.shape[0]
    for i in rows:
        for a in range(nb):
            wa = W[i, a]
            if wa != 0.0:
                for b in range(nb):
                    S[a, b] -= wa * V[i, b]


@njit(cache=True)
def _schur_solve(lu, bw, B, Ct, D, shift, rhs, x):
    """x = K^-1 rhs for K = [[A, B], [C, D]] (+ shift I), lu: A's factors from
    _lu_factor_nopivot, Ct = C^T. With V = L^-1 B and W = U^-T C^T the Schur
    complement is S = D - W^T V; both are nonzero only near the chain ends at
    the joints (assembly numbers each chain towards its joint), so they cost
    little, and x costs one forward and one backward sweep, as a band alone.
    False if S is singular."""
    n0, nb = B.shape
    V, av = _rows_copy(B)
    W, aw = _rows_copy(Ct)
    _lower_rows(lu, bw, V, av)
    _upper_t_rows(lu, bw, W, aw)
    S = D.copy()
    for a in range(nb):
        S[a, a] += shift
    _schur_update(S, W, V, np.flatnonzero(av & aw))
    y = np.empty((n0, 1))
    y[:, 0] = rhs[:n0]
    _lower_solve(lu, bw, y)
    g = rhs[n0:].copy()
    for i in np.flatnonzero(aw):
        for a in range(nb):
            g[a] -= W[i, a] * y[i, 0]
    if not _dense_solve(S, g):
        return False
    for i in np.flatnonzero(av):
        for b in range(nb):
            y[i, 0] -= V[i, b] * g[b]
    _upper_solve(lu, bw, y)
    x[:n0] = y[:, 0]
    x[n0:] = g
    return True


@njit(cache=True)
def _band_ut_solve(c, x):
    """x <- U^-T x in place (x: (n, k), C-ordered), U the upper Cholesky
    factor in LAPACK's band storage (U[i, j] at c[kd + i - j, j]); rows
    before a column's first nonzero cost nothing. All k columns in one
    sweep, the factor read once (it was read once per column: 0.44 -> 0.31
    ms for the final eigenvalue's 4 columns at 2,784 unknowns; each
    column's operations in the same order, so the same numbers)."""
    kd = c.shape[0] - 1
    n = c.shape[1]
    m = x.shape[1]
    for k in range(n):
        p = c[kd, k]
        for col in range(m):
            if x[k, col] != 0.0:
                x[k, col] /= p
        for j in range(k + 1, min(n - 1, k + kd) + 1):
            u = c[kd + k - j, j]
            for col in range(m):
                xk = x[k, col]
                if xk != 0.0:
                    x[j, col] -= u * xk


@njit(cache=True)
def _band_u_solve(c, x):
    """x <- U^-1 x in place (x: (n, k), C-ordered), U as in _band_ut_solve."""
    kd = c.shape[0] - 1
    n = c.shape[1]
    m = x.shape[1]
    for k in range(n - 1, -1, -1):
        p = c[kd, k]
        for col in range(m):
            x[k, col] /= p
        for i in range(max(0, k - kd), k):
            u = c[kd + i - k, k]
            for col in range(m):
                x[i, col] -= u * x[k, col]


@njit(cache=True)
def _dense_cholesky(S):
    """Lower Cholesky factor of S in place; False if S is not positive definite."""
    n = S.shape[0]
    for j in range(n):
        d = S[j, j]
        for k in range(j):
            d -= S[j, k] * S[j, k]
        if not d > 0.0:
            return False
        d = math.sqrt(d)
        S[j, j] = d
        for i in range(j + 1, n):
            v = S[i, j]
            for k in range(j):
                v -= S[i, k] * S[j, k]
            S[i, j] = v / d
        for i in range(j):
            S[i, j] = 0.0
    return True


@njit(cache=True)
def _bordered_cholesky(c, Bs, Ds, shift):
    """(G = U^-T B_s, the lower Cholesky factor of D_s + shift I - G^T G, ok)
    for A_s = U^T U (c): the Schur complement of the symmetric part, whose
    definiteness with A_s's is that of the whole."""
    G, active = _rows_copy(Bs)
    _band_ut_rows(c, G, active)
    S = Ds.copy()
    for a in range(S.shape[0]):
        S[a, a] += shift
    _schur_update(S, G, G, np.flatnonzero(active))
    ok = _dense_cholesky(S)
    return G, S, ok


@njit(cache=True)
def _bordered_cholesky_solve(c, G, L, X):
    """X <- K_s^-1 X (X: (n0 + nb, k)) from _bordered_cholesky's factors."""
    n0 = c.shape[1]
    nb = L.shape[0]
    Y = np.ascontiguousarray(X[:n0])
    _band_ut_solve(c, Y)
    mark = np.zeros(n0, dtype=np.bool_)
    for i in range(n0):
        for a in range(nb):
            if G[i, a] != 0.0:
                mark[i] = True
    rows = np.flatnonzero(mark)
    for col in range(X.shape[1]):
        g = X[n0:, col].copy()
        for i in rows:
            for a in range(nb):
                g[a] -= G[i, a] * Y[i, col]
        for a in range(nb):  # L z = g, L^T xb = z
            v = g[a]
            for k in range(a):
                v -= L[a, k] * g[k]
            g[a] = v / L[a, a]
        for a in range(nb - 1, -1, -1):
            v = g[a]
            for k in range(a + 1, nb):
                v -= L[k, a] * g[k]
            g[a] = v / L[a, a]
        for i in rows:
            for b in range(nb):
                Y[i, col] -= G[i, b] * g[b]
        X[n0:, col] = g
    _band_u_solve(c, Y)
    X[:n0] = Y


@njit(cache=True)
def _lu_solve_nopivot(ab, bw, rhs, lu, x):
    """x = K^-1 rhs by the banded LU without pivoting of a copy of ab; False
    on a tiny pivot (the caller then pivots)."""
    if not _lu_factor_nopivot(ab, bw, lu):
        return False
    x2 = x.reshape((x.shape[0], 1))
    x2[:, 0] = rhs
    _lu_solve_factored(lu, bw, x2)
    return True


def solve_general(ab: np.ndarray, bw: int, rhs: np.ndarray,
                  lu: np.ndarray | None = None) -> np.ndarray:
    """x with K x = rhs; ab is not modified. lu: optional scratch like ab."""
    x = np.empty_like(rhs)
    if _lu_solve_nopivot(ab, bw, rhs, np.empty_like(ab) if lu is None else lu, x):
        return x
    _, _, x, info = lapack.dgbsv(bw, bw, ab, rhs)  # partial pivoting
    if info != 0:
        return np.full_like(rhs, np.nan)
    return x


@njit(cache=True)
def symmetric_part(ab, bw, out):
    """Upper band of (K + K^T)/2 from the general band of K."""
    n = ab.shape[1]
    d = 2 * bw
    for j in range(n):
        for i in range(max(0, j - bw), j + 1):
            out[bw + i - j, j] = 0.5 * (ab[d + i - j, j] + ab[d + j - i, i])


def cholesky(abu: np.ndarray) -> np.ndarray | None:
    """Upper Cholesky factor of a symmetric band, None if not positive definite."""
    c, info = lapack.dpbtrf(abu)
    return c if info == 0 else None


def _inverse_iteration(n: int, solve, k: int, rtol: float, max_iter: int,
                       start: np.ndarray | None = None) -> tuple[float, np.ndarray]:
    """(lowest eigenvalue, the last block (n, k)) of a positive definite
    matrix from solve(V) = K^-1 V: block inverse iteration with Rayleigh-Ritz.

    start (n, j): vectors to begin with, e.g. the block of a nearby matrix
    (a warm start's previous solution), at most k - 1 of them; the block is
    filled up with a deterministic random start, so every eigenvector keeps
    a component in it whatever start holds."""
    rng = np.random.default_rng(12345)
    V = rng.standard_normal((n, k))
    if start is not None and start.ndim == 2 and start.shape[0] == n and start.shape[1]:
        j = min(start.shape[1], k - 1)
        V[:, :j] = start[:, :j]
    V = np.linalg.qr(V)[0]
    mu_old = 0.0
    for _ in range(max_iter):
        Z = solve(V)
        H = V.T @ Z  # Rayleigh quotient of K^-1 on span(V)
        w, Y = np.linalg.eigh(0.5 * (H + H.T))
        mu = w[-1]
        V = np.linalg.qr(Z @ Y[:, ::-1])[0]  # the Ritz vectors, lowest eigenvalue first
        if abs(mu - mu_old) <= rtol * abs(mu):
            break
        mu_old = mu
    return float(1.0 / mu), V


def lowest_eigenvalue(abu: np.ndarray, factor: np.ndarray | None, k: int = 4,
                      rtol: float = 1e-10, max_iter: int = 200,
                      start: np.ndarray | None = None) -> tuple[float, np.ndarray | None]:
    """(lowest eigenvalue of a symmetric band matrix, the inverse iteration's
    block or None).

    Positive definite (factor given): block inverse iteration on the Cholesky
    factor with Rayleigh-Ritz (from start if given, see _inverse_iteration),
    a few banded solves instead of a full eigen-decomposition. Otherwise
    LAPACK's banded eigensolver.
    """
    n = abu.shape[1]
    if factor is None or n <= 2 * k:
        return float(eig_banded(abu, lower=False, eigvals_only=True, select="i",
                                select_range=(0, 0), check_finite=False)[0]), None
    return _inverse_iteration(n, lambda V: lapack.dpbtrs(factor, V)[0], k, rtol, max_iter,
                              start)


def lowest_mode(abu: np.ndarray) -> tuple[float, np.ndarray]:
    """Lowest eigenpair of a symmetric band matrix (LAPACK banded solver)."""
    w, v = eig_banded(abu, lower=False, select="i", select_range=(0, 0), check_finite=False)
    return float(w[0]), v[:, 0]


@dataclass
class BorderedCholesky:
    """Cholesky factors of a symmetric bordered matrix [[A, B], [B^T, D]]:
    A = U^T U (c, LAPACK upper band), G = U^-T B, L = chol(D - G^T G) (dense,
    lower)."""

    c: np.ndarray
    G: np.ndarray
    L: np.ndarray

    def solve(self, V: np.ndarray) -> np.ndarray:
        """K^-1 V for V (n0 + nb, k)."""
        X = np.array(V, dtype=float, order="F")
        _bordered_cholesky_solve(self.c, self.G, self.L, X)
        return X


class BorderedTangent:
    """The reduced tangent of a framework, K = [[A, B], [C, D]] (N/mm, N, N mm).

    A (n0 x n0) is the band of the chains between the rigid joints, half
    bandwidth bw, in ab (general) and abu (its symmetric part); the joints'
    nb DOFs form the dense border B = K[:n0, n0:], Ct = C^T = K[n0:, :n0]^T,
    D = K[n0:, n0:], as studio.mechanics.element.assemble writes them.
    Solves go through the Schur complement S = D - C A^-1 B: one banded
    factorisation of A, A^-1 [r_A | B] with 1 + nb right-hand sides, a dense
    nb x nb solve. With nb = 0 every method is the plain band's (the same
    functions, the same numbers).
    """

    def __init__(self, n0: int, nb: int, bw: int):
        self.n0, self.nb, self.bw = int(n0), int(nb), int(bw)
        self.ab, self.abu = band_arrays(self.n0, self.bw)
        self.lu = np.empty_like(self.ab)
        self.B = np.zeros((self.n0, self.nb), order="F")
        self.Ct = np.zeros((self.n0, self.nb), order="F")
        self.D = np.zeros((self.nb, self.nb), order="F")
        self.Bs = np.zeros((self.n0, self.nb), order="F")  # symmetric part of the border
        self.Ds = np.zeros((self.nb, self.nb), order="F")

    @property
    def n(self) -> int:
        return self.n0 + self.nb

    # ------------------------------------------------------------ general K
    def solve(self, rhs: np.ndarray, shift: float = 0.0) -> np.ndarray:
        """x with (K + shift I) x = rhs (NaN if singular); K is not modified."""
        bw = self.bw
        ab = self.ab
        if shift != 0.0:
            ab = ab.copy(order="F")
            ab[2 * bw] += shift
        if self.nb == 0:
            return solve_general(ab, bw, rhs, self.lu)
        if not _lu_factor_nopivot(ab, bw, self.lu):
            return self._pivoted_solve(ab, rhs, shift)
        x = np.empty(self.n)
        if not _schur_solve(self.lu, bw, self.B, self.Ct, self.D, float(shift),
                            np.ascontiguousarray(rhs, dtype=float), x):
            return np.full_like(rhs, np.nan)
        return x

    def _pivoted_solve(self, ab: np.ndarray, rhs: np.ndarray, shift: float) -> np.ndarray:
        """The Schur solve on LAPACK's pivoted band LU of A (a tiny pivot
        without pivoting); the whole sparse matrix if A itself is singular."""
        bw, n0 = self.bw, self.n0
        lu, piv, info = lapack.dgbtrf(ab, bw, bw)
        if info != 0:
            return self._sparse_solve(rhs, shift)
        W = np.empty((n0, 1 + self.nb), order="F")
        W[:, 0] = rhs[:n0]
        W[:, 1:] = self.B
        W, info = lapack.dgbtrs(lu, bw, bw, W, piv)
        y, Y = W[:, 0], W[:, 1:]
        S = self.D - self.Ct.T @ Y
        if shift != 0.0:
            S[np.diag_indices(self.nb)] += shift
        try:
            xb = np.linalg.solve(S, rhs[n0:] - self.Ct.T @ y)
        except np.linalg.LinAlgError:
            return np.full_like(rhs, np.nan)
        return np.concatenate([y - Y @ xb, xb])

    def _sparse_solve(self, rhs: np.ndarray, shift: float) -> np.ndarray:
        K = self.sparse(symmetric=False, shift=shift).tocsc()
        try:
            return splu(K).solve(rhs)
        except RuntimeError:  # exactly singular
            return np.full_like(rhs, np.nan)

    def sparse(self, symmetric: bool = True, shift: float = 0.0) -> sps.csr_matrix:
        """K (or its symmetric part) + shift I as a scipy sparse matrix."""
        bw = self.bw
        offsets = 2 * bw - np.arange(bw, 3 * bw + 1)  # column minus row of each band row
        A = sps.dia_matrix((self.ab[bw:], offsets), shape=(self.n0, self.n0))
        K = sps.bmat([[A, sps.csr_matrix(self.B)], [sps.csr_matrix(self.Ct.T),
                                                     sps.csr_matrix(self.D)]], format="csr")
        if symmetric:
            K = 0.5 * (K + K.T)
        if shift != 0.0:
            K = K + shift * sps.identity(self.n, format="csr")
        return K.tocsr()

    # ------------------------------------------------------ symmetric part
    def symmetrize(self) -> None:
        """abu, Bs, Ds <- the symmetric part (K + K^T)/2 of the assembled K."""
        symmetric_part(self.ab, self.bw, self.abu)
        if self.nb:
            np.add(self.B, self.Ct, out=self.Bs)
            self.Bs *= 0.5
            np.add(self.D, self.D.T, out=self.Ds)
            self.Ds *= 0.5

    def cholesky(self, shift: float = 0.0):
        """Cholesky factor of the symmetric part + shift I (symmetrize() first),
        None if not positive definite: the band's factor for nb = 0, else a
        BorderedCholesky (A_s and its Schur complement D_s - B_s^T A_s^-1 B_s
        both positive definite)."""
        abu = self.abu
        if shift != 0.0:
            abu = abu.copy(order="F")
            abu[self.bw] += shift
        c = cholesky(abu)
        if self.nb == 0 or c is None:
            return c
        # in numba: LAPACK's dpbtrs/dpotrf took ~30 ms here at nb = 42
        # (OpenBLAS threads on a loaded machine), and U^-T B_s is sparse
        G, L, ok = _bordered_cholesky(c, self.Bs, self.Ds, float(shift))
        return BorderedCholesky(c, G, L) if ok else None

    def lowest_eigenvalue(self, factor, k: int = 4, rtol: float = 1e-10, max_iter: int = 200,
                          start: np.ndarray | None = None) -> tuple[float, np.ndarray | None]:
        """(Lowest eigenvalue of the symmetric part (symmetrize() first), the
        inverse iteration's block (n, k) or None); factor: cholesky()'s
        result. Positive definite: block inverse iteration on the factor
        (from start, see _inverse_iteration); otherwise the (rare) sparse
        eigensolver of lowest_mode."""
        if self.nb == 0:
            return lowest_eigenvalue(self.abu, factor, k, rtol, max_iter, start)
        if factor is not None and self.n > 2 * k:
            return _inverse_iteration(self.n, factor.solve, k, rtol, max_iter, start)
        return self.lowest_mode()[0], None

    def lowest_mode(self) -> tuple[float, np.ndarray]:
        """Lowest eigenpair of the symmetric part (symmetrize() first)."""
        if self.nb == 0:
            return lowest_mode(self.abu)
        K = self.sparse(symmetric=True)
        n = self.n
        if n <= 64:
            w, v = np.linalg.eigh(K.toarray())
            return float(w[0]), v[:, 0]
        # Shift-invert finds the eigenvalues nearest sigma. With sigma below
        # the whole spectrum (sym(K) - sigma I positive definite) the nearest
        # one is the algebraically smallest, which is the one wanted: near a
        # critical point a few eigenvalues cluster around 0 and a plain
        # 'nearest to 0' could return a small positive one past a negative.
        # sigma = 0 when sym(K) is already definite, else the smallest tried
        # shift that makes it so.
        sigma = 0.0
        if self.cholesky() is None:
            mu = 1e-12 * float(np.abs(K.diagonal()).max())
            for _ in range(40):
                if self.cholesky(mu) is not None:
                    break
                mu *= 4.0
            sigma = -mu
        v0 = np.random.default_rng(12345).standard_normal(n)  # reproducible
        w, v = eigsh(K, k=min(4, n - 2), sigma=sigma, which="LM", v0=v0)
        i = int(np.argmin(w))
        return float(w[i]), v[:, i]
