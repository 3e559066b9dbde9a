"""Implicit surfaces F(x, y, z) = 0 with a side condition such as x > 0.

F is written so that F < 0 inside the body bounded by the surface and the
platform (the hemisphere: F = x^2 + y^2 + z^2 - r^2). The projection domain D
is where the platform lies inside the body, F(x0, y, z) <= 0 (x0 = 0 for the
side x > 0), intersected with an optional region (inequalities in y and z,
e.g. 'y^2 + z^2 <= 1' for the central bump of the sinusoid, whose F(0, y, z)
never turns positive).

``lift(y, z)`` is the first root of F(., y, z) on the given side, counted from
the platform: bracketed on a grid of 32 cells up to a height bound, then
refined by Newton steps on the analytic dF/dx, each kept inside the bracket
(bisection otherwise), until the step is below two ulps. On the rim,
F(x0, y, z) = 0 and the lift is x0 itself, so the hemisphere's lift and
normal are exact there too.

Gradients and Hessians are analytic: symbolic derivatives of the compiled F.
In mm, F_mm(p) = F(p / scale), so grad_mm = grad F / scale and
hessian_mm = hess F / scale^2.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from studio.geometry.errors import shown
from studio.geometry.graph import (
    GraphSurface,
    field_expression,
    nan_safe,
    nonfinite_reason,
    parse_side,
    positive,
    split_points,
    stack_last,
)
from studio.geometry.surface import SurfaceError

_XYZ = ("x", "y", "z")
_CELLS = 32
#: a given height above this multiple of D's radius leaves the 32 bracketing
#: cells too coarse to find the first root
MAX_HEIGHT_RATIO = 1e6


class ImplicitSurface(GraphSurface):
    """F(x, y, z) = 0 on one side of the platform, in equation units times ``scale`` mm."""

    kind = "implicit"
    name = "implicit"

    def __init__(
        self,
        F_text: str,
        side: str = "x > 0",
        scale: float = 1.0,
        region=None,
        center=None,
        name: str | None = None,
        extent: float | None = None,
        height: float | None = None,
    ):
        super().__init__(scale=scale, center=center, name=name, region=region, extent=extent)
        self.F_text = F_text
        self.side = side
        self._F = field_expression(F_text, _XYZ, "F", order=2)
        _, op, self._x0 = parse_side(side)
        self._dir = 1.0 if op in (">", ">=") else -1.0
        self._dF = tuple(self._F.diff(v) for v in _XYZ)
        self._height_given = None if height is None else positive(height, "height")
        if not self._F.names & {"x"}:
            raise SurfaceError(f"{self.name}: F = {shown(F_text)} does not depend on x")
        self._center_eq  # noqa: B018 - validates the centre (and the sign of F) now

    # -- the implicit form -------------------------------------------------

    def _eq(self, points):
        x, y, z = split_points(points)
        s = self.scale
        return x / s, y / s, z / s

    def F(self, points) -> np.ndarray:
        """F at points (N, 3) mm (F_mm(p) = F(p / scale)): < 0 inside the body."""
        x, y, z = self._eq(points)
        return self._F(x=x, y=y, z=z)

    def grad(self, points) -> np.ndarray:
        """Analytic gradient of F_mm at points (N, 3) -> (N, 3)."""
        x, y, z = self._eq(points)
        return nan_safe(self._grad_eq, x, y, z) / self.scale

    def _grad_eq(self, x, y, z):
        g = [d(x=x, y=y, z=z) for d in self._dF]
        return stack_last(g, np.broadcast_shapes(*(np.shape(v) for v in g)))

    @functools.cached_property
    def _d2F(self):
        return tuple(tuple(self._dF[i].diff(_XYZ[j]) for j in range(3)) for i in range(3))

    def hessian(self, points) -> np.ndarray:
        """Analytic Hessian of F_mm at points (N, 3) -> (N, 3, 3)."""
        x, y, z = self._eq(points)
        return nan_safe(self._hessian_eq, x, y, z) / self.scale**2

    def _hessian_eq(self, x, y, z):
        d2 = self._d2F
        vals = {}
        for i in range(3):
            for j in range(i, 3):
                vals[i, j] = vals[j, i] = d2[i][j](x=x, y=y, z=z)
        rows = [
            np.stack(np.broadcast_arrays(*(vals[i, j] for j in range(3))), axis=-1)
            for i in range(3)
        ]
        return np.stack(np.broadcast_arrays(*rows), axis=-2)

    def scalar_derivatives(self):
        """A function (x, y, z) mm -> (gradient (3,), Hessian (xx, xy, xz, yy,
        yz, zz)) of F_mm in floats, for one point at a time; it raises one of
        ``expr.ScalarDomain`` (or returns non-finite values) where the caller
        must use the vectorized ``grad`` and ``hessian`` instead."""
        s = self.scale
        s2 = s**2  # divided, not multiplied by 1/s: the vectorized forms' rounding
        g = [d.scalar for d in self._dF]
        d2 = self._d2F
        h = [d2[i][j].scalar for i, j in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))]

        def derivatives(x: float, y: float, z: float):
            p = (x / s, y / s, z / s)
            return [f(p) / s for f in g], [f(p) / s2 for f in h]

        return derivatives

    # -- domain --------------------------------------------------------------

    def _inside_eq(self, y, z):
        f0 = self._F(x=self._x0, y=y, z=z)
        return (f0 <= 0.0) & self._region_ok(y, z)

    def _centre_problem(self, y: float, z: float) -> str | None:
        f0 = float(self._F(x=self._x0, y=y, z=z))
        if not math.isfinite(f0):
            where = f"(x, y, z) = ({self._x0:g}, {y:g}, {z:g}), the centre of D on the platform"
            return f"F = {shown(self.F_text)} {nonfinite_reason(f0, where)}"
        return super()._centre_problem(y, z)

    def _unbounded_hint(self) -> str:
        return (
            f"F = {shown(self.F_text)} stays <= 0 on the platform x = {self._x0:g} all along "
            "it, so D is unbounded: restrict it with a region"
        )

    def _outside_hint(self) -> str:
        c = self._center_given if self._center_given is not None else (0.0, 0.0)
        f0 = float(self._F(x=self._x0, y=c[0], z=c[1]))
        if f0 > 0:
            return (
                f" (F there is {f0:g} > 0: write F so that F < 0 inside the body, "
                "e.g. flip its sign, or give a centre inside D)"
            )
        return " (outside the region)"

    # -- lift ----------------------------------------------------------------

    @functools.cached_property
    def _height(self) -> float:
        """A height (equation units) above which F > 0 over all of D."""
        b = self.domain.boundary / self.scale
        c = self._center_eq
        reach = float(np.max(np.hypot(b[:, 0] - c[0], b[:, 1] - c[1])))
        s = np.array([0.0, 0.25, 0.5, 0.75, 0.9, 0.97])[:, None]
        ys = (c[0] + s * (b[None, :, 0] - c[0])).ravel()
        zs = (c[1] + s * (b[None, :, 1] - c[1])).ravel()
        if self._height_given is not None:
            h = self._height_given
            if h > MAX_HEIGHT_RATIO * reach:
                raise SurfaceError(
                    f"{self.name}: height {h:g} is more than {MAX_HEIGHT_RATIO:g} times the "
                    f"radius of D ({reach:.4g}); the lift could not resolve the surface"
                )
            top = self._F(x=self._x0 + self._dir * h, y=ys, z=zs)
            if not np.all(top > 0):
                k = int(np.argmin(np.where(top > 0, np.inf, 0.0)))
                raise SurfaceError(
                    f"{self.name}: height {h:g} is too low: F at x = "
                    f"{self._x0 + self._dir * h:g} above (y, z) = ({ys[k]:.4g}, {zs[k]:.4g}) "
                    f"is {float(top[k]):g}, not > 0 (give a larger height or none)"
                )
            return h
        h = 2.0 * reach
        for _ in range(40):
            top = self._F(x=self._x0 + self._dir * h, y=ys, z=zs)
            if np.all(top > 0):
                return h
            nan = np.isnan(top)
            if nan.any():
                k = int(np.argmax(nan))
                where = f"(x, y, z) = ({self._x0 + self._dir * h:.4g}, {ys[k]:.4g}, {zs[k]:.4g})"
                reason = nonfinite_reason(float(top[k]), where)
                raise SurfaceError(
                    f"{self.name}: F = {shown(self.F_text)} {reason}, above D: it must turn "
                    "positive outside the body"
                )
            h *= 2.0
        raise SurfaceError(
            f"{self.name}: F = {shown(self.F_text)} does not turn positive above D "
            "(it must be < 0 inside the body and > 0 outside)"
        )

    def lift(self, y, z) -> np.ndarray:
        y, z = np.broadcast_arrays(np.asarray(y, dtype=float), np.asarray(z, dtype=float))
        shape = y.shape
        s = self.scale
        ye, ze = y.ravel() / s, z.ravel() / s
        out = np.full(ye.shape, np.nan)
        with np.errstate(invalid="ignore"):
            ok = self._inside_eq(ye, ze)
        idx = np.nonzero(ok)[0]
        if len(idx):
            out[idx] = self._roots(ye[idx], ze[idx])
        return (out * s).reshape(shape)

    def liftable(self, y, z) -> np.ndarray:
        """Where ``lift`` is finite (bool, the shape of y and z): inside D and
        F turning positive above the platform, found on the same grid of
        cells as the lift's, without refining the root (a bracketed root
        is always found, and finite)."""
        y, z = np.broadcast_arrays(np.asarray(y, dtype=float), np.asarray(z, dtype=float))
        shape = y.shape
        s = self.scale
        ye, ze = y.ravel() / s, z.ravel() / s
        with np.errstate(invalid="ignore"):
            ok = self._inside_eq(ye, ze)
        out = np.zeros(ye.shape, dtype=bool)
        idx = np.nonzero(ok)[0]
        if len(idx):
            yi, zi = ye[idx], ze[idx]
            f0 = self._F(x=self._x0, y=yi, z=zi)
            good = f0 == 0.0
            todo = np.nonzero(f0 < 0.0)[0]
            if len(todo):
                xs = self._x0 + self._dir * self._height * np.linspace(0.0, 1.0, _CELLS + 1)
                fg = self._F(x=xs[None, :], y=yi[todo][:, None], z=zi[todo][:, None])
                good[todo] = (fg >= 0.0).any(axis=1)
            out[idx] = good
        return out.reshape(shape)

    def _roots(self, y, z) -> np.ndarray:
        F, Fx = self._F, self._dF[0]
        x0, sgn = self._x0, self._dir
        f0 = F(x=x0, y=y, z=z)
        root = np.full(y.shape, np.nan)
        root[f0 == 0.0] = x0
        todo = np.nonzero(f0 < 0.0)[0]
        if not len(todo):
            return root
        y, z = y[todo], z[todo]
        xs = x0 + sgn * self._height * np.linspace(0.0, 1.0, _CELLS + 1)
        fg = F(x=xs[None, :], y=y[:, None], z=z[:, None])
        pos = fg >= 0.0
        found = pos.any(axis=1)
        k = np.argmax(pos, axis=1)
        rows = np.arange(len(y))
        a, b = xs[np.maximum(k - 1, 0)], xs[k]  # F(a) < 0 <= F(b)
        fa, fb = fg[rows, np.maximum(k - 1, 0)], fg[rows, k]
        with np.errstate(all="ignore"):
            x = np.where(fb == 0.0, b, a - fa * (b - a) / (fb - fa))
        x = np.where(np.isfinite(x), x, 0.5 * (a + b))
        live = found & (fb != 0.0)
        for _ in range(100):
            i = np.nonzero(live)[0]
            if not len(i):
                break
            xi, ai, bi = x[i], a[i], b[i]
            fx = F(x=xi, y=y[i], z=z[i])
            neg = fx < 0.0
            a[i] = np.where(neg, xi, ai)
            b[i] = np.where(neg, bi, xi)
            with np.errstate(all="ignore"):
                xn = xi - fx / Fx(x=xi, y=y[i], z=z[i])
            lo, hi = np.minimum(a[i], b[i]), np.maximum(a[i], b[i])
            inside = np.isfinite(xn) & (xn > lo) & (xn < hi)
            xn = np.where(inside, xn, 0.5 * (a[i] + b[i]))
            step = np.abs(xn - xi)
            done = (fx == 0.0) | (step <= 2.3e-16 * np.abs(xi)) | (hi - lo <= 4.5e-16 * np.abs(xi))
            x[i] = np.where(fx == 0.0, xi, xn)
            live[i] = ~done
        root[todo] = np.where(found, x, np.nan)
        return root

    # -- description -----------------------------------------------------------

    def spec(self) -> dict:
        out = {"kind": self.kind, "F": self.F_text, "side": self.side}
        out.update(self._common_spec())
        if self._height_given is not None:
            out["height"] = self._height_given
        return out
