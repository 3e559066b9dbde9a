"""Explicit surfaces x = f(y, z) over a rectangle of the platform.

D is the rectangle y_range x z_range (equation units), intersected with
f >= 0 when the surface must stand on the platform (``clip_to_platform``,
the default) and with an optional region. The implicit form is
F = x - f(y, z), so F < 0 below the surface and e1 = -grad F/|grad F| points
to -X at a summit, as for the implicit surfaces. The lift is f itself.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from studio.geometry.errors import shown
from studio.geometry.graph import (
    GraphSurface,
    as_pair,
    field_expression,
    nan_safe,
    nonfinite_reason,
    split_points,
)
from studio.geometry.surface import SurfaceError

_YZ = ("y", "z")


class ExplicitSurface(GraphSurface):
    """x = f(y, z) in equation units times ``scale`` mm."""

    kind = "explicit"
    name = "explicit"

    def __init__(
        self,
        f_text: str,
        y_range,
        z_range,
        scale: float = 1.0,
        clip_to_platform: bool = True,
        region=None,
        center=None,
        name: str | None = None,
        extent: float | None = None,
    ):
        self.y_range_spec, self.z_range_spec = y_range, z_range
        self.y_range = as_pair(y_range, "y_range")
        self.z_range = as_pair(z_range, "z_range")
        super().__init__(scale=scale, center=center, name=name, region=region, extent=extent)
        self.f_text = f_text
        if not isinstance(clip_to_platform, bool):
            # bool("false") is True: a string must not silently mean yes
            raise SurfaceError(
                f"clip_to_platform must be true or false, got {shown(clip_to_platform)}"
            )
        self.clip_to_platform = clip_to_platform
        self._f = field_expression(f_text, _YZ, "f", order=2)
        self._df = tuple(self._f.diff(v) for v in _YZ)
        self._center_eq  # noqa: B018 - validates the centre now

    def _default_extent(self):
        return max(self.y_range[1] - self.y_range[0], self.z_range[1] - self.z_range[0]) / 2

    def _default_center(self):
        return (0.5 * sum(self.y_range), 0.5 * sum(self.z_range))

    def _inside_eq(self, y, z):
        (y0, y1), (z0, z1) = self.y_range, self.z_range
        ok = (y >= y0) & (y <= y1) & (z >= z0) & (z <= z1)
        if self.clip_to_platform:
            ok &= self._f(y=y, z=z) >= 0.0
        return ok & self._region_ok(y, z)

    def _centre_problem(self, y: float, z: float) -> str | None:
        f0 = float(self._f(y=y, z=z))
        if not math.isfinite(f0):
            where = f"(y, z) = ({y:g}, {z:g}), the centre of D"
            return f"f = {shown(self.f_text)} {nonfinite_reason(f0, where)}"
        return super()._centre_problem(y, z)

    def _outside_hint(self) -> str:
        return " (outside the ranges, below the platform, or outside the region)"

    def lift(self, y, z) -> np.ndarray:
        s = self.scale
        y, z = np.broadcast_arrays(np.asarray(y, dtype=float), np.asarray(z, dtype=float))
        ye, ze = y / s, z / s
        x = self._f(y=ye, z=ze)
        with np.errstate(invalid="ignore"):
            return np.where(self._inside_eq(ye, ze), s * x, np.nan)

    # -- implicit form F = x - f(y, z) (F_mm(p) = F(p / scale))

    def F(self, points) -> np.ndarray:
        x, y, z = split_points(points)
        s = self.scale
        return x / s - self._f(y=y / s, z=z / s)

    def grad(self, points) -> np.ndarray:
        x, y, z = split_points(points)
        s = self.scale
        return nan_safe(self._grad_eq, x / s, y / s, z / s) / s

    def _grad_eq(self, x, y, z):
        fy, fz = (d(y=y, z=z) for d in self._df)
        return np.stack(np.broadcast_arrays(np.ones_like(x), -fy, -fz), axis=-1)

    @functools.cached_property
    def _d2f(self):
        fy, fz = self._df
        return fy.diff("y"), fy.diff("z"), fz.diff("z")

    def hessian(self, points) -> np.ndarray:
        x, y, z = split_points(points)
        s = self.scale
        return nan_safe(self._hessian_eq, x / s, y / s, z / s) / s**2

    def _hessian_eq(self, x, y, z):
        fyy, fyz, fzz = np.broadcast_arrays(x, *(d(y=y, z=z) for d in self._d2f))[1:]
        H = np.zeros(fyy.shape + (3, 3))
        H[..., 1, 1], H[..., 1, 2], H[..., 2, 1], H[..., 2, 2] = -fyy, -fyz, -fyz, -fzz
        return H

    def scalar_derivatives(self):
        """A function (x, y, z) mm -> (gradient (3,), Hessian (xx, xy, xz, yy,
        yz, zz)) of F_mm = (x - f) / scale in floats (see ImplicitSurface)."""
        s = self.scale
        s2 = s**2  # divided, not multiplied by 1/s: the vectorized forms' rounding
        fy, fz = (d.scalar for d in self._df)
        fyy, fyz, fzz = (d.scalar for d in self._d2f)

        def derivatives(x: float, y: float, z: float):  # noqa: ARG001 - the implicit form F(x, y, z)
            p = (y / s, z / s)
            return ([1.0 / s, -fy(p) / s, -fz(p) / s],
                    [0.0, 0.0, 0.0, -fyy(p) / s2, -fyz(p) / s2, -fzz(p) / s2])

        return derivatives

    def spec(self) -> dict:
        out = {
            "kind": self.kind,
            "f": self.f_text,
            "y_range": list(self.y_range_spec),
            "z_range": list(self.z_range_spec),
        }
        if not self.clip_to_platform:
            out["clip_to_platform"] = False
        out.update(self._common_spec())
        return out
