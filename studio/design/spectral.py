"""A fast solver for one half of a centroid line: Chebyshev collocation.

On a half whose projection is one cubic piece (the paper's one-point designs,
L, A, O, -A, R) the curve is analytic in its arc length, so a Chebyshev
interpolant on M + 1 Lobatto points reaches rounding accuracy with M ~ 40 for
gentle ribbons; strongly curved ones (A far off the ribbon axis) are marched
in shorter pieces. The points of a piece are solved at once by Newton's
method, the last piece with its unknown length; every Newton step evaluates
the surface normal at all points in one vectorised call, where a Runge-Kutta
integrator makes hundreds of calls.
The result answers like a scipy OdeSolution (``sol(s) -> (5, m)``), so the
rest of the design code does not know which solver ran.

``solve_half`` returns None when it cannot vouch for the result (no
convergence, Chebyshev tail not negligible): the caller then integrates.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.polynomial import chebyshev as C
from scipy.fft import dct

from studio.design.centroid import (
    FD_STEP,
    HORIZONTAL_RIM,
    ProjectionPath,
    SurfaceField,
    local_geometry,
)

#: degrees tried for a whole half in one piece (LAPACK sees M x M systems:
#: keep M < ~90); then pieces are marched
DEGREES = (40,)
#: Newton iterations at most
MAX_NEWTON = 25


@functools.lru_cache(maxsize=8)
def _lobatto(M: int) -> tuple[np.ndarray, np.ndarray]:
    """sigma in [0, 1] (sigma_0 = 0) and d/dsigma on the M + 1 Lobatto points
    (cached: every build asks for the same degrees; the arrays are read only)."""
    j = np.arange(M + 1)
    x = np.cos(np.pi * j / M)  # x_0 = 1 -> sigma_0 = 0
    c = np.where((j == 0) | (j == M), 2.0, 1.0) * (-1.0) ** j
    dx = x[:, None] - x[None, :]
    D = np.outer(c, 1.0 / c) / (dx + np.eye(M + 1))
    D -= np.diag(D.sum(axis=1))
    sigma, D = 0.5 * (1.0 - x), -2.0 * D
    sigma.flags.writeable = False
    D.flags.writeable = False
    return sigma, D


def _block_solve(P, q, rr, T, B1, B2):
    """Solve [[P, diag(q)], [diag(rr), T]] [x1; x2] = [B1; B2] (columns of B are
    right-hand sides) by block elimination, so that LAPACK only ever sees
    M x M matrices: on a busy machine OpenBLAS threads the 2M-unknown solve
    and its threads then wait for cores (~100 ms instead of ~1 ms)."""
    Z = np.linalg.solve(P, np.diag(q))  # P^-1 Q
    y = np.linalg.solve(P, B1)
    x2 = np.linalg.solve(T - rr[:, None] * Z, B2 - rr[:, None] * y)
    return y - Z @ x2, x2


def _newton_step(P, q, rr, T, g1, g2, b1, b2, end_in_u, r3):
    """One Newton step of a piece.

        [ P        diag(q)  g1 ] [du]   [b1]
        [ diag(rr) T        g2 ] [dX] = [b2]
        [ e_end^T  0        0  ] [dL]   [-r3]

    ``end_in_u`` None: a piece of fixed length (no dL, no end row).
    """
    if end_in_u is None:
        x1, x2 = _block_solve(P, q, rr, T, b1[:, None], b2[:, None])
        return x1[:, 0], x2[:, 0], 0.0
    x1, x2 = _block_solve(P, q, rr, T, np.column_stack([b1, g1]), np.column_stack([b2, g2]))
    # x = x_b - dL x_g and the end row fixes dL
    eb, eg = (x1[-1, 0], x1[-1, 1]) if end_in_u else (x2[-1, 0], x2[-1, 1])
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
    """The state (u, X, psi, y, z) of one half as piecewise Chebyshev series in
    s in [0, length]: piece i covers [breaks[i], breaks[i + 1]]."""

    def __init__(self, coefs: list[np.ndarray], breaks: np.ndarray):
        self.coefs = coefs  # each (M_i + 1, 5)
        self.breaks = np.asarray(breaks, dtype=float)
        self.length = float(self.breaks[-1])

    @property
    def n_pieces(self) -> int:
        return len(self.coefs)

    def __call__(self, s) -> np.ndarray:
        s = np.atleast_1d(np.asarray(s, dtype=float))
        idx = np.clip(np.searchsorted(self.breaks, s, side="right") - 1, 0, len(self.coefs) - 1)
        if len(self.coefs) == 1:
            a, b = self.breaks[0], self.breaks[1]
            return _chebval(1.0 - 2.0 * (s - a) / (b - a), self.coefs[0])
        out = np.empty((5, len(s)))
        for i in np.unique(idx):
            m = idx == i
            a, b = self.breaks[i], self.breaks[i + 1]
            out[:, m] = _chebval(1.0 - 2.0 * (s[m] - a) / (b - a), self.coefs[i])
        return out


def _chebval(x: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Chebyshev series with coefficient columns c (K, 5) at x (m,) -> (5, m).

    The polynomials by their recurrence, then one product: ~3x faster than
    numpy's Clenshaw on (5, m) slices for the ~1200 points a build samples;
    the two agree to ~1e-14 of the values."""
    K = len(c)
    T = np.empty((K, len(x)))
    T[0] = 1.0
    if K > 1:
        T[1] = x
        x2 = 2.0 * x
        for k in range(2, K):
            np.multiply(x2, T[k - 1], out=T[k])
            T[k] -= T[k - 2]
    return c.T @ T


def _tangent_rates(field: SurfaceField, path: ProjectionPath, u, X):
    """du/dS and dX/dS at states (m,), from the surface normal alone.

    t = unit(n x c_hat), c_hat = (0, -Z', Y') / |p'|, written out per
    component: the (m, 3) stacks, crosses and norms of the general helpers
    cost more than the arithmetic here (a Newton step calls this once)."""
    p, dp, _ = path.evaluate(u)
    n = field.normal(np.column_stack([X, p]))
    dy, dz = dp[:, 0], dp[:, 1]
    n0, n1, n2 = n[:, 0], n[:, 1], n[:, 2]
    sp2 = dy * dy + dz * dz
    sp = np.sqrt(sp2)
    cy, cz = -dz / sp, dy / sp
    tx, ty, tz = n1 * cz - n2 * cy, -n0 * cz, n0 * cy
    tn = np.sqrt(tx * tx + ty * ty + tz * tz)
    return (ty * dy + tz * dz) / tn / sp2, tx / tn


#: points of the lifted projection the collocation's first guess is read from
GUIDE_POINTS = 801


class _Guide:
    """The projection lifted onto the surface and measured by arc length: the
    initial guess of every piece (good to ~1e-3, which Newton then removes).
    ``lifted`` = (p, X) is the projection at GUIDE_POINTS parameters from u0
    to u_end and its lift, when the caller lifted them with other points."""

    def __init__(self, surface, path: ProjectionPath, u0: float, u_end: float, lifted=None):
        u = np.linspace(u0, u_end, GUIDE_POINTS)
        if lifted is None:
            p = path.evaluate(u)[0]
            X = np.asarray(surface.lift(p[:, 0], p[:, 1]), dtype=float)
        else:
            p, X = lifted
        X = np.where(np.isfinite(X), X, 0.0)
        pts = np.column_stack([X, p])
        self.s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        self.u, self.X = u, X
        self.length = float(self.s[-1])

    def at_u(self, u: float) -> float:
        return float(np.interp(u, self.u, self.s))

    def guess(self, s0: float, h: float, sigma: np.ndarray):
        s = s0 + sigma * h
        return np.interp(s, self.s, self.u), np.interp(s, self.s, self.X)


def _piece(field, path, start, u, X, L, sigma, D, tol, scale, end):
    """Collocate one piece from the state ``start`` (5,) with guesses u, X at
    the Lobatto points and length L; ``end`` = (horizontal, u_end, x_end) makes
    the length an unknown fixed by the rim. Returns (states (M+1, 5), L), or
    the string "coarse" (not resolved at this degree), or None (failed)."""
    u = u.copy()
    X = X.copy()
    u[0], X[0] = start[0], start[1]
    Di = D[1:, 1:]
    delta = 1e-7 * scale
    end_in_u = None if end is None else bool(end[0])
    previous = math.inf
    converged = False
    for it in range(MAX_NEWTON):
        # the state and its two perturbations in one evaluation (row by row the
        # same arithmetic as three: numpy's per-call cost is most of it)
        m = len(u)
        ru, rx = _tangent_rates(field, path, np.concatenate([u, u + delta, u]),
                                np.concatenate([X, X, X + delta]))
        fu, fu_u, fu_x = ru[:m], ru[m:2 * m], ru[2 * m:]
        fx, fx_u, fx_x = rx[:m], rx[m:2 * m], rx[2 * m:]
        if not (np.all(np.isfinite(fu)) and np.all(np.isfinite(fx))):
            return None
        r1 = (D @ u)[1:] - L * fu[1:]
        r2 = (D @ X)[1:] - L * fx[1:]
        r3 = 0.0 if end is None else ((u[-1] - end[1]) if end[0] else (X[-1] - end[2]))
        try:
            du, dX, dL = _newton_step(
                Di - L * np.diag((fu_u - fu)[1:] / delta),
                -L * (fu_x - fu)[1:] / delta,
                -L * (fx_u - fx)[1:] / delta,
                Di - L * np.diag((fx_x - fx)[1:] / delta),
                -fu[1:], -fx[1:], -r1, -r2, end_in_u, r3,
            )
        except (np.linalg.LinAlgError, ZeroDivisionError, FloatingPointError):
            return None
        u[1:] += du
        X[1:] += dX
        L += dL
        size = max(float(np.max(np.abs(du))), float(np.max(np.abs(dX))), abs(dL))
        if not (L > 0.0) or not math.isfinite(size):
            return None
        # done when the step is negligible, or has stopped shrinking at the
        # rounding floor of the differentiation matrix (~M^2 eps)
        if size < 1e-3 * tol * scale or (it >= 2 and size > 0.3 * previous
                                         and size < 1e-2 * tol * scale):
            converged = True
            break
        previous = size
    if not converged:
        return "coarse"
    cu, cx = _coefficients(u), _coefficients(X)
    if max(np.max(np.abs(cu[-4:])), np.max(np.abs(cx[-4:]))) > tol * scale:
        return "coarse"
    g = local_geometry(field, path, u, X)
    if not np.all(np.isfinite(g.kappa1)):
        return None
    ck = _coefficients(-g.kappa1 * L)  # d psi / d sigma
    # kappa1 only turns the flat centroid: 10 tol in psi is ~10 tol Ls there
    if np.max(np.abs(ck[-4:])) > 10.0 * tol * max(1.0, float(np.max(np.abs(ck)))):
        return "coarse"
    # integrate in x = 1 - 2 sigma (d sigma = -dx / 2), zero at x = 1 (sigma = 0)
    x = 1.0 - 2.0 * sigma
    psi = start[2] + C.chebval(x, -0.5 * C.chebint(ck, lbnd=1.0))
    flat = [
        start[3 + k] + C.chebval(x, -0.5 * C.chebint(_coefficients(v * L), lbnd=1.0))
        for k, v in enumerate((np.cos(psi), np.sin(psi)))
    ]
    return np.column_stack([u, X, psi, flat[0], flat[1]]), L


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
    guide=None,
) -> ChebSolution | None:
    """One half of the centroid from (u0, X0) to the rim at u_end, or None;
    ``guide`` = (p, X): the projection lifted at GUIDE_POINTS parameters from
    u0 to u_end (mm), if the caller has it.

    First one piece for the whole half (degree 40); where that
    does not resolve, pieces marched from O whose length halves until each is
    resolved at degree 24, the last one ending on the rim.
    """
    surface = field.surface
    scale = field.h / FD_STEP  # the curve's size the field was built for
    P_end = np.array([[x_end, *path.evaluate([u_end])[0][0]]])
    end = (abs(field.normal(P_end)[0, 0]) > HORIZONTAL_RIM, u_end, x_end)
    try:
        guide = _Guide(surface, path, u0, u_end, guide)
    except (ValueError, FloatingPointError):
        return None
    if not (guide.length > 0.0):
        return None
    start = np.array([u0, X0, psi0, start_yz[0], start_yz[1]])
    for M in DEGREES:
        sigma, D = _lobatto(M)
        res = _piece(field, path, start, *guide.guess(0.0, guide.length, sigma), guide.length,
                     sigma, D, tol, scale, end)
        if res is None:
            return None
        if isinstance(res, tuple):
            states, L = res
            return ChebSolution([_coefficients(states)], np.array([0.0, L]))
    return _march(field, path, guide, start, tol, scale, end)


#: degree of the marched pieces, and their most
PIECE_DEGREE = 24
MAX_PIECES = 48


def _march(field, path, guide: _Guide, start, tol, scale, end) -> ChebSolution | None:
    sigma, D = _lobatto(PIECE_DEGREE)
    coefs, breaks = [], [0.0]
    h = guide.length / 4.0
    state = start
    for _ in range(4 * MAX_PIECES):
        if len(coefs) >= MAX_PIECES or h < guide.length / 2048:
            return None
        s0 = guide.at_u(state[0])
        remaining = guide.length - s0
        if remaining <= 1.5 * h:  # the last piece, ending on the rim
            res = _piece(field, path, state, *guide.guess(s0, remaining, sigma), remaining,
                         sigma, D, tol, scale, end)
            if res is None:
                return None
            if isinstance(res, tuple):
                states, L = res
                coefs.append(_coefficients(states))
                breaks.append(breaks[-1] + L)
                return ChebSolution(coefs, np.array(breaks))
            h = remaining / 2.0
            continue
        res = _piece(field, path, state, *guide.guess(s0, h, sigma), h, sigma, D, tol, scale,
                     None)
        if res is None:
            return None
        if not isinstance(res, tuple):  # not resolved: a shorter piece
            h /= 2.0
            continue
        states, L = res
        coefs.append(_coefficients(states))
        breaks.append(breaks[-1] + L)
        state = states[-1]
        h *= 1.5
    return None
def spectral_tolerance(rtol: float) -> float:
    """Chebyshev tail tolerance (relative to the curve's size) for an ODE rtol."""
    return max(rtol, 1e-13) * 10.0 if math.isfinite(rtol) else 1e-10
