"""Parametric surfaces (x, y, z)(alpha, beta) over a parameter rectangle.

Normals: e1 = -sigma (P_alpha x P_beta) / |P_alpha x P_beta|, where sigma is
the sign of the Jacobian det d(y, z)/d(alpha, beta) (= the X component of
P_alpha x P_beta). Where the surface is a graph over YZ this det keeps one
sign, so e1 . X = -|det|/|P_alpha x P_beta| <= 0 everywhere: the rule of the
implicit forms. If the det changes sign (not a graph), sigma is its sign at
the highest sampled point and the normal stays continuous.

The projection domain D is the image of the parameter rectangle's boundary
(a slit polygon if one parameter is periodic, e.g. the cone band of eq. 29,
whose D is an annulus). ``lift`` inverts (alpha, beta) -> (y, z) by Newton
(Levenberg-damped near the singular rim and poles) from the nearest sample of
a parameter grid; it raises SurfaceError for surfaces that are not graphs.
``rim_point`` intersects the ray from O with the images of the rectangle's
edges exactly (bisection on the edge parameter), skipping periodic seams and
edges that collapse to a point.
"""

from __future__ import annotations

import functools
import math
import threading

import numpy as np

from studio.geometry.errors import shown
from studio.geometry.expr import (
    MAX_NUMBER,
    ExpressionError,
    charge_evaluations,
    constant_value,
)
from studio.geometry.graph import (
    as_pair,
    as_point,
    field_expression,
    positive,
    ray_exit,
    refine_boundary,
    split_points,
    surface_name,
)
from studio.geometry.surface import Domain, Surface, SurfaceError

_SAMPLES = 129  # per parameter, for initial guesses and the graph check
_EDGE = 1024  # samples per rectangle edge for the rim search
_FAST_STEPS = 30  # plain Newton steps before a point goes to the damped reference
_WARM_STEPS = 8  # from the previous answer, before starting again from a sample


class ParametricSurface(Surface):
    """(x, y, z)(alpha, beta) in equation units times ``scale`` mm."""

    kind = "parametric"
    name = "parametric"

    def __init__(
        self,
        x_text: str,
        y_text: str,
        z_text: str,
        alpha_range,
        beta_range,
        scale: float = 1.0,
        parameters=("alpha", "beta"),
        center=None,
        name: str | None = None,
        plane=None,
    ):
        if name is not None:
            self.name = surface_name(name)
        try:
            pa, pb = (str(p) for p in parameters)
        except (TypeError, ValueError):
            raise SurfaceError(f"parameters must be two names, got {shown(parameters)}") from None
        if pa == pb or not (pa.isidentifier() and pb.isidentifier()):
            raise SurfaceError(f"parameters must be two different names, got {shown(parameters)}")
        self.parameters = (pa, pb)
        self.texts = (x_text, y_text, z_text)
        self.scale = positive(scale, "scale")
        self.alpha_range_spec, self.beta_range_spec = alpha_range, beta_range
        self.alpha_range = as_pair(alpha_range, "alpha_range")
        self.beta_range = as_pair(beta_range, "beta_range")
        self._center_given = None if center is None else as_point(center, "center")
        # the assembly plane x = plane (equation units): the surface is trimmed
        # to x >= plane and lowered onto x = 0 (None: as written, untrimmed)
        self.plane_spec = plane
        self.trimmed = plane is not None
        self._plane = constant_value(plane, "plane") if self.trimmed else 0.0
        try:
            self._P = tuple(
                field_expression(t, self.parameters, key, order=1)
                for t, key in zip(self.texts, "xyz", strict=True)
            )
        except ExpressionError:
            raise
        except ValueError as exc:
            raise SurfaceError(str(exc)) from None
        self._dPa = tuple(e.diff(pa) for e in self._P)
        self._dPb = tuple(e.diff(pb) for e in self._P)
        self._sample()

    # -- evaluation in parameters -------------------------------------------------

    def _env(self, a, b):
        return {self.parameters[0]: a, self.parameters[1]: b}

    def _xyz(self, exprs, a, b):
        env = self._env(a, b)
        return np.stack(np.broadcast_arrays(*(e(**env) for e in exprs)), axis=-1)

    def evaluate(self, alpha, beta) -> np.ndarray:
        """Surface points (..., 3) mm at parameters (alpha, beta)."""
        a, b = np.broadcast_arrays(np.asarray(alpha, dtype=float), np.asarray(beta, dtype=float))
        P = self._xyz(self._P, a, b)
        if self.trimmed:
            P[..., 0] -= self._plane
        return self.scale * P

    def tangents(self, alpha, beta) -> tuple[np.ndarray, np.ndarray]:
        """dP/dalpha and dP/dbeta (..., 3), mm per radian (per parameter unit)."""
        a, b = np.broadcast_arrays(np.asarray(alpha, dtype=float), np.asarray(beta, dtype=float))
        return self.scale * self._xyz(self._dPa, a, b), self.scale * self._xyz(self._dPb, a, b)

    def normal_at(self, alpha, beta) -> np.ndarray:
        """Unit normal e1 at parameters (orientation rule in the module docstring).

        Where P_alpha x P_beta vanishes (a pole, a collapsed edge) the normal is
        the limit from inside the rectangle."""
        a, b = np.broadcast_arrays(np.asarray(alpha, dtype=float), np.asarray(beta, dtype=float))
        n = self._raw_normal(a, b)
        bad = ~np.all(np.isfinite(n), axis=-1) & np.isfinite(a) & np.isfinite(b)
        if bad.any():
            (a0, a1), (b0, b1) = self.alpha_range, self.beta_range
            ca, cb = 0.5 * (a0 + a1), 0.5 * (b0 + b1)
            for k in (1e-7, 1e-5, 1e-3):  # step towards the rectangle's centre
                aa = a[bad] + k * (ca - a[bad])
                bb = b[bad] + k * (cb - b[bad])
                nb = self._raw_normal(aa, bb)
                fix = np.all(np.isfinite(nb), axis=-1)
                sub = n[bad]
                sub[fix] = nb[fix]
                n[bad] = sub
                bad = ~np.all(np.isfinite(n), axis=-1) & np.isfinite(a) & np.isfinite(b)
                if not bad.any():
                    break
        return n

    def _raw_normal(self, a, b):
        ta, tb = self._xyz(self._dPa, a, b), self._xyz(self._dPb, a, b)
        c = np.cross(ta, tb)
        with np.errstate(invalid="ignore", divide="ignore"):
            norm = np.linalg.norm(c, axis=-1, keepdims=True)
            n = -self._sigma * c / norm
        tiny = norm <= 1e-13 * np.maximum(
            np.linalg.norm(ta, axis=-1, keepdims=True) * np.linalg.norm(tb, axis=-1, keepdims=True),
            1e-300,
        )
        return np.where(tiny, np.nan, n)

    # -- sampling: graph check, orientation, periodicity ------------------------------

    def _sample(self):
        (a0, a1), (b0, b1) = self.alpha_range, self.beta_range
        a = np.linspace(a0, a1, _SAMPLES)
        b = np.linspace(b0, b1, _SAMPLES)
        A, B = np.meshgrid(a, b, indexing="ij")
        P = self._xyz(self._P, A, B)
        if not np.all(np.isfinite(P)):
            i = np.argwhere(~np.all(np.isfinite(P), axis=-1))[0]
            pa, pb = self.parameters
            raise SurfaceError(
                f"{self.name}: the surface is not defined at {pa} = {A[tuple(i)]:.4g}, "
                f"{pb} = {B[tuple(i)]:.4g} (inside the parameter ranges)"
            )
        big = float(np.max(np.abs(P)))
        if big > MAX_NUMBER:
            i = np.unravel_index(np.argmax(np.max(np.abs(P), axis=-1)), P.shape[:2])
            pa, pb = self.parameters
            raise SurfaceError(
                f"{self.name}: the surface reaches a coordinate of {big:.3g} at {pa} = "
                f"{A[i]:.4g}, {pb} = {B[i]:.4g}, beyond {MAX_NUMBER:g} equation units"
            )
        if self.trimmed:
            top = float(np.max(P[..., 0]))
            if not top > self._plane:
                raise SurfaceError(
                    f"{self.name}: plane {shown(self.plane_spec)} lies at or above the whole "
                    f"surface (its highest point is x = {top:.4g}): nothing stands above it"
                )
        ta, tb = self._xyz(self._dPa, A, B), self._xyz(self._dPb, A, B)
        det = ta[..., 1] * tb[..., 2] - ta[..., 2] * tb[..., 1]
        inner = det[1:-1, 1:-1]
        big = np.max(np.abs(inner)) if inner.size else 0.0
        if not big > 0:
            raise SurfaceError(f"{self.name}: the surface projects onto a curve of the YZ plane")
        sig = np.abs(inner) > 1e-9 * big
        signs = np.sign(inner[sig])
        self.is_graph = bool(np.all(signs == signs[0]))
        if self.is_graph:
            self._sigma = float(signs[0])
        else:
            top = np.unravel_index(np.argmax(P[..., 0]), P[..., 0].shape)
            self._sigma = float(np.sign(det[top]) or 1.0)
        self._size_eq = float(np.max(np.ptp(P.reshape(-1, 3), axis=0)))
        tol = 1e-9 * self._size_eq
        self.periodic = (
            bool(np.max(np.abs(P[0] - P[-1])) <= tol),
            bool(np.max(np.abs(P[:, 0] - P[:, -1])) <= tol),
        )
        # initial guesses for the inversion: cell centres, never on an edge,
        # where poles and the rim make the Jacobian singular
        am, bm = 0.5 * (a[1:] + a[:-1]), 0.5 * (b[1:] + b[:-1])
        Am, Bm = (g.ravel() for g in np.meshgrid(am, bm, indexing="ij"))
        self._grid_params = (Am, Bm)
        Pm = self._xyz(self._P[1:], Am, Bm)
        from scipy.spatial import cKDTree  # imported here: scipy.spatial is slow to load

        self._tree = cKDTree(Pm)
        # a warm start must come from within one grid cell of the new target
        py, pz = Pm[:, 0], Pm[:, 1]
        self._cell = 2.0 * max(np.ptp(py), np.ptp(pz)) / (_SAMPLES - 1)
        self._last = threading.local()

    # -- inversion (alpha, beta) <- (y, z) -------------------------------------------------

    def parameters_of(self, y, z) -> tuple[np.ndarray, np.ndarray]:
        """(alpha, beta) above (y, z) mm, NaN outside D (graphs only)."""
        return self._params(y, z, trim=True)

    def _params(self, y, z, trim: bool) -> tuple[np.ndarray, np.ndarray]:
        """``parameters_of``; ``trim`` False keeps the part below the plane."""
        if not self.is_graph:
            raise SurfaceError(
                f"{self.name} is not a graph over the YZ plane (the Jacobian of (y, z) in "
                f"({', '.join(self.parameters)}) changes sign): points above (y, z) are not "
                "unique; use evaluate(alpha, beta)"
            )
        y, z = np.broadcast_arrays(np.asarray(y, dtype=float), np.asarray(z, dtype=float))
        shape = y.shape
        ty, tz = y.ravel() / self.scale, z.ravel() / self.scale
        A = np.full(ty.shape, np.nan)
        B = np.full(ty.shape, np.nan)
        ok = np.isfinite(ty) & np.isfinite(tz)
        idx = np.nonzero(ok)[0]
        if len(idx):
            A[idx], B[idx] = self._invert(ty[idx], tz[idx])
            if self.trimmed and trim:
                keep = np.nonzero(np.isfinite(A))[0]
                low = self._P[0](**self._env(A[keep], B[keep])) < self._plane
                A[keep[low]] = np.nan
                B[keep[low]] = np.nan
        return A.reshape(shape), B.reshape(shape)

    def _wrap(self, a, b):
        (a0, a1), (b0, b1) = self.alpha_range, self.beta_range
        if self.periodic[0]:
            a = a0 + np.mod(a - a0, a1 - a0)
        if self.periodic[1]:
            b = b0 + np.mod(b - b0, b1 - b0)
        return a, b

    def _residual(self, a, b, ty, tz):
        env = self._env(a, b)
        return self._P[1](**env) - ty, self._P[2](**env) - tz

    def _invert(self, ty, tz):
        """(alpha, beta) above equation-unit targets: the fast Newton of
        ``_invert_fast`` first, the damped reference Newton for what it
        leaves open."""
        a, b, todo = self._invert_fast(ty, tz)
        if todo.any():
            a[todo], b[todo] = self._invert_reference(ty[todo], tz[todo])
        return a, b

    def _invert_reference(self, ty, tz):
        """The damped, clipped Newton from the 4 nearest samples (slow: up to
        12 halvings per step, ~20 evaluations per batch even from a good
        guess); kept as the fallback and the reference of the fast path."""
        _, near = self._tree.query(np.column_stack([ty, tz]), k=4)
        a, b = self._newton(ty, tz, near[:, 0])
        for j in range(1, near.shape[1]):  # retry failures from the next nearest samples
            bad = np.nonzero(np.isnan(a))[0]
            if not len(bad):
                break
            a[bad], b[bad] = self._newton(ty[bad], tz[bad], near[bad, j])
        return a, b

    def _invert_fast(self, ty, tz):
        """Plain Newton on (y, z)(alpha, beta) = target, unclipped (the
        expressions usually extend past the rectangle), from the previous
        batch's answer where this batch repeats its length and a point moved
        less than a grid cell (bisections and stencils query nearby points
        batch after batch), else from the nearest sample.

        Returns (alpha, beta, todo): a point converged inside the rectangle
        (to the reference's 1e-9 of a range) has its parameters, clipped as
        the reference clips them; one converged outside, or whose iterate
        left the rectangle by a quarter of a range, is outside D (NaN); the
        rest (no convergence, non-finite values, a singular Jacobian) is
        ``todo`` for the reference Newton."""
        n = len(ty)
        (a0, a1), (b0, b1) = self.alpha_range, self.beta_range
        ra, rb = a1 - a0, b1 - b0
        a = np.empty(n)
        b = np.empty(n)
        warm = getattr(self._last, "batch", None)
        fresh = np.ones(n, dtype=bool)
        if warm is not None and len(warm[0]) == n:
            wy, wz, wa, wb = warm
            fresh = ~(np.isfinite(wa) & (np.hypot(ty - wy, tz - wz) <= self._cell))
            a[~fresh], b[~fresh] = wa[~fresh], wb[~fresh]
        if fresh.any():
            _, k = self._tree.query(np.column_stack([ty[fresh], tz[fresh]]))
            a[fresh], b[fresh] = self._grid_params[0][k], self._grid_params[1][k]
        tol = (1e-13 * self._size_eq) ** 2
        state = np.zeros(n, dtype=np.int8)  # 0 live, 1 converged, 2 outside, 3 todo
        live = np.arange(n)
        for _ in range(_FAST_STEPS):
            ai, bi = a[live], b[live]
            env = self._env(ai, bi)
            ry = self._P[1](**env) - ty[live]
            rz = self._P[2](**env) - tz[live]
            r2 = ry * ry + rz * rz
            done = r2 <= tol
            bad = ~np.isfinite(r2)
            state[live[done]] = 1
            state[live[bad]] = 3
            keep = ~(done | bad)
            live, ai, bi, ry, rz = live[keep], ai[keep], bi[keep], ry[keep], rz[keep]
            if not len(live):
                break
            env = self._env(ai, bi)
            ya, yb = self._dPa[1](**env), self._dPb[1](**env)
            za, zb = self._dPa[2](**env), self._dPb[2](**env)
            with np.errstate(all="ignore"):
                det = ya * zb - yb * za
                da = -(zb * ry - yb * rz) / det
                db = -(ya * rz - za * ry) / det
            reach = np.maximum(np.abs(da) / ra, np.abs(db) / rb) / 0.1
            ok = np.isfinite(reach)
            shrink = np.where(reach > 1.0, 1.0 / np.where(ok, np.maximum(reach, 1.0), 1.0), 1.0)
            na, nb = self._wrap(ai + da * shrink, bi + db * shrink)
            far = ~(self.periodic[0] | ((na > a0 - 0.25 * ra) & (na < a1 + 0.25 * ra)))
            far |= ~(self.periodic[1] | ((nb > b0 - 0.25 * rb) & (nb < b1 + 0.25 * rb)))
            state[live[~ok]] = 3
            state[live[ok & far]] = 2
            a[live], b[live] = na, nb
            keep = ok & ~far
            live = live[keep]
            if not len(live):
                break
        state[live] = 3
        ea, eb = 1e-9 * ra, 1e-9 * rb
        conv = state == 1
        inside = conv & (a >= a0 - ea) & (a <= a1 + ea) & (b >= b0 - eb) & (b <= b1 + eb)
        out = (state == 2) | (conv & ~inside)
        a = np.where(inside, np.clip(a, a0, a1), np.nan)
        b = np.where(inside, np.clip(b, b0, b1), np.nan)
        self._last.batch = (ty.copy(), tz.copy(), a.copy(), b.copy())
        todo = ~(inside | out)
        return a, b, todo

    def _clip(self, a, b):
        a, b = self._wrap(a, b)
        (a0, a1), (b0, b1) = self.alpha_range, self.beta_range
        if not self.periodic[0]:
            a = np.clip(a, a0, a1)
        if not self.periodic[1]:
            b = np.clip(b, b0, b1)
        return a, b

    def _newton(self, ty, tz, k):
        a, b = self._grid_params[0][k].copy(), self._grid_params[1][k].copy()
        ry, rz = self._residual(a, b, ty, tz)
        r2 = ry**2 + rz**2
        tol = (1e-13 * self._size_eq) ** 2
        live = r2 > tol
        for _ in range(80):
            i = np.nonzero(live)[0]
            if not len(i):
                break
            ai, bi = a[i], b[i]
            env = self._env(ai, bi)
            ya, yb = self._dPa[1](**env), self._dPb[1](**env)
            za, zb = self._dPa[2](**env), self._dPb[2](**env)
            # Levenberg-damped Newton: (J^T J + lam I) d = -J^T r
            jtj11 = ya * ya + za * za
            jtj12 = ya * yb + za * zb
            jtj22 = yb * yb + zb * zb
            lam = 1e-12 * (jtj11 + jtj22) + 1e-300
            g1 = ya * ry[i] + za * rz[i]
            g2 = yb * ry[i] + zb * rz[i]
            step = np.ones(len(i))
            accepted = np.zeros(len(i), dtype=bool)
            with np.errstate(all="ignore"):
                det = (jtj11 + lam) * (jtj22 + lam) - jtj12**2
                da = -((jtj22 + lam) * g1 - jtj12 * g2) / det
                db = -((jtj11 + lam) * g2 - jtj12 * g1) / det
            da = np.where(np.isfinite(da), da, 0.0)
            db = np.where(np.isfinite(db), db, 0.0)
            # trust region: at most a tenth of a parameter range per step (near
            # a pole the Newton step in the collapsing direction is huge)
            (a0, a1), (b0, b1) = self.alpha_range, self.beta_range
            reach = np.maximum(np.abs(da) / (a1 - a0), np.abs(db) / (b1 - b0)) / 0.1
            shrink = np.where(reach > 1.0, 1.0 / np.maximum(reach, 1e-300), 1.0)
            da, db = da * shrink, db * shrink
            new_a, new_b = ai.copy(), bi.copy()
            new_ry, new_rz, new_r2 = ry[i].copy(), rz[i].copy(), r2[i].copy()
            for _half in range(12):
                todo = ~accepted
                if not todo.any():
                    break
                ca, cb = self._clip(
                    ai[todo] + step[todo] * da[todo], bi[todo] + step[todo] * db[todo]
                )
                cy, cz = self._residual(ca, cb, ty[i][todo], tz[i][todo])
                c2 = cy**2 + cz**2
                better = np.isfinite(c2) & (c2 < r2[i][todo])
                t_idx = np.nonzero(todo)[0][better]
                new_a[t_idx], new_b[t_idx] = ca[better], cb[better]
                new_ry[t_idx], new_rz[t_idx], new_r2[t_idx] = cy[better], cz[better], c2[better]
                accepted[t_idx] = True
                step[todo] *= 0.5
            moved = np.maximum(np.abs(new_a - ai), np.abs(new_b - bi))
            a[i], b[i] = new_a, new_b
            ry[i], rz[i], r2[i] = new_ry, new_rz, new_r2
            live[i] = accepted & (new_r2 > tol) & (moved > 1e-16)
        (a0, a1), (b0, b1) = self.alpha_range, self.beta_range
        ea, eb = 1e-9 * (a1 - a0), 1e-9 * (b1 - b0)
        inside = (a >= a0 - ea) & (a <= a1 + ea) & (b >= b0 - eb) & (b <= b1 + eb)
        converged = r2 <= (1e-8 * self._size_eq) ** 2  # poles and the rim are ill-conditioned
        good = inside & converged
        a = np.where(good, np.clip(a, a0, a1), np.nan)
        b = np.where(good, np.clip(b, b0, b1), np.nan)
        return a, b

    # -- the Surface contract ------------------------------------------------------------

    def lift(self, y, z) -> np.ndarray:
        a, b = self.parameters_of(y, z)
        return self.scale * (self._P[0](**self._env(a, b)) - self._plane)

    def normal(self, points: np.ndarray) -> np.ndarray:
        """e1 at surface points (N, 3): the normal above (y, z) for graphs (x is
        not used), the normal at the nearest surface point otherwise."""
        x, y, z = split_points(points)
        if self.is_graph:
            # a trimmed surface's normal continues below its plane, as the
            # implicit and explicit forms' gradients continue past D
            a, b = self._params(y, z, trim=False)
        else:
            a, b = self._closest(np.stack([x, y, z], axis=-1))
        return self.normal_at(a, b)

    @functools.cached_property
    def _second(self):
        """Second derivatives of (x, y, z) in the parameters, each as
        (aa, ab, bb); None where they are too complex to build."""
        pa, pb = self.parameters
        try:
            return tuple(
                (da.diff(pa), da.diff(pb), db.diff(pb))
                for da, db in zip(self._dPa, self._dPb, strict=True)
            )
        except ExpressionError:
            return None

    def scalar_derivatives(self):
        """A function (x, y, z) mm -> (gradient (3,), Hessian (xx, xy, xz, yy,
        yz, zz)) of F_mm = (x - X(y, z)) / scale in floats, X the graph's
        height (the implicit form of the explicit surfaces, whose normal is
        this surface's), or None for a surface that is not a graph.

        (alpha, beta) above (y, z) come from Newton steps in floats, started
        from the previous call's answer (a centroid integration queries
        consecutive points); X's derivatives follow by the chain rule,
        grad X = x_p J^-1 and Hess X = J^-T (x_pp - X_y y_pp - X_z z_pp) J^-1
        with J = d(y, z)/d(alpha, beta). It raises one of
        ``expr.ScalarDomain`` where the caller must use the vectorized normal
        instead: no convergence, a singular J (a pole, a vertical tangent),
        a point outside the parameter rectangle."""
        if not self.is_graph or self._second is None:
            return None
        s = self.scale
        s2 = s**2
        X, Y, Z = (e.scalar for e in self._P)
        xa, ya, za = (e.scalar for e in self._dPa)
        xb, yb, zb = (e.scalar for e in self._dPb)
        (xaa, xab, xbb), (yaa, yab, ybb), (zaa, zab, zbb) = (
            tuple(e.scalar for e in row) for row in self._second
        )
        (a0, a1), (b0, b1) = self.alpha_range, self.beta_range
        ra, rb = a1 - a0, b1 - b0
        ea, eb = 1e-9 * ra, 1e-9 * rb
        qa, qb = 0.25 * ra, 0.25 * rb
        per_a, per_b = self.periodic
        tol2 = (1e-13 * self._size_eq) ** 2
        tree, grid, cell = self._tree, self._grid_params, self._cell
        last = [math.nan, math.nan, math.nan, math.nan]  # y, z, alpha, beta of the last answer

        def solve(ty: float, tz: float, a: float, b: float, steps: int):
            used = 0
            for _ in range(steps):
                p = (a, b)
                ry, rz = Y(p) - ty, Z(p) - tz
                used += 2
                if ry * ry + rz * rz <= tol2:
                    return a, b, used
                j11, j12, j21, j22 = ya(p), yb(p), za(p), zb(p)
                used += 4
                det = j11 * j22 - j12 * j21
                da = -(j22 * ry - j12 * rz) / det
                db = -(j11 * rz - j21 * ry) / det
                reach = max(abs(da) / ra, abs(db) / rb) / 0.1
                if reach > 1.0:
                    da, db = da / reach, db / reach
                a, b = a + da, b + db
                if per_a:
                    a = a0 + math.fmod(a - a0, ra) + (ra if a < a0 else 0.0)
                if per_b:
                    b = b0 + math.fmod(b - b0, rb) + (rb if b < b0 else 0.0)
            charge_evaluations(used)
            raise ArithmeticError("no convergence")

        def derivatives(x: float, y: float, z: float):  # noqa: ARG001 - the implicit form F(x, y, z)
            ty, tz = y / s, z / s
            try:
                if not abs(ty - last[0]) + abs(tz - last[1]) <= cell:
                    raise ArithmeticError("no warm start")
                a, b, used = solve(ty, tz, last[2], last[3], _WARM_STEPS)
            except ArithmeticError:
                k = int(tree.query((ty, tz))[1])
                a, b, used = solve(ty, tz, float(grid[0][k]), float(grid[1][k]), _FAST_STEPS)
            if not (per_a or a0 - qa <= a <= a1 + qa) or not (per_b or b0 - qb <= b <= b1 + qb):
                charge_evaluations(used)
                raise ArithmeticError("far outside the parameter rectangle")
            # inside, clipped as parameters_of clips; just outside (an
            # integrator's stage past the rim), the expressions' continuation,
            # as the explicit and implicit forms' derivatives continue past D
            if per_a or a0 - ea <= a <= a1 + ea:
                a = a if per_a else min(max(a, a0), a1)
            if per_b or b0 - eb <= b <= b1 + eb:
                b = b if per_b else min(max(b, b0), b1)
            last[:] = ty, tz, a, b
            p = (a, b)
            charge_evaluations(used + 15)
            j11, j12, j21, j22 = ya(p), yb(p), za(p), zb(p)
            det = j11 * j22 - j12 * j21
            # J^-1 = [[i11, i12], [i21, i22]] (rows: alpha, beta; columns: y, z)
            i11, i12, i21, i22 = j22 / det, -j12 / det, -j21 / det, j11 / det
            pa_, pb_ = xa(p), xb(p)
            Xy = pa_ * i11 + pb_ * i21
            Xz = pa_ * i12 + pb_ * i22
            maa = xaa(p) - Xy * yaa(p) - Xz * zaa(p)
            mab = xab(p) - Xy * yab(p) - Xz * zab(p)
            mbb = xbb(p) - Xy * ybb(p) - Xz * zbb(p)
            # Hess X = J^-T M J^-1
            Xyy = i11 * (maa * i11 + mab * i21) + i21 * (mab * i11 + mbb * i21)
            Xyz = i11 * (maa * i12 + mab * i22) + i21 * (mab * i12 + mbb * i22)
            Xzz = i12 * (maa * i12 + mab * i22) + i22 * (mab * i12 + mbb * i22)
            return ([1.0 / s, -Xy / s, -Xz / s],
                    [0.0, 0.0, 0.0, -Xyy / s2, -Xyz / s2, -Xzz / s2])

        return derivatives

    def __getstate__(self):
        # the warm start is per thread and per process: not part of the surface
        state = self.__dict__.copy()
        state.pop("_last", None)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._last = threading.local()

    def _closest(self, p):
        """Parameters of the nearest surface point (Gauss-Newton from the nearest sample)."""
        q = np.asarray(p, dtype=float).reshape(-1, 3) / self.scale
        q[:, 0] += self._plane
        A, B = self._grid_params
        P = self._xyz(self._P, A, B)
        from scipy.spatial import cKDTree

        tree = cKDTree(P)
        _, k = tree.query(q)
        a, b = A[k].copy(), B[k].copy()
        (a0, a1), (b0, b1) = self.alpha_range, self.beta_range
        for _ in range(30):
            r = self._xyz(self._P, a, b) - q
            ta, tb = self._xyz(self._dPa, a, b), self._xyz(self._dPb, a, b)
            m11 = np.einsum("ij,ij->i", ta, ta)
            m12 = np.einsum("ij,ij->i", ta, tb)
            m22 = np.einsum("ij,ij->i", tb, tb)
            g1 = np.einsum("ij,ij->i", ta, r)
            g2 = np.einsum("ij,ij->i", tb, r)
            with np.errstate(all="ignore"):
                det = m11 * m22 - m12**2 + 1e-300
                da = -(m22 * g1 - m12 * g2) / det
                db = -(m11 * g2 - m12 * g1) / det
            a, b = self._wrap(a + np.nan_to_num(da), b + np.nan_to_num(db))
            a, b = np.clip(a, a0, a1), np.clip(b, b0, b1)
        shape = np.shape(p)[:-1]
        return a.reshape(shape), b.reshape(shape)

    # -- domain -----------------------------------------------------------------------

    def _edges(self):
        """The rectangle's four edges as (parameter functions, is_boundary) in
        counter-clockwise parameter order."""
        (a0, a1), (b0, b1) = self.alpha_range, self.beta_range
        pa, pb = self.periodic
        return [
            (lambda s: (a0 + s * (a1 - a0), np.full_like(s, b0)), not pb),
            (lambda s: (np.full_like(s, a1), b0 + s * (b1 - b0)), not pa),
            (lambda s: (a1 - s * (a1 - a0), np.full_like(s, b1)), not pb),
            (lambda s: (np.full_like(s, a0), b1 - s * (b1 - b0)), not pa),
        ]

    def _edge_yz(self, edge, s):
        a, b = edge(np.asarray(s, dtype=float))
        env = self._env(a, b)
        return self.scale * np.stack(np.broadcast_arrays(self._P[1](**env), self._P[2](**env)), -1)

    @functools.cached_property
    def _edge_samples(self):
        s = np.linspace(0.0, 1.0, _EDGE + 1)
        out = []
        for edge, boundary in self._edges():
            pts = self._edge_yz(edge, s)
            length = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
            degenerate = length <= 1e-9 * self._size_eq * self.scale
            out.append((edge, pts, length, boundary and not degenerate))
        return out

    @functools.cached_property
    def domain(self) -> Domain:
        pts = self._edge_polygon()
        if self.trimmed:
            return self._trimmed_domain(pts)
        return Domain(boundary=pts, center=self._center_mm(Domain(pts, np.zeros(2))))

    def _edge_polygon(self) -> np.ndarray:
        """The images of the rectangle's edges as one CCW polygon (M, 2) mm."""
        samples = self._edge_samples
        total = sum(length for _, _, length, _ in samples)
        rings = []
        for edge, _, length, _ in samples:
            n = max(2, int(round(400 * length / total)))
            rings.append(self._edge_yz(edge, np.linspace(0.0, 1.0, n + 1)[:-1]))
        pts = np.vstack(rings)
        keep = np.ones(len(pts), dtype=bool)
        step = np.hypot(*(pts - np.roll(pts, 1, axis=0)).T)
        keep &= step > 1e-12 * self._size_eq * self.scale
        pts = pts[keep] if keep.any() else pts[:1]
        area = 0.5 * np.sum(pts[:, 0] * np.roll(pts[:, 1], -1) - np.roll(pts[:, 0], -1) * pts[:, 1])
        if area < 0:
            pts = pts[::-1].copy()
        return pts

    def _center_mm(self, provisional: Domain) -> np.ndarray:
        if self._center_given is not None:
            c = np.array(self._center_given) * self.scale
            if not np.isfinite(self.lift(c[0], c[1])):
                below = f" (below plane {shown(self.plane_spec)})" if self.trimmed else ""
                raise SurfaceError(
                    f"{self.name}: the centre {tuple(c / self.scale)} is not in D{below}"
                )
            return c
        b = provisional.boundary
        y, z = b[:, 0], b[:, 1]
        cross = y * np.roll(z, -1) - np.roll(y, -1) * z
        area = 0.5 * np.sum(cross)
        cy = np.sum((y + np.roll(y, -1)) * cross) / (6 * area)
        cz = np.sum((z + np.roll(z, -1)) * cross) / (6 * area)
        if self.is_graph and np.isfinite(self.lift(cy, cz)) and provisional.contains(cy, cz):
            return np.array([cy, cz])
        (a0, a1), (b0, b1) = self.alpha_range, self.beta_range
        return self.evaluate(0.5 * (a0 + a1), 0.5 * (b0 + b1))[1:].copy()

    def _liftable(self, y, z) -> np.ndarray:
        return np.isfinite(self.lift(y, z))

    def _trimmed_domain(self, untrimmed: np.ndarray) -> Domain:
        """D of the trimmed surface, found as the graph forms find theirs: rim
        points on rays from the centre O (the untrimmed rule for O, or the
        sample nearest the rectangle's centre that stands above the plane),
        refined where the boundary bends; D must be star-shaped about O."""
        c = self._center_mm(Domain(untrimmed, np.zeros(2)))
        if not self._liftable(c[0], c[1]):
            c = self._trimmed_start()
        angles = np.linspace(0.0, 2.0 * np.pi, 64, endpoint=False)
        _, star = ray_exit(self._liftable, c, angles, self._reach(c), self.name)
        if not star.all():
            bad = float(angles[np.argmin(star)])
            raise SurfaceError(
                f"{self.name}: D above plane {shown(self.plane_spec)} is not star-shaped about "
                f"({c[0]:.4g}, {c[1]:.4g}) mm: the ray at angle {bad:.3g} rad leaves and "
                "re-enters it; give a center"
            )
        boundary = refine_boundary(lambda t: self._trimmed_rims(t, c), c)
        return Domain(boundary=boundary, center=np.asarray(c, dtype=float).copy())

    def _trimmed_start(self) -> np.ndarray:
        (a0, a1), (b0, b1) = self.alpha_range, self.beta_range
        A, B = np.meshgrid(np.linspace(a0, a1, 33), np.linspace(b0, b1, 33), indexing="ij")
        P = self.evaluate(A, B)
        above = P[..., 0] > 0.0
        if not above.any():  # pragma: no cover - _sample refused it
            raise SurfaceError(f"{self.name}: nothing stands above plane {shown(self.plane_spec)}")
        mid = np.array([0.5 * (a0 + a1), 0.5 * (b0 + b1)])
        k = np.argmin(np.where(above, np.hypot(A - mid[0], B - mid[1]), np.inf))
        i, j = np.unravel_index(k, A.shape)
        return P[i, j, 1:].copy()

    def _reach(self, c) -> float:
        pts = np.vstack([pts for _, pts, _, _ in self._edge_samples])
        return float(np.max(np.hypot(pts[:, 0] - c[0], pts[:, 1] - c[1]))) * 1.01 + 1e-9

    def _trimmed_rims(self, angles, c) -> np.ndarray:
        """Distances (M,) mm from c along the rays at ``angles`` to the rim of
        the trimmed D: the untrimmed rim where it stands at or above the
        plane, else the root of the untrimmed height minus the plane before
        it (Illinois steps, to the last floating-point step, on the side
        inside D). Assumes D star-shaped about c, as ``domain`` checks."""
        angles = np.atleast_1d(np.asarray(angles, dtype=float))
        d = np.column_stack([np.cos(angles), np.sin(angles)])
        rim = self._edge_rims(angles, c)
        hi = np.einsum("ij,ij->i", rim - c, d)
        # the exact edge point may round outside the rectangle: just inside it
        hi_in = hi * (1.0 - 1e-12)

        out = hi.copy()
        q = c + hi_in[:, None] * d
        a, b = self._params(q[:, 0], q[:, 1], trim=False)
        fhi = self._P[0](**self._env(a, b)) - self._plane
        low = ~(fhi >= 0.0)  # below the plane at the untrimmed rim (or no height there)
        if not low.any():
            return out
        idx = np.nonzero(low)[0]
        dd = d[idx]

        def h(t):
            q = c + t[:, None] * dd
            a, b = self._params(q[:, 0], q[:, 1], trim=False)
            v = self._P[0](**self._env(a, b)) - self._plane
            return np.where(np.isfinite(v), v, -1.0)  # no height: outside

        lo = np.zeros(len(idx))
        flo = h(lo)
        if not np.all(flo >= 0.0):
            bad = float(angles[idx[np.argmin(flo >= 0.0)]])
            raise SurfaceError(
                f"{self.name}: the ray at angle {bad:.4g} rad starts below plane "
                f"{shown(self.plane_spec)}"
            )
        hi2 = hi_in[idx].copy()
        fh = h(hi2)
        side = np.zeros(len(idx), dtype=np.int8)
        for _ in range(200):
            live = hi2 - lo > 4.0 * np.finfo(float).eps * np.maximum(hi2, 1e-300)
            if not live.any():
                break
            with np.errstate(all="ignore"):
                t = hi2 - fh * (hi2 - lo) / (fh - flo)
            mid = 0.5 * (lo + hi2)
            t = np.where(np.isfinite(t) & (t > lo) & (t < hi2), t, mid)
            ft = h(t)
            up = ft >= 0.0
            # Illinois: halve the stale end's value when the same end moves twice
            flo = np.where(live & ~up & (side == -1), 0.5 * flo, flo)
            fh = np.where(live & up & (side == 1), 0.5 * fh, fh)
            lo = np.where(live & up, t, lo)
            flo = np.where(live & up, ft, flo)
            hi2 = np.where(live & ~up, t, hi2)
            fh = np.where(live & ~up, ft, fh)
            side = np.where(live, np.where(up, 1, -1), side).astype(np.int8)
        out[idx] = lo
        return out

    def rim_points(self, angles) -> np.ndarray:
        """Exact rim points (M, 2) for the rays from O at ``angles``: the first
        crossing with an edge image, refined by bisection on the edge parameter
        to rounding (for a trimmed surface: bisected on membership)."""
        angles = np.atleast_1d(np.asarray(angles, dtype=float))
        c = self.domain.center
        if self.trimmed:
            d = self._trimmed_rims(angles, c)
            return np.column_stack([c[0] + d * np.cos(angles), c[1] + d * np.sin(angles)])
        return self._edge_rims(angles, c)

    def _edge_rims(self, angles, c) -> np.ndarray:
        """Where the rays from c (mm) at ``angles`` first cross an edge image (M, 2)."""
        d = np.column_stack([np.cos(angles), np.sin(angles)])  # (M, 2)
        eps = 1e-12 * self._size_eq * self.scale
        best = np.full((len(angles), 2), np.nan)
        best_t = np.full(len(angles), np.inf)
        for edge, pts, _, boundary in self._edge_samples:
            if not boundary:
                continue
            rel = pts - c  # (K, 2)
            f = rel[None, :, 0] * d[:, None, 1] - rel[None, :, 1] * d[:, None, 0]  # (M, K)
            t = rel @ d.T  # (K, M)
            sf = np.sign(f)
            hit = (sf[:, :-1] * sf[:, 1:] <= 0) & (np.maximum(t[:-1], t[1:]).T > eps)
            # a ray through a corner of D (e.g. the pole where two edges meet)
            # may touch the edges only at their end points
            for end in (0, len(pts) - 1):
                at = np.nonzero((np.abs(f[:, end]) <= eps) & (t[end] > eps) & (t[end] < best_t))[0]
                best[at], best_t[at] = pts[end], t[end, at]
            m, k = np.nonzero(hit)
            if not len(m):
                continue
            s = np.linspace(0.0, 1.0, len(pts))
            lo, hi = s[k], s[k + 1]
            flo = f[m, k]
            dm = d[m]

            def cross(u, edge=edge, dm=dm):
                q = self._edge_yz(edge, u) - c
                return q[:, 0] * dm[:, 1] - q[:, 1] * dm[:, 0]

            for _ in range(64):  # bisection to the last floating-point step
                mid = 0.5 * (lo + hi)
                live = (mid > lo) & (mid < hi) & (flo != 0)
                if not live.any():
                    break
                fm = cross(mid)
                same = np.sign(fm) == np.sign(flo)
                lo = np.where(live & same, mid, lo)
                hi = np.where(live & ~same, mid, hi)
                flo = np.where(live & same, fm, flo)
            u = np.where(flo == 0, lo, 0.5 * (lo + hi))
            q = self._edge_yz(edge, u)
            tq = np.einsum("ij,ij->i", q - c, dm)
            for mi, qi, ti in zip(m, q, tq, strict=True):
                if eps < ti < best_t[mi]:
                    best[mi], best_t[mi] = qi, ti
        if np.isnan(best).any():
            bad = float(angles[np.isnan(best[:, 0])][0])
            raise SurfaceError(f"{self.name}: the ray at angle {bad:.4g} rad never leaves D")
        return best

    def rim_point(self, angle: float) -> np.ndarray:
        return self.rim_points([float(angle)])[0]

    # -- drawing and description ---------------------------------------------------------

    def grid(self, n_alpha: int = 48, n_beta: int | None = None):
        """(X, Y, Z) arrays (n_alpha, n_beta) mm over the parameter rectangle."""
        n_beta = n_alpha if n_beta is None else n_beta
        a = np.linspace(*self.alpha_range, max(int(n_alpha), 2))
        b = np.linspace(*self.beta_range, max(int(n_beta), 2))
        if self.trimmed:
            fitted = self._trimmed_grid(a, len(b), along=1)
            if fitted is None:
                P = self._trimmed_grid(b, len(a), along=0)
                if P is not None:
                    P = P.transpose(1, 0, 2)
            else:
                P = fitted
            if P is not None:
                return P[..., 0], P[..., 1], P[..., 2]
        A, B = np.meshgrid(a, b, indexing="ij")
        P = self.evaluate(A, B)
        if self.trimmed:  # the part below the plane is not the surface (NaN, as off D)
            P[P[..., 0] < 0.0] = np.nan
        return P[..., 0], P[..., 1], P[..., 2]

    def _trimmed_grid(self, fixed, n: int, along: int):
        """A grid of the trimmed surface: for each value of one parameter
        (``fixed``), n points over the other's longest interval above the
        plane (its ends bisected onto the plane); None if a value has none."""
        ranges = (self.alpha_range, self.beta_range)
        lo, hi = ranges[along]
        t = np.linspace(lo, hi, 257)

        def height(f, u):
            a, b = (f, u) if along == 1 else (u, f)
            return self._P[0](**self._env(a, b)) - self._plane

        F, T = np.meshgrid(fixed, t, indexing="ij")
        up = height(F, T) >= 0.0
        ends = np.empty((len(fixed), 2))
        for i, row in enumerate(up):
            if not row.any():
                return None
            edges = np.diff(np.concatenate([[0], row.astype(int), [0]]))
            starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
            k = int(np.argmax(stops - starts))
            ends[i] = t[starts[k]], t[stops[k]]
        out_lo = np.where(ends[:, 0] > lo, ends[:, 0] - (t[1] - t[0]), lo)
        out_hi = np.where(ends[:, 1] < hi, ends[:, 1] + (t[1] - t[0]), hi)
        inn = ends.copy()
        for _ in range(52):  # both ends onto the plane, on the side above it
            for j, out in ((0, out_lo), (1, out_hi)):
                mid = 0.5 * (inn[:, j] + out)
                ok = height(fixed, mid) >= 0.0
                inn[:, j] = np.where(ok, mid, inn[:, j])
                out[:] = np.where(ok, out, mid)
        s = np.linspace(0.0, 1.0, n)
        U = inn[:, :1] + s[None, :] * (inn[:, 1:] - inn[:, :1])
        Fx = np.broadcast_to(np.asarray(fixed)[:, None], U.shape)
        P = self.evaluate(Fx, U) if along == 1 else self.evaluate(U, Fx)
        P[..., 0] = np.maximum(P[..., 0], 0.0)  # the bisected ends: on the plane to rounding
        return P

    def spec(self) -> dict:
        out = {
            "kind": self.kind,
            "x": self.texts[0],
            "y": self.texts[1],
            "z": self.texts[2],
            "alpha_range": list(self.alpha_range_spec),
            "beta_range": list(self.beta_range_spec),
            "scale": self.scale,
        }
        if self.parameters != ("alpha", "beta"):
            out["parameters"] = list(self.parameters)
        if self._center_given is not None:
            out["center"] = list(self._center_given)
        if self.trimmed:
            out["plane"] = self.plane_spec
        if self.name != type(self).name:
            out["name"] = self.name
        return out

    def __repr__(self) -> str:
        return f"ParametricSurface({self.name!r})"
