"""Banded linear algebra of the reduced tangent, through LAPACK directly (the
scipy.linalg front ends cost more than the factorisations at this size).

Storage (Fortran order, so LAPACK takes the arrays without copying):
- general band for dgbsv: K[i, j] at ab[2 bw + i - j, j], shape (3 bw + 1, n);
- symmetric upper band for dpbtrf: K[i, j] (i <= j) at abu[bw + i - j, j].
"""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy.linalg import eig_banded, lapack


def band_arrays(n: int, bw: int) -> tuple[np.ndarray, np.ndarray]:
    """Zeroed general-band and symmetric-upper-band arrays."""
    return np.zeros((3 * bw + 1, n), order="F"), np.zeros((bw + 1, n), order="F")


@njit(cache=True)
def _lu_solve_nopivot(ab, bw, rhs, lu, x):
    """Banded LU without pivoting (Doolittle) of a copy of ab, then x = K^-1 rhs.

    The reduced tangent of a structure is close to symmetric and, away from
    critical points, definite: pivoting is not needed, as in skyline FE
    solvers. Returns False on a tiny pivot (the caller then pivots)."""
    n = ab.shape[1]
    d = 2 * bw
    lu[:, :] = ab
    big = 0.0
    for k in range(n):
        big = max(big, abs(lu[d, k]))
    tiny = 1e-13 * big
    col = np.empty(bw)  # multipliers of column k, apart from lu (no aliasing)
    for k in range(n):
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
    for i in range(n):
        x[i] = rhs[i]
    for k in range(n):  # L y = b (unit lower)
        xk = x[k]
        if xk != 0.0:
            for i in range(k + 1, min(n - 1, k + bw) + 1):
                x[i] -= lu[d + i - k, k] * xk
    for k in range(n - 1, -1, -1):  # U x = y
        x[k] /= lu[d, k]
        xk = x[k]
        for i in range(max(0, k - bw), k):
            x[i] -= lu[d + i - k, k] * xk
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


def lowest_eigenvalue(abu: np.ndarray, factor: np.ndarray | None, k: int = 4,
                      rtol: float = 1e-10, max_iter: int = 200) -> float:
    """Lowest eigenvalue of a symmetric band matrix.

    Positive definite (factor given): block inverse iteration on the Cholesky
    factor with Rayleigh-Ritz, a few banded solves instead of a full
    eigen-decomposition. Otherwise LAPACK's banded eigensolver.
    """
    n = abu.shape[1]
    if factor is None or n <= 2 * k:
        return float(eig_banded(abu, lower=False, eigvals_only=True, select="i",
                                select_range=(0, 0), check_finite=False)[0])
    rng = np.random.default_rng(12345)  # deterministic start block
    V = np.linalg.qr(rng.standard_normal((n, k)))[0]
    mu_old = 0.0
    for _ in range(max_iter):
        Z, _ = lapack.dpbtrs(factor, V)
        H = V.T @ Z  # Rayleigh quotient of K^-1 on span(V)
        mu = np.linalg.eigvalsh(0.5 * (H + H.T))[-1]
        V = np.linalg.qr(Z)[0]
        if abs(mu - mu_old) <= rtol * abs(mu):
            break
        mu_old = mu
    return float(1.0 / mu)


def lowest_mode(abu: np.ndarray) -> tuple[float, np.ndarray]:
    """Lowest eigenpair of a symmetric band matrix (LAPACK banded solver)."""
    w, v = eig_banded(abu, lower=False, select="i", select_range=(0, 0), check_finite=False)
    return float(w[0]), v[:, 0]
