"""Finite-rotation kernels (numba): skew, exponential, logarithm, and the
inverse of the tangent operator T_s with its derivative.

Spin convention: a rotation R is updated by a spatial (left) spin w,
R <- expm(skew(w)) R. For R = expm(skew(theta)) the variation of theta and the
spatial spin are related by dw = T_s(theta) dtheta (the left Jacobian), so
dtheta = T_s^{-1}(theta) dw with

    T_s^{-1} = I - skew(theta)/2 + c(x) skew(theta)^2,
    c(x) = (1 - (x/2) cot(x/2)) / x^2,   x = |theta|

(Battini & Pacoste 2002, eq. for T_s^{-1}). Series are used near x = 0 so that
everything stays exact to round-off at small angles; the logarithm is stable
up to x = pi.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_SERIES = 0.1  # below this angle (rad) c(x) and c'(x)/x use their Taylor series


@njit(cache=True, inline="always")
def skew(v: np.ndarray, out: np.ndarray) -> None:
    """out = skew(v), the matrix of v x (.)."""
    out[0, 0] = 0.0
    out[0, 1] = -v[2]
    out[0, 2] = v[1]
    out[1, 0] = v[2]
    out[1, 1] = 0.0
    out[1, 2] = -v[0]
    out[2, 0] = -v[1]
    out[2, 1] = v[0]
    out[2, 2] = 0.0


@njit(cache=True)
def expm_so3(v: np.ndarray) -> np.ndarray:
    """Rotation matrix expm(skew(v)) by Rodrigues' formula (v in rad)."""
    x2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
    x = math.sqrt(x2)
    if x < 1e-4:
        a = 1.0 - x2 / 6.0 + x2 * x2 / 120.0
        b = 0.5 - x2 / 24.0 + x2 * x2 / 720.0
    else:
        a = math.sin(x) / x
        b = (1.0 - math.cos(x)) / x2
    R = np.empty((3, 3))
    S = np.empty((3, 3))
    skew(v, S)
    for i in range(3):
        for j in range(3):
            s2 = S[i, 0] * S[0, j] + S[i, 1] * S[1, j] + S[i, 2] * S[2, j]
            R[i, j] = a * S[i, j] + b * s2
        R[i, i] += 1.0
    return R


@njit(cache=True)
def logm_into(R: np.ndarray, out: np.ndarray) -> None:
    """out = theta with expm(skew(theta)) = R, |theta| <= pi (no allocation)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    c = 0.5 * (tr - 1.0)
    v0 = 0.5 * (R[2, 1] - R[1, 2])
    v1 = 0.5 * (R[0, 2] - R[2, 0])
    v2 = 0.5 * (R[1, 0] - R[0, 1])
    s = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    if c > -0.9:
        # well away from pi: theta = atan2(s, c) * v / s, series when s -> 0
        f = 1.0 + s * s / 6.0 if s < 1e-6 else math.atan2(s, c) / s
        out[0] = v0 * f
        out[1] = v1 * f
        out[2] = v2 * f
        return
    # near pi the antisymmetric part vanishes: axis from the symmetric part
    x = math.atan2(s, c)
    k = 0
    if R[1, 1] > R[k, k]:
        k = 1
    if R[2, 2] > R[k, k]:
        k = 2
    for i in range(3):
        out[i] = 0.5 * (R[i, k] + R[k, i])
    out[k] = R[k, k] - c
    n = math.sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2])
    if out[0] * v0 + out[1] * v1 + out[2] * v2 < 0.0:
        n = -n
    for i in range(3):
        out[i] *= x / n


@njit(cache=True)
def logm_so3(R: np.ndarray) -> np.ndarray:
    """Rotation vector theta with expm(skew(theta)) = R, |theta| <= pi."""
    out = np.empty(3)
    logm_into(R, out)
    return out


@njit(cache=True, inline="always")
def _c_and_dc(x: float) -> tuple[float, float]:
    """c(x) = (1 - (x/2)cot(x/2))/x^2 and c'(x)/x."""
    if x < _SERIES:
        x2 = x * x
        c = 1.0 / 12.0 + x2 * (1.0 / 720.0 + x2 * (1.0 / 30240.0 + x2 * (
            1.0 / 1209600.0 + x2 / 47900160.0)))
        dc = 1.0 / 360.0 + x2 * (1.0 / 7560.0 + x2 * (1.0 / 201600.0 + x2 * 8.0 / 47900160.0))
        return c, dc
    h = 0.5 * x / math.tan(0.5 * x)
    sh = math.sin(0.5 * x)
    dh = 0.5 / math.tan(0.5 * x) - 0.25 * x / (sh * sh)
    c = (1.0 - h) / (x * x)
    dcdx = -dh / (x * x) - 2.0 * (1.0 - h) / (x * x * x)
    return c, dcdx / x


@njit(cache=True)
def ts_inv_into(th: np.ndarray, T: np.ndarray) -> None:
    """T = T_s^{-1}(theta) = I - skew/2 + c skew^2 (no allocation)."""
    t0, t1, t2 = th[0], th[1], th[2]
    x2 = t0 * t0 + t1 * t1 + t2 * t2
    c, _ = _c_and_dc(math.sqrt(x2))
    # skew^2 = theta theta^T - x^2 I
    T[0, 0] = 1.0 + c * (t0 * t0 - x2)
    T[1, 1] = 1.0 + c * (t1 * t1 - x2)
    T[2, 2] = 1.0 + c * (t2 * t2 - x2)
    T[0, 1] = 0.5 * t2 + c * t0 * t1
    T[1, 0] = -0.5 * t2 + c * t0 * t1
    T[0, 2] = -0.5 * t1 + c * t0 * t2
    T[2, 0] = 0.5 * t1 + c * t0 * t2
    T[1, 2] = 0.5 * t0 + c * t1 * t2
    T[2, 1] = -0.5 * t0 + c * t1 * t2


@njit(cache=True)
def ts_inv(th: np.ndarray) -> np.ndarray:
    """T_s^{-1}(theta) = I - skew/2 + c skew^2."""
    T = np.empty((3, 3))
    ts_inv_into(th, T)
    return T


@njit(cache=True)
def dts_inv_t_into(th: np.ndarray, v: np.ndarray, H: np.ndarray) -> None:
    """H = d(T_s^{-T}(theta) v)/dtheta (3x3, no allocation).

    T_s^{-T} v = v + theta x v / 2 + c (theta (theta.v) - x^2 v), hence
    d/dtheta = -skew(v)/2 + c((theta.v) I + theta v^T - 2 v theta^T)
               + (theta (theta.v) - x^2 v) (c'/x) theta^T.
    """
    x2 = th[0] * th[0] + th[1] * th[1] + th[2] * th[2]
    c, dcx = _c_and_dc(math.sqrt(x2))
    tv = th[0] * v[0] + th[1] * v[1] + th[2] * v[2]
    for i in range(3):
        wi = th[i] * tv - x2 * v[i]
        for j in range(3):
            H[i, j] = c * (th[i] * v[j] - 2.0 * v[i] * th[j]) + wi * dcx * th[j]
        H[i, i] += c * tv
    # - skew(v) / 2
    H[0, 1] += 0.5 * v[2]
    H[0, 2] -= 0.5 * v[1]
    H[1, 0] -= 0.5 * v[2]
    H[1, 2] += 0.5 * v[0]
    H[2, 0] += 0.5 * v[1]
    H[2, 1] -= 0.5 * v[0]


@njit(cache=True)
def dts_inv_t(th: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Derivative of T_s^{-T}(theta) v with respect to theta (3x3)."""
    H = np.empty((3, 3))
    dts_inv_t_into(th, v, H)
    return H
