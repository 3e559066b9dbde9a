"""The centroid line r(S) of a ribbon on its target surface, in its own arc length.

The designer draws the projection p(u) = (Y, Z) of the centroid on the YZ plane
(an interpolating cubic through the sample points, chord-length parameter u).
Lifting it as X = lift(Y, Z) is useless at a vertical rim (the hemisphere's
height has infinite slope there), so the curve is integrated instead as the
intersection of the vertical cylinder over p(u) with the surface: its unit
tangent t = unit(n x c), n the surface normal, c = (0, -Z', Y') the cylinder's
horizontal normal. The state (u, X) then moves smoothly in S right through the
rim (hemisphere: u = r sin(S/r)).

The same integration carries the flat precursor's centroid (psi, y, z): psi' =
-kappa1, (y, z)' = (cos psi, sin psi), so the flat curve has exactly the
target's arc length and in-plane curvature with the integrator's accuracy.

kappa1 needs the curve's acceleration r'' = alpha n + beta (n x t): alpha is
the surface's normal curvature along t (from a 4th-order finite difference of
the normal field), and the cylinder fixes r'' . c_hat = kp |t_YZ|^2 (kp the
signed curvature of p), which gives beta = kappa1 without a Frenet frame.

Speed (issue 14; studio bench build): the integrator's right-hand side is
evaluated in Python floats from the surface's analytic gradient and Hessian
(``_ScalarRhs``; the finite-difference stencil stays the reference and the
fallback), the dense output is evaluated in one vectorised pass
(``DenseSolution``, bit-identical to scipy's), and a projection that is the
exact mirror image of another line's is that line's image (``MappedLine``)
instead of a second integration. tests/design/test_build_speed_equivalence.py
holds each fast path to its reference.
"""

from __future__ import annotations

import math
import threading
from bisect import bisect_right
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import make_interp_spline

from studio.design.errors import DesignError
from studio.geometry.expr import (
    EvaluationLimit,
    ScalarDomain,
    charge_evaluations,
    evaluation_budget,
)

#: integration tolerance (relative; absolute is RTOL times the curve's size): 1e-11
#: keeps Ls to ~1e-10 relative at ~2x the speed of 1e-12
RTOL = 1e-11
#: finite-difference step of the normal field, relative to the curve's size
FD_STEP = 2e-4
#: |e1 . X| above which a rim counts as horizontal (the curve then meets X = 0
#: tangentially and the end is found on the projection parameter instead)
HORIZONTAL_RIM = 0.9
#: right-hand-side evaluations one centroid integration may take (~1 ms
#: each): the presets need 107-431; a surface that wiggles faster than the
#: integrator can follow (1e-3 sin(1e4 (y^2 + z^2)) on the sphere) took
#: 20,000 in 20 s without reaching the rim, and would go on for minutes
MAX_RHS_CALLS = 5000
#: expression evaluations one centroid integration may take: the cost of one
#: right-hand side depends on the surface (a parametric one inverts (y, z) by
#: Newton steps): 24-136 for the implicit and explicit presets, 2203 for a
#: parametric paraboloid, 445,874 (57 s) for the parametric hemisphere
#: x = sqrt(1 - alpha^2), whose tangent is infinite on the rim
MAX_EVALUATIONS = 50_000


@dataclass(frozen=True)
class ProjectionPath:
    """The cubic projection p(u) = (Y, Z) through the sample points, mm.

    ``knots`` holds the chord-length parameter of each sample point (mm).
    """

    points: np.ndarray  # (P, 2) sample points in order, mm
    knots: np.ndarray  # (P,) chord-length parameter of each point, mm
    breaks: np.ndarray  # (B,) polynomial break points
    coef: np.ndarray  # (4, B-1, 2) cubic coefficients, highest power first

    @property
    def length(self) -> float:
        """Parameter length U (the chord-length sum), mm."""
        return float(self.knots[-1])

    def evaluate(self, u) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """p, p', p'' at parameters u (m,) -> three (m, 2) arrays (extrapolates)."""
        u = np.asarray(u, dtype=float)
        i = np.clip(np.searchsorted(self.breaks, u, side="right") - 1, 0, len(self.breaks) - 2)
        d = (u - self.breaks[i])[:, None]
        c0, c1, c2, c3 = self.coef[:, i]  # one gather of the four coefficients
        p = ((c0 * d + c1) * d + c2) * d + c3
        dp = (3.0 * c0 * d + 2.0 * c1) * d + c2
        ddp = 6.0 * c0 * d + 2.0 * c1
        return p, dp, ddp


#: projection paths kept (a build checks its path, then integrates over it)
PATH_CACHE = 32
_PATHS: OrderedDict = OrderedDict()
_PATHS_LOCK = threading.Lock()


def projection_path(points) -> ProjectionPath:
    """Interpolating cubic (not-a-knot) through (P >= 4, 2) points in mm, chord-length u.

    The last few paths are kept (read-only arrays): the validity checks and
    the integration of one design ask for the same path."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 4:
        raise DesignError("the centroid line needs at least 4 projection points (y, z)")
    key = (pts.shape, pts.tobytes())
    with _PATHS_LOCK:
        path = _PATHS.get(key)
        if path is not None:
            _PATHS.move_to_end(key)
            return path
    path = _projection_path(pts)
    for a in (path.points, path.knots, path.breaks, path.coef):
        a.flags.writeable = False
    with _PATHS_LOCK:
        _PATHS[key] = path
        while len(_PATHS) > PATH_CACHE:
            _PATHS.popitem(last=False)
    return path


def _projection_path(pts: np.ndarray) -> ProjectionPath:
    pts = pts.copy()
    chord = np.hypot(*np.diff(pts, axis=0).T)
    scale = float(np.max(np.abs(pts))) or 1.0
    if np.any(chord <= 1e-9 * scale):
        k = int(np.argmin(chord))
        raise DesignError(f"sample points {k} and {k + 1} of the centroid line coincide")
    knots = np.concatenate([[0.0], np.cumsum(chord)])
    spl = make_interp_spline(knots, pts, k=3)
    breaks = np.unique(spl.t)
    left = breaks[:-1]
    # Taylor coefficients at each piece's left end (BSpline is right-continuous there)
    coef = np.stack([spl(left, nu=3) / 6.0, spl(left, nu=2) / 2.0, spl(left, nu=1), spl(left)])
    return ProjectionPath(points=pts, knots=knots, breaks=breaks, coef=coef)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # np.cross costs ~10x more than this for small arrays
    return np.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        axis=-1,
    )


def _unit(a: np.ndarray) -> np.ndarray:
    return a / np.linalg.norm(a, axis=-1, keepdims=True)


# 4th-order central difference: offsets (in steps) and weights
_FD_OFFSETS = np.array([-2.0, -1.0, 1.0, 2.0])
_FD_WEIGHTS = np.array([1.0, -8.0, 8.0, -1.0]) / 12.0


class SurfaceField:
    """The surface normal field near the surface, with its spatial derivative.

    Uses only ``surface.normal`` (and ``rim_point`` for the fallback): where
    the surface gives no normal (off D, for surfaces whose normal field stops
    at the rim) the point is pulled radially back onto D. The derivative is a
    4th-order central difference; where only one side of a stencil had to be
    pulled back, a 2nd-order one-sided difference from the other side.
    """

    def __init__(self, surface, scale: float):
        self.surface = surface
        self.h = FD_STEP * scale
        # stencil: the point itself, then 4 offsets along each axis; diff maps
        # the 13 normals to the derivative along each axis (3, 13)
        steps = self.h * _FD_OFFSETS
        self.offsets = np.concatenate(
            [np.zeros((1, 3)), (steps[None, :, None] * np.eye(3)[:, None, :]).reshape(12, 3)]
        )
        self.diff = np.zeros((3, 13))
        for j in range(3):
            self.diff[j, 1 + 4 * j : 5 + 4 * j] = _FD_WEIGHTS / self.h

    def _raw(self, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Normals at P (m, 3) and where the surface gave none (pulled into D)."""
        n = np.asarray(self.surface.normal(P), dtype=float)
        bad = ~np.all(np.isfinite(n), axis=1)
        if bad.any():
            from studio.design.surfaces import rim_points

            Q = P[bad].copy()
            center = np.asarray(self.surface.domain.center, dtype=float)
            d = Q[:, 1:] - center
            rho = np.hypot(d[:, 0], d[:, 1])
            rim = rim_points(self.surface, np.arctan2(d[:, 1], d[:, 0])) - center
            limit = (1.0 - 1e-12) * np.hypot(rim[:, 0], rim[:, 1])
            Q[:, 1:] = center + d * np.minimum(1.0, limit / np.where(rho > 0, rho, 1.0))[:, None]
            n = n.copy()
            n[bad] = self.surface.normal(Q)
        return n, bad

    def normal(self, P: np.ndarray) -> np.ndarray:
        """Unit normal e1 (eq. 3) at points (m, 3) near the surface."""
        return self._raw(P)[0]

    def normal_and_jacobian(self, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """n (m, 3) and dn/dx (m, 3, 3) with J[k, i, j] = d n_i / d x_j."""
        m = len(P)
        nn, pulled = self._raw((P[:, None, :] + self.offsets[None, :, :]).reshape(-1, 3))
        nn = nn.reshape(m, len(self.offsets), 3)
        J = np.einsum("jo,moi->mij", self.diff, nn)
        if pulled.any():
            pulled = pulled.reshape(m, len(self.offsets))
            n0 = nn[:, 0]
            for j in range(3):
                c = 1 + 4 * j  # offsets -2, -1, +1, +2 at c .. c + 3
                minus = pulled[:, c] | pulled[:, c + 1]
                plus = pulled[:, c + 2] | pulled[:, c + 3]
                back = ~minus & plus
                fwd = minus & ~plus
                J[back, :, j] = (3 * n0[back] - 4 * nn[back, c + 1] + nn[back, c]) / (2 * self.h)
                J[fwd, :, j] = (-3 * n0[fwd] + 4 * nn[fwd, c + 2] - nn[fwd, c + 3]) / (2 * self.h)
        return nn[:, 0], J


@dataclass(frozen=True)
class LocalGeometry:
    """Frame and curvatures of the centroid at m states (arrays over m)."""

    points: np.ndarray  # (m, 3) r, mm
    e1: np.ndarray  # (m, 3) surface normal
    e3: np.ndarray  # (m, 3) unit tangent, forward along u
    du_dS: np.ndarray  # (m,)
    kappa2: np.ndarray  # (m,) r'' . e1, normal curvature, 1/mm
    kappa1: np.ndarray  # (m,) -e3' . e2, in-plane (geodesic) curvature, 1/mm

    @property
    def e2(self) -> np.ndarray:
        return _cross(self.e3, self.e1)

    @property
    def acceleration(self) -> np.ndarray:
        """r'' = e3' (m, 3), 1/mm."""
        return self.kappa2[:, None] * self.e1 - self.kappa1[:, None] * self.e2


def local_geometry(field: SurfaceField, path: ProjectionPath, u, X) -> LocalGeometry:
    """Frame and curvatures at states (u, X) (m,) of the centroid ODE."""
    u = np.atleast_1d(np.asarray(u, dtype=float))
    X = np.atleast_1d(np.asarray(X, dtype=float))
    p, dp, ddp = path.evaluate(u)
    P = np.column_stack([X, p])
    n, J = field.normal_and_jacobian(P)
    zero = np.zeros_like(u)
    c_hat = _unit(np.column_stack([zero, -dp[:, 1], dp[:, 0]]))
    t = _unit(_cross(n, c_hat))
    speed2 = np.einsum("mi,mi->m", dp, dp)
    du_dS = np.einsum("mi,mi->m", t[:, 1:], dp) / speed2
    # signed curvature of the projection, positive towards c_hat (its left normal)
    kp = (dp[:, 0] * ddp[:, 1] - dp[:, 1] * ddp[:, 0]) / speed2**1.5
    k_cyl = kp * np.einsum("mi,mi->m", t[:, 1:], t[:, 1:])
    k_surf = -np.einsum("mi,mij,mj->m", t, J, t)
    s = _cross(n, t)  # = -e2
    a = np.einsum("mi,mi->m", n, c_hat)
    b = np.einsum("mi,mi->m", s, c_hat)
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa1 = (k_cyl - k_surf * a) / b
    return LocalGeometry(points=P, e1=n, e3=t, du_dS=du_dS, kappa2=k_surf, kappa1=kappa1)


@dataclass(frozen=True)
class CentroidLine:
    """The integrated centroid: dense solutions from the start point both ways.

    Global arc length S runs from 0 at the curve's start (the end at u = 0) to
    ``length`` at its end. The state is (u, X, psi, y_flat, z_flat). A
    ``symmetric`` line was integrated on its forward half only: its backward
    half is the image of the forward one under ``half_map`` = (a_y, a_z),
    the map (y, z) -> O + diag(a_y, a_z) ((y, z) - O) of the projection,
    run backwards: (-1, -1) is the rotation by pi about the X axis through
    the start point (u -> 2 u0 - u, flat point -> 2 O - flat point, X and psi
    unchanged), (1, -1) and (-1, 1) a mirror (see ``MappedLine``).
    """

    path: ProjectionPath
    field: SurfaceField
    backward: object  # scipy OdeSolution, S_int in [-s_back, 0]; None if symmetric
    forward: object  # scipy OdeSolution, S_int in [0, s_fwd]
    s_back: float
    s_fwd: float
    start_u: float
    start_yz: np.ndarray  # (2,)
    symmetric: bool = False
    half_map: tuple[float, float] = (-1.0, -1.0)
    start_psi: float = math.nan  # psi at the start point, rad

    @property
    def length(self) -> float:
        """Arc length Ls of the centroid, mm."""
        return self.s_back + self.s_fwd

    @property
    def start_S(self) -> float:
        """Global arc length of the integration's start point (O), mm."""
        return self.s_back

    def state(self, S) -> np.ndarray:
        """The ODE state at global arc lengths S (m,) -> (m, 5)."""
        S = np.clip(np.atleast_1d(np.asarray(S, dtype=float)), 0.0, self.length)
        s = S - self.s_back
        out = np.empty((len(S), 5))
        back = s < 0.0
        if self.symmetric and back.any():
            # both halves from the forward one in one evaluation (its cost is
            # per call as much as per point)
            out[:] = self.forward(np.abs(s)).T
            y = out[back]
            y[:, 0] = 2.0 * self.start_u - y[:, 0]
            if self.half_map == (-1.0, -1.0):
                y[:, 3:] = 2.0 * self.start_yz - y[:, 3:]
            else:
                _map_flat(y, self.half_map, self.start_psi, self.start_psi, self.start_yz,
                          reverse=True)
            out[back] = y
            return out
        if (~back).any():
            out[~back] = self.forward(s[~back]).T
        if back.any():  # not symmetric (the branch above returned): its own back half
            out[back] = self.backward(s[back]).T
        return out

    def geometry(self, S) -> LocalGeometry:
        """Frame and curvatures at global arc lengths S (m,)."""
        y = self.state(S)
        return local_geometry(self.field, self.path, y[:, 0], y[:, 1])


def _map_flat(y: np.ndarray, mirror, psi_from: float, psi_to: float, center, reverse: bool):
    """Map the flat columns (psi, y, z) of states ``y`` (m, 5) in place from a
    line whose flat centroid starts at ``center`` with angle ``psi_from`` onto
    its image under the projection map diag(mirror) about O (run backwards
    if ``reverse``), whose flat centroid starts there with ``psi_to``.

    The map has determinant d = a_y a_z. It keeps the surface normal's image
    and turns the tangent's image, so the image's in-plane curvature is d
    kappa1 (same direction) or -d kappa1 (reversed): its flat tangent angle
    is d psi + C, C = psi_to - d psi_from, and its flat centroid the image of
    the flat centroid under the rotation (d = 1) or reflection (d = -1) Q
    that takes angle psi to d psi + C, negated when reversed."""
    d = float(mirror[0]) * float(mirror[1])
    C = psi_to - d * psi_from
    c, sn = math.cos(C), math.sin(C)
    Q = np.array([[c, -d * sn], [sn, d * c]])
    o = np.asarray(center, dtype=float)
    rel = y[:, 3:] - o
    y[:, 2] = d * y[:, 2] + C
    y[:, 3:] = o + (-1.0 if reverse else 1.0) * (rel @ Q.T)


class MappedLine:
    """The centroid of a projection that is the exact image of another
    line's projection under a mirror of the surface: (y, z) -> O + diag(
    a_y, a_z) ((y, z) - O), in the same order or reversed (from the end
    at u = U back). Its states are the image of the other's (u -> U - u when
    reversed, X unchanged, the flat centroid mapped by ``_map_flat``), so no
    second integration runs; its frames and curvatures come from its own
    ``path`` as for any line (``geometry``). Right only where the surface
    is symmetric under the mirror (the caller checks that).
    """

    def __init__(self, base, path: ProjectionPath, start_knot: int, mirror, reverse: bool):
        self.base = base
        self.path = path
        self.field = base.field
        self.mirror = (float(mirror[0]), float(mirror[1]))
        self.reverse = bool(reverse)
        self.start_u = float(path.knots[start_knot])
        self.start_yz = np.asarray(base.start_yz, dtype=float)
        self.length = base.length
        self.start_S = self.length - base.start_S if self.reverse else base.start_S
        self.start_psi = _start_psi(self.field, path, self.start_u, float(base.state(
            [base.start_S])[0, 1]))
        psi = getattr(base, "start_psi", math.nan)
        self.base_psi = psi if math.isfinite(psi) else float(base.state([base.start_S])[0, 2])

    def state(self, S) -> np.ndarray:
        """The ODE state at global arc lengths S (m,) -> (m, 5)."""
        S = np.clip(np.atleast_1d(np.asarray(S, dtype=float)), 0.0, self.length)
        y = self.base.state(self.length - S if self.reverse else S)
        if self.reverse:
            y[:, 0] = self.path.length - y[:, 0]
        _map_flat(y, self.mirror, self.base_psi, self.start_psi, self.start_yz, self.reverse)
        return y

    def geometry(self, S) -> LocalGeometry:
        """Frame and curvatures at global arc lengths S (m,)."""
        y = self.state(S)
        return local_geometry(self.field, self.path, y[:, 0], y[:, 1])


def _start_psi(field: SurfaceField, path: ProjectionPath, u0: float, X0: float) -> float:
    """The default flat direction at the start: the target tangent's
    horizontal direction there (rad in the YZ plane from +Y)."""
    # local_geometry's e3 without its curvatures (the same arithmetic)
    p, dp, _ = path.evaluate(np.array([float(u0)]))
    n = field.normal(np.column_stack([[float(X0)], p]))
    c_hat = _unit(np.column_stack([np.zeros(1), -dp[:, 1], dp[:, 0]]))
    e3 = _unit(_cross(n, c_hat))[0]
    return float(np.arctan2(e3[2], e3[1]))


class _TooManySteps(Exception):
    """Internal: the integrator ran past MAX_RHS_CALLS."""



def _line_rates(n0: float, n1: float, n2: float, dy: float, dz: float, ddy: float,
                ddz: float):
    """What the centroid ODE needs of the projected line and the surface's unit
    normal n at a point, in floats: the unit tangent t (normal to n, over the
    line's direction c = (0, dy, dz)), du/dS, the curvature of the line on the
    cylinder over it (k_cyl, 1/mm) and the coefficients a = n . c_hat,
    b = (n x t) . c_hat with which kappa1 = (k_cyl - k_surf a) / b. The
    analytic right-hand side and the stencil's share it."""
    sp2 = dy * dy + dz * dz
    sp = math.sqrt(sp2)
    cy, cz = -dz / sp, dy / sp  # c_hat = (0, cy, cz)
    tx, ty, tz = n1 * cz - n2 * cy, -n0 * cz, n0 * cy
    tn = math.sqrt(tx * tx + ty * ty + tz * tz)
    tx, ty, tz = tx / tn, ty / tn, tz / tn
    du = (ty * dy + tz * dz) / sp2
    kp = (dy * ddz - dz * ddy) / (sp2 * sp)
    k_cyl = kp * (ty * ty + tz * tz)
    sy, sz = n2 * tx - n0 * tz, n0 * ty - n1 * tx  # s = n x t (c_hat has no x part)
    a = n1 * cy + n2 * cz
    b = sy * cy + sz * cz
    return (tx, ty, tz), du, k_cyl, a, b

class _ScalarRhs:
    """The centroid ODE's right-hand side for one state, in Python floats.

    Same formulas as ``local_geometry`` (kept in step by a test): the
    integrator calls this ~10^3 times per ribbon, where numpy's per-call cost
    on 3-vectors would dominate. Where the surface offers
    ``scalar_derivatives`` (implicit and explicit forms) the normal's
    derivative is analytic, dn/dx = -(I - n n^T) H / |grad F|, from its
    gradient and Hessian evaluated in floats at the one point; that is ~20x
    cheaper than the 13-point finite-difference stencil of ``SurfaceField``
    and more accurate (the stencil's rounding is ~1e-12 of the curvature).
    Wherever the floats cannot answer (a domain error, a non-finite value)
    the stencil is used, as for every other surface; ``analytic=False``
    always uses it (the reference the fast path is tested against).
    """

    def __init__(self, field: SurfaceField, path: ProjectionPath, analytic: bool = True):
        self.field = field
        self.calls = 0
        self.breaks = path.breaks.tolist()
        self.last = len(self.breaks) - 2
        self.coef = [[tuple(c) for c in path.coef[j]] for j in range(4)]
        make = getattr(field.surface, "scalar_derivatives", None) if analytic else None
        self.derivatives = make() if callable(make) else None

    def __call__(self, _s, y):
        self.calls += 1
        if self.calls > MAX_RHS_CALLS:
            raise _TooManySteps
        if self.derivatives is not None:
            try:
                out = self._rhs_analytic(y)
            except ScalarDomain:
                out = None
            if out is not None:
                return out
        out = self._rhs(y, robust=False)
        if not np.all(np.isfinite(out)):  # off the surface's own normal field: fall back
            out = self._rhs(y, robust=True)
        return out

    def _projection(self, u: float):
        i = min(max(bisect_right(self.breaks, u) - 1, 0), self.last)
        d = u - self.breaks[i]
        (a0y, a0z), (a1y, a1z), (a2y, a2z), (a3y, a3z) = (c[i] for c in self.coef)
        py = ((a0y * d + a1y) * d + a2y) * d + a3y
        pz = ((a0z * d + a1z) * d + a2z) * d + a3z
        dy = (3.0 * a0y * d + 2.0 * a1y) * d + a2y
        dz = (3.0 * a0z * d + 2.0 * a1z) * d + a2z
        ddy = 6.0 * a0y * d + 2.0 * a1y
        ddz = 6.0 * a0z * d + 2.0 * a1z
        return py, pz, dy, dz, ddy, ddz

    def _rhs_analytic(self, y):
        """The right-hand side from the analytic derivatives, or None where
        they are not finite (the caller then uses the stencil)."""
        u, X, psi = y[:3].tolist()
        py, pz, dy, dz, ddy, ddz = self._projection(u)
        charge_evaluations(9)
        (g0, g1, g2), (hxx, hxy, hxz, hyy, hyz, hzz) = self.derivatives(X, py, pz)
        gn = math.sqrt(g0 * g0 + g1 * g1 + g2 * g2)
        if not (0.0 < gn < math.inf):
            return None
        n0, n1, n2 = -g0 / gn, -g1 / gn, -g2 / gn
        (tx, ty, tz), du, k_cyl, a, b = _line_rates(n0, n1, n2, dy, dz, ddy, ddz)
        # -t . (dn/dx) t = t^T H t / |g|, t being normal to n
        Ht0 = hxx * tx + hxy * ty + hxz * tz
        Ht1 = hxy * tx + hyy * ty + hyz * tz
        Ht2 = hxz * tx + hyz * ty + hzz * tz
        k_surf = (tx * Ht0 + ty * Ht1 + tz * Ht2) / gn
        if b == 0.0:
            return None
        kappa1 = (k_cyl - k_surf * a) / b
        if not math.isfinite(du + tx + kappa1):  # finite sum: each one finite
            return None
        return np.array([du, tx, -kappa1, math.cos(psi), math.sin(psi)])

    def _rhs(self, y, robust: bool):
        u, X, psi = float(y[0]), float(y[1]), float(y[2])
        py, pz, dy, dz, ddy, ddz = self._projection(u)
        f = self.field
        P = np.array([X, py, pz])
        if robust:
            n, Jm = f.normal_and_jacobian(P[None, :])
            (n0, n1, n2), J = n[0].tolist(), Jm[0].T.tolist()
        else:
            nn = np.asarray(f.surface.normal(P + f.offsets), dtype=float)
            (n0, n1, n2), = nn[:1].tolist()
            J = (f.diff @ nn).tolist()  # J[j][i] = d n_i / d x_j
        (tx, ty, tz), du, k_cyl, a, b = _line_rates(n0, n1, n2, dy, dz, ddy, ddz)
        Jt = [J[0][k] * tx + J[1][k] * ty + J[2][k] * tz for k in range(3)]
        k_surf = -(tx * Jt[0] + ty * Jt[1] + tz * Jt[2])
        kappa1 = (k_cyl - k_surf * a) / b if b != 0.0 else math.nan
        return np.array([du, tx, -kappa1, math.cos(psi), math.sin(psi)])


class DenseSolution:
    """A scipy DOP853 ``OdeSolution`` evaluated at many points in one
    vectorised pass (scipy calls one interpolant per segment in Python,
    ~20 us each, and every ribbon is sampled at ~250 points several times).

    The arithmetic is scipy's own (Dop853DenseOutput: the same sums and
    products in the same order), so the values are identical to the bit.
    """

    def __init__(self, sol):
        self.n_segments = sol.n_segments
        self.ts_sorted = np.asarray(sol.ts_sorted, dtype=float)
        self.side = sol.side
        self.ascending = sol.ascending
        its = sol.interpolants
        self.t_old = np.array([it.t_old for it in its], dtype=float)
        self.h = np.array([it.h for it in its], dtype=float)
        self.y_old = np.array([it.y_old for it in its], dtype=float)  # (n, 5)
        # (k, n, 5): F reversed, as the evaluation takes it
        self.F = np.stack([np.asarray(it.F)[::-1] for it in its], axis=1)

    def __call__(self, t) -> np.ndarray:
        """The state at times t (m,) -> (5, m)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        seg = np.searchsorted(self.ts_sorted, t, side=self.side) - 1
        seg = np.clip(seg, 0, self.n_segments - 1)
        if not self.ascending:
            seg = self.n_segments - 1 - seg
        x = ((t - self.t_old[seg]) / self.h[seg])[:, None]
        # one gather of every term's rows and 1 - x once: the same sums and
        # products as scipy's, so the same bits, at a third of the calls
        terms = self.F[:, seg]
        xm = 1 - x
        y = np.zeros((len(t), self.y_old.shape[1]))
        for i in range(len(terms)):
            y += terms[i]
            y *= x if i % 2 == 0 else xm
        y += self.y_old[seg]
        return y.T


def _dense(sol):
    """``sol`` as a DenseSolution where it is a DOP853 solution, else itself."""
    from scipy.integrate._ivp.rk import Dop853DenseOutput

    if sol.n_segments and all(type(it) is Dop853DenseOutput for it in sol.interpolants):
        return DenseSolution(sol)
    return sol


def _end_event(field: SurfaceField, path: ProjectionPath, u_end: float, x_end: float, sign: float):
    """Terminal event of one direction: X reaches the rim height, or, for a
    horizontal rim (where X touches it tangentially), u reaches its end."""
    P_end = np.array([[x_end, *path.evaluate([u_end])[0][0]]])
    horizontal = abs(field.normal(P_end)[0, 0]) > HORIZONTAL_RIM
    if horizontal:

        def event(_s, y):
            return sign * (u_end - y[0])
    else:

        def event(_s, y):
            return y[1] - x_end

    event.terminal = True
    event.direction = -1.0
    return event


def integrate_centroid(
    surface,
    path: ProjectionPath,
    start_knot: int,
    psi0: float | None = None,
    symmetric: bool = False,
    rtol: float = RTOL,
    method: str = "rk",
    half_map: tuple[float, float] = (-1.0, -1.0),
    analytic: bool = True,
) -> CentroidLine:
    """The centroid line of ``_integrate_centroid`` (mm, rad), its work bounded
    by MAX_RHS_CALLS steps and MAX_EVALUATIONS expression evaluations."""
    try:
        with evaluation_budget(MAX_EVALUATIONS):
            return _integrate_centroid(surface, path, start_knot, psi0, symmetric, rtol, method,
                                       half_map, analytic)
    except EvaluationLimit:
        raise DesignError(
            f"the centroid line needs more than {MAX_EVALUATIONS} evaluations of the surface: "
            "its normal is too costly to follow there (a vertical or infinite tangent inside "
            "D, a fast wave); smooth the surface or write it in another form"
        ) from None


def _integrate_centroid(
    surface,
    path: ProjectionPath,
    start_knot: int,
    psi0: float | None = None,
    symmetric: bool = False,
    rtol: float = RTOL,
    method: str = "rk",
    half_map: tuple[float, float] = (-1.0, -1.0),
    analytic: bool = True,
) -> CentroidLine:
    """Integrate the centroid over ``path`` from its sample point ``start_knot``
    to both ends of the path (the rim of D), carrying the flat centroid.

    The flat centroid starts at the start point's (y, z) with direction psi0
    (rad in the YZ plane from +Y; default: the target tangent's horizontal
    direction there). ``symmetric`` integrates the forward half only; it is
    right only for a path and surface symmetric under rotation by pi about
    the X axis through the start point (the central strategy), or under the
    mirror ``half_map`` with the path reversed (see ``CentroidLine``).
    ``analytic`` False evaluates the normal's derivative by the stencil
    only (the reference the analytic right-hand side is tested against).
    ``method`` "rk" integrates (DOP853); "auto" first tries Chebyshev
    collocation (studio.design.spectral) on a symmetric line whose half is one
    cubic piece, and integrates if that cannot vouch for its result;
    "spectral" insists on collocation.
    """
    U = path.length
    u0 = float(path.knots[start_knot])
    y0, z0 = path.points[start_knot]
    half_map = (float(half_map[0]), float(half_map[1]))
    if symmetric and half_map != (-1.0, -1.0) and method != "rk":
        raise ValueError("a mirror-symmetric half is integrated by method 'rk' only")
    spectral = False
    if symmetric and method in ("auto", "spectral"):
        inner = path.breaks[(path.breaks > u0 + 1e-9 * U) & (path.breaks < U * (1 - 1e-9))]
        spectral = not len(inner)  # one cubic piece: analytic, collocation converges fast
    guide_yz = None
    if spectral:
        from studio.design.spectral import GUIDE_POINTS

        guide_yz = path.evaluate(np.linspace(u0, U, GUIDE_POINTS))[0]
    # the start, both ends and the collocation's guide in one lift: an implicit
    # surface's lift costs ~0.4 ms a call whatever the points, and is pointwise,
    # so the values are those of separate calls
    ends = path.points[[0, -1]]
    pts = np.concatenate([[[y0, z0]], ends] + ([guide_yz] if guide_yz is not None else []))
    lifted = np.asarray(surface.lift(pts[:, 0], pts[:, 1]), dtype=float).ravel()
    X0 = float(lifted[0])
    if not np.isfinite(X0):
        raise DesignError(f"the centre point ({y0:g}, {z0:g}) lies outside D")
    x_ends = lifted[1:3].copy()
    scale = max(U, abs(X0), 1e-9)
    # the rim normally lies on the platform; near a vertical rim lift() turns
    # rounding into ~sqrt(eps) r of height, which must not move the end event
    x_ends = np.where(np.isfinite(x_ends) & (np.abs(x_ends) > 1e-6 * scale), x_ends, 0.0)
    field = SurfaceField(surface, scale)
    if psi0 is None:
        psi0 = _start_psi(field, path, u0, X0)
    if not math.isfinite(psi0):
        raise DesignError(
            f"the surface has no normal over the centre point ({y0:g}, {z0:g}) mm: its gradient "
            "is not finite there (an overflow, 0/0 or inf - inf)"
        )
    if spectral:
        from studio.design.spectral import solve_half, spectral_tolerance

        half = solve_half(field, path, u0, X0, psi0, np.array([y0, z0]), U, x_ends[1],
                          spectral_tolerance(rtol), guide=(guide_yz, lifted[3:]))
        if half is not None:
            return CentroidLine(
                path=path, field=field, backward=None, forward=half, s_back=half.length,
                s_fwd=half.length, start_u=u0, start_yz=np.array([y0, z0]), symmetric=True,
                start_psi=psi0,
            )
    if symmetric and method == "spectral":
        raise DesignError("the spectral solver cannot solve this centroid line")
    rhs = _ScalarRhs(field, path, analytic=analytic)
    state0 = np.array([u0, X0, psi0, y0, z0])
    s_max = 3.0 * U + 3.0 * abs(X0) + 1.0
    runs = [(1.0, U, x_ends[1])] if symmetric else [(-1.0, 0.0, x_ends[0]), (1.0, U, x_ends[1])]
    sols = {}
    for sign, u_end, x_end in runs:
        ev = _end_event(field, path, u_end, x_end, sign)
        try:
            res = solve_ivp(
                rhs, (0.0, sign * s_max), state0, method="DOP853", rtol=rtol, atol=rtol * scale,
                dense_output=True, events=ev,
            )
        except _TooManySteps:
            raise DesignError(
                f"the centroid line needs more than {MAX_RHS_CALLS} integration steps: the "
                "surface's normal varies faster along it than a ribbon can follow (smooth the "
                "surface, or lower the frequency of its waves)"
            ) from None
        if res.status != 1 or not len(res.t_events[0]):
            raise DesignError("the centroid line does not reach the rim of D")
        sols[sign] = (_dense(res.sol), abs(float(res.t_events[0][0])))
    fwd, s_fwd = sols[1.0]
    back, s_back = sols.get(-1.0, (None, s_fwd))
    return CentroidLine(
        path=path, field=field, backward=back, forward=fwd, s_back=s_back, s_fwd=s_fwd,
        start_u=u0, start_yz=np.array([y0, z0]), symmetric=symmetric, half_map=half_map,
        start_psi=psi0,
    )
