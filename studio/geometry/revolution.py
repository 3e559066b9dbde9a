"""Surfaces of revolution about the X axis from a drawn generatrix.

The designer drags control points (rho_i, x_i), mm (times ``scale``): the
first on the axis (rho_0 = 0), rho strictly increasing, the last the rim on
the platform (x = 0), all others above it. The profile x = g(rho) is the
cubic spline through them with zero slope on the axis and the not-a-knot
condition at the rim (scipy ``CubicSpline(bc_type=((1, 0.0), 'not-a-knot'))``):
smooth (C2) through the apex, so the surface has a tangent plane and finite
curvature there, and it reproduces any profile a + b rho^2 + c rho^3 exactly.
The rim slope is left to the data; near a horizontal rim the spline may
graze the platform by up to 1e-4 of the height, which the lift clips to 0.

F = (x - g(rho)) / scale (F_mm(p) = F_eq(p / scale) as for the other forms),
rho = sqrt(y^2 + z^2); gradient and Hessian are exact, with the axis handled
by the limit g'(rho)/rho -> g''(0).
"""

from __future__ import annotations

import functools

import numpy as np

from studio.geometry.expr import MAX_NUMBER
from studio.geometry.graph import GraphSurface, split_points
from studio.geometry.surface import Domain, SurfaceError

_AXIS = 1e-9  # relative rho below which g'(rho)/rho is replaced by g''(rho)


class RevolutionSurface(GraphSurface):
    """x = g(rho) about the X axis through the origin, rho <= rho_rim."""

    kind = "revolution"
    name = "revolution"

    def __init__(self, control_points, scale: float = 1.0, name: str | None = None):
        super().__init__(scale=scale, name=name)
        pts = _validate(control_points)
        self.control_points = pts
        self._rho = pts[:, 0] * self.scale
        self._x = pts[:, 1] * self.scale
        self.rim_radius = float(self._rho[-1])
        from scipy.interpolate import CubicSpline  # here: slow to import, only needed here

        self._g = CubicSpline(self._rho, self._x, bc_type=((1, 0.0), "not-a-knot"))
        self._dg = self._g.derivative(1)
        self._d2g = self._g.derivative(2)
        r = np.linspace(0.0, self.rim_radius, 4001)[:-1]
        gx = self._g(r)
        low = int(np.argmin(gx))
        # near a horizontal rim the spline may graze the platform by rounding-level
        # amounts; a real dip (more than 1e-4 of the height) is the designer's to fix
        if gx[low] < -1e-4 * float(np.max(self._x)) or (
            low > 0 and gx[low] <= 0.0 and r[low] < 0.99 * self.rim_radius
        ):
            raise SurfaceError(
                f"the interpolated profile dips to x = {gx[low]:.3g} mm at rho = {r[low]:.3g} mm, "
                "on or below the platform before the rim: move the control points up or apart"
            )

    # -- profile -------------------------------------------------------------

    def profile(self, rho) -> np.ndarray:
        """g(rho), mm (NaN beyond the rim)."""
        rho = np.asarray(rho, dtype=float)
        with np.errstate(invalid="ignore"):
            inside = (rho >= 0.0) & (rho <= self.rim_radius)
        g = np.maximum(self._g(np.clip(rho, 0.0, self.rim_radius)), 0.0)
        return np.where(inside, g, np.nan)

    def _inside_eq(self, y, z):
        s = self.scale
        return np.hypot(y * s, z * s) <= self.rim_radius

    def lift(self, y, z) -> np.ndarray:
        y, z = np.broadcast_arrays(np.asarray(y, dtype=float), np.asarray(z, dtype=float))
        return self.profile(np.hypot(y, z))

    # -- exact rim and domain: a circle ---------------------------------------

    def rim_distances(self, angles) -> np.ndarray:
        return np.full(np.shape(np.atleast_1d(angles)), self.rim_radius)

    @functools.cached_property
    def domain(self) -> Domain:
        a = np.linspace(0.0, 2.0 * np.pi, 400, endpoint=False)
        b = self.rim_radius * np.column_stack([np.cos(a), np.sin(a)])
        return Domain(boundary=b, center=np.zeros(2))

    def is_revolution(self, tol: float = 1e-9) -> bool:  # noqa: ARG002 - exact by construction
        return True

    def rotational_symmetry_order(self, tol: float = 1e-9, max_order: int = 64) -> int:  # noqa: ARG002 - exact by construction
        return int(max_order)

    # -- implicit form ----------------------------------------------------------

    def _radial(self, y, z):
        rho = np.hypot(y, z)
        r = np.clip(rho, 0.0, self.rim_radius)
        d1, d2 = self._dg(r), self._d2g(r)
        near = rho <= _AXIS * self.rim_radius
        with np.errstate(invalid="ignore", divide="ignore"):
            q = np.where(near, d2, d1 / np.where(near, 1.0, rho))  # g'(rho)/rho
            uy = np.where(near, 0.0, y / np.where(near, 1.0, rho))
            uz = np.where(near, 0.0, z / np.where(near, 1.0, rho))
        beyond = rho > self.rim_radius * (1 + 1e-12)
        return rho, q, d2, uy, uz, beyond

    def F(self, points) -> np.ndarray:
        x, y, z = split_points(points)
        return (x - self.profile(np.hypot(y, z))) / self.scale

    def grad(self, points) -> np.ndarray:
        x, y, z = split_points(points)
        rho, q, _, _, _, beyond = self._radial(y, z)
        g = np.stack(np.broadcast_arrays(np.ones_like(rho), -q * y, -q * z), axis=-1)
        g[beyond] = np.nan
        return g / self.scale

    def hessian(self, points) -> np.ndarray:
        x, y, z = split_points(points)
        rho, q, d2, uy, uz, beyond = self._radial(y, z)
        H = np.zeros(rho.shape + (3, 3))
        H[..., 1, 1] = -(d2 * uy * uy + q * (1.0 - uy * uy))
        H[..., 2, 2] = -(d2 * uz * uz + q * (1.0 - uz * uz))
        H[..., 1, 2] = H[..., 2, 1] = -(d2 - q) * uy * uz
        H[beyond] = np.nan
        return H / self.scale

    def spec(self) -> dict:
        out = {"kind": self.kind, "control_points": self.control_points.tolist()}
        if self.scale != 1.0:
            out["scale"] = self.scale
        if self.name != type(self).name:
            out["name"] = self.name
        return out


#: control points of a generatrix (a drawn profile has tens)
MAX_CONTROL_POINTS = 1000


def _validate(control_points) -> np.ndarray:
    if hasattr(control_points, "__len__") and len(control_points) > MAX_CONTROL_POINTS:
        raise SurfaceError(
            f"control_points: at most {MAX_CONTROL_POINTS}, got {len(control_points)}"
        )
    try:
        pts = np.asarray(control_points, dtype=float)
    except OverflowError:
        raise SurfaceError(
            "control points must be finite numbers (an integer is too large)"
        ) from None
    except (TypeError, ValueError):
        raise SurfaceError(
            "control_points must be a list of [rho, x] pairs (mm), got " + repr(control_points)[:80]
        ) from None
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise SurfaceError(
            f"control_points must be [rho, x] pairs, got an array of shape {pts.shape}"
        )
    if len(pts) < 3:
        raise SurfaceError(f"a generatrix needs at least 3 control points, got {len(pts)}")
    if not np.all(np.isfinite(pts)):
        raise SurfaceError("control points must be finite numbers")
    if np.max(np.abs(pts)) > MAX_NUMBER:
        raise SurfaceError(
            f"control points must lie within +-{MAX_NUMBER:g}, got {np.max(np.abs(pts)):g}"
        )
    if pts[0, 0] != 0.0:
        raise SurfaceError(
            f"the first control point must lie on the axis (rho = 0), got rho = {pts[0, 0]:g}"
        )
    for i in range(1, len(pts)):
        if not pts[i, 0] > pts[i - 1, 0]:
            raise SurfaceError(
                f"control point {i + 1} (rho = {pts[i, 0]:g}) must lie beyond control point {i} "
                f"(rho = {pts[i - 1, 0]:g}): rho must increase strictly"
            )
    if pts[-1, 1] != 0.0:
        raise SurfaceError(
            f"the last control point is the rim and must lie on the platform (x = 0), "
            f"got x = {pts[-1, 1]:g}"
        )
    for i in range(len(pts) - 1):
        if not pts[i, 1] > 0.0:
            raise SurfaceError(
                f"control point {i + 1} has x = {pts[i, 1]:g}: every point before the rim "
                "must stand above the platform (x > 0)"
            )
    return pts
