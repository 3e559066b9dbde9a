"""A fast solver for one half of a centroid line: Chebyshev collocation.

On a half whose projection is one cubic piece (the paper's one-point designs,
L, A, O, -A, R) the curve is analytic in its arc length, so a Chebyshev
interpolant on M + 1 Lobatto points reaches rounding accuracy with M ~ 32.
All points are solved at once by Newton's method, with the unknown half length
as one more unknown; every step evaluates the surface normal at all points in
one vectorised call, where a Runge-Kutta integrator makes hundreds of calls.
The result answers like a scipy OdeSolution (``sol(s) -> (5, m)``), so the
rest of the design code does not know which solver ran.

``solve_half`` returns None when it cannot vouch for the result (no
convergence, Chebyshev tail not negligible): the caller then integrates.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.polynomial import chebyshev as C
from scipy.fft import dct

from studio.design.centroid import (
    FD_STEP,
    HORIZONTAL_RIM,
    ProjectionPath,
    SurfaceField,
    _cross,
    _unit,
    local_geometry,
)

#: Chebyshev degrees tried in turn (LAPACK sees M x M systems: keep M < ~90)
DEGREES = (40, 64, 80)
#: Newton iterations at most
MAX_NEWTON = 25


def _lobatto(M: int) -> tuple[np.ndarray, np.ndarray]:
    """sigma in [0, 1] (sigma_0 = 0) and d/dsigma on the M + 1 Lobatto points."""
    j = np.arange(M + 1)
    x = np.cos(np.pi * j / M)  # x_0 = 1 -> sigma_0 = 0
    c = np.where((j == 0) | (j == M), 2.0, 1.0) * (-1.0) ** j
    dx = x[:, None] - x[None, :]
    D = np.outer(c, 1.0 / c) / (dx + np.eye(M + 1))
    D -= np.diag(D.sum(axis=1))
    return 0.5 * (1.0 - x), -2.0 * D


def _solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Gaussian elimination with partial pivoting, in numpy (a reference for
    ``_newton_step``; LinAlgError on a singular matrix)."""
    A = np.array(A, dtype=float)
    b = np.array(b, dtype=float)
    n = len(b)
    for k in range(n - 1):
        p = k + int(np.argmax(np.abs(A[k:, k])))
        if A[p, k] == 0.0:
            raise np.linalg.LinAlgError("singular matrix")
        if p != k:
            A[[k, p]] = A[[p, k]]
            b[[k, p]] = b[[p, k]]
        f = A[k + 1 :, k] / A[k, k]
        A[k + 1 :, k:] -= f[:, None] * A[k, k:]
        b[k + 1 :] -= f * b[k]
    if A[n - 1, n - 1] == 0.0:
        raise np.linalg.LinAlgError("singular matrix")
    x = np.empty(n)
    for k in range(n - 1, -1, -1):
        x[k] = (b[k] - A[k, k + 1 :] @ x[k + 1 :]) / A[k, k]
    return x


def _newton_step(P, q, rr, T, g1, g2, b1, b2, end_in_u: bool, r3: float):
    """Solve the bordered block system of one Newton step.

        [ P        diag(q)  g1 ] [du]   [b1]
        [ diag(rr) T        g2 ] [dX] = [b2]
        [ e_end^T  0        0  ] [dL]   [-r3]

    by block elimination, so that LAPACK only ever sees M x M matrices: on a
    busy machine OpenBLAS threads the ~2M-unknown solve and its threads then
    wait for cores (~100 ms instead of ~1 ms).
    """
    Z = np.linalg.solve(P, np.diag(q))  # P^-1 Q
    S = T - rr[:, None] * Z
    y = np.linalg.solve(P, np.column_stack([b1, g1]))
    x2 = np.linalg.solve(S, np.column_stack([b2, g2]) - rr[:, None] * y)
    x1 = y - Z @ x2
    # x = x_b - dL x_g and the end row fixes dL
    k = -1
    eb, eg = (x1[k, 0], x1[k, 1]) if end_in_u else (x2[k, 0], x2[k, 1])
    dL = (eb + r3) / eg
    return x1[:, 0] - dL * x1[:, 1], x2[:, 0] - dL * x2[:, 1], dL


def _coefficients(values: np.ndarray) -> np.ndarray:
    """Chebyshev coefficients (in x = 1 - 2 sigma) of values at the Lobatto points."""
    M = len(values) - 1
    c = dct(values, type=1, axis=0) / M
    c[0] /= 2.0
    c[M] /= 2.0
    return c


class ChebSolution:
    """The state (u, X, psi, y, z) of one half as Chebyshev series in s in [0, length]."""

    def __init__(self, coef: np.ndarray, length: float):
        self.coef = coef  # (M + 1, 5)
        self.length = length

    def __call__(self, s) -> np.ndarray:
        s = np.atleast_1d(np.asarray(s, dtype=float))
        return C.chebval(1.0 - 2.0 * s / self.length, self.coef)  # (5, m)


def _tangent_rates(field: SurfaceField, path: ProjectionPath, u, X):
    """du/dS and dX/dS at states (m,), from the surface normal alone."""
    _, dp, _ = path.evaluate(u)
    p = path.evaluate(u)[0]
    n = field.normal(np.column_stack([X, p]))
    c_hat = _unit(np.column_stack([np.zeros_like(u), -dp[:, 1], dp[:, 0]]))
    t = _unit(_cross(n, c_hat))
    return np.einsum("mi,mi->m", t[:, 1:], dp) / np.einsum("mi,mi->m", dp, dp), t[:, 0]


def _initial_guess(surface, path: ProjectionPath, u0: float, u_end: float, sigma: np.ndarray):
    """u, X at sigma and the half length, from the lifted projection by arc length."""
    u = np.linspace(u0, u_end, 401)
    p = path.evaluate(u)[0]
    X = np.asarray(surface.lift(p[:, 0], p[:, 1]), dtype=float)
    X = np.where(np.isfinite(X), X, 0.0)
    pts = np.column_stack([X, p])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    L = float(s[-1])
    return np.interp(sigma * L, s, u), np.interp(sigma * L, s, X), L


def solve_half(
    field: SurfaceField,
    path: ProjectionPath,
    u0: float,
    X0: float,
    psi0: float,
    start_yz: np.ndarray,
    u_end: float,
    x_end: float,
    tol: float,
) -> ChebSolution | None:
    """One half of the centroid from (u0, X0) to the rim at u_end, or None."""
    surface = field.surface
    scale = field.h / FD_STEP  # the curve's size the field was built for
    P_end = np.array([[x_end, *path.evaluate([u_end])[0][0]]])
    horizontal = abs(field.normal(P_end)[0, 0]) > HORIZONTAL_RIM
    for M in DEGREES:
        sigma, D = _lobatto(M)
        try:
            u, X, L = _initial_guess(surface, path, u0, u_end, sigma)
        except (ValueError, FloatingPointError):
            return None
        if not (L > 0.0):
            return None
        Di = D[1:, 1:]
        n = M
        delta = 1e-7 * scale
        converged = False
        previous = math.inf
        for it in range(MAX_NEWTON):
            fu, fx = _tangent_rates(field, path, u, X)
            if not (np.all(np.isfinite(fu)) and np.all(np.isfinite(fx))):
                return None
            fu_u, fx_u = _tangent_rates(field, path, u + delta, X)
            fu_x, fx_x = _tangent_rates(field, path, u, X + delta)
            r1 = (D @ u)[1:] - L * fu[1:]
            r2 = (D @ X)[1:] - L * fx[1:]
            r3 = (u[-1] - u_end) if horizontal else (X[-1] - x_end)
            try:
                du, dX, dL = _newton_step(
                    Di - L * np.diag((fu_u - fu)[1:] / delta),
                    -L * (fu_x - fu)[1:] / delta,
                    -L * (fx_u - fx)[1:] / delta,
                    Di - L * np.diag((fx_x - fx)[1:] / delta),
                    -fu[1:], -fx[1:], -r1, -r2, horizontal, r3,
                )
            except (np.linalg.LinAlgError, ZeroDivisionError, FloatingPointError):
                return None
            step = np.concatenate([du, dX, [dL]])
            u[1:] += step[:n]
            X[1:] += step[n : 2 * n]
            L += step[2 * n]
            if not (L > 0.0) or not np.all(np.isfinite(step)):
                return None
            size = float(np.max(np.abs(step)))
            # done when the step is negligible, or has stopped shrinking at the
            # rounding floor of the differentiation matrix (~M^2 eps)
            if size < 1e-3 * tol * scale or (it >= 2 and size > 0.3 * previous
                                             and size < 1e-2 * tol * scale):
                converged = True
                break
            previous = size
        if not converged:
            continue
        cu, cx = _coefficients(u), _coefficients(X)
        tail = max(np.max(np.abs(cu[-4:])), np.max(np.abs(cx[-4:])))
        if tail > 1e3 * tol * scale:
            # decaying this slowly, the higher degrees fail too (seen on random
            # designs with A far off the ribbon axis): integrate instead
            return None
        if tail > tol * scale:
            continue  # not resolved at this degree
        g = local_geometry(field, path, u, X)
        if not np.all(np.isfinite(g.kappa1)):
            return None
        ck = _coefficients(-g.kappa1 * L)  # d psi / d sigma
        # kappa1 only turns the flat centroid: 10 tol in psi is ~10 tol Ls there
        if np.max(np.abs(ck[-4:])) > 10.0 * tol * max(1.0, float(np.max(np.abs(ck)))):
            continue
        # integrate in x = 1 - 2 sigma (d sigma = -dx / 2), zero at x = 1 (sigma = 0)
        cpsi = -0.5 * C.chebint(ck, lbnd=1.0)[: M + 1]
        psi = psi0 + C.chebval(1.0 - 2.0 * sigma, cpsi)
        flat = []
        for v in (np.cos(psi), np.sin(psi)):
            cv = -0.5 * C.chebint(_coefficients(v * L), lbnd=1.0)[: M + 1]
            flat.append(C.chebval(1.0 - 2.0 * sigma, cv))
        states = np.column_stack([u, X, psi, start_yz[0] + flat[0], start_yz[1] + flat[1]])
        return ChebSolution(_coefficients(states), L)
    return None


def spectral_tolerance(rtol: float) -> float:
    """Chebyshev tail tolerance (relative to the curve's size) for an ODE rtol."""
    return max(rtol, 1e-13) * 10.0 if math.isfinite(rtol) else 1e-10
