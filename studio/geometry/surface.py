"""What a target surface offers the ribbon model.

Every surface here is a sheet over (part of) the assembly platform, the YZ
plane: the designer's surface seen from +X. Concrete forms (implicit F = 0 with
a side condition, explicit x = f(y, z), parametric, revolution of a drawn
generatrix) live in their own modules and all answer these queries.

Normal convention (paper eq. 3): e1 = -grad F / |grad F| for the implicit
form F(x, y, z) = 0 written so that F < 0 inside the body bounded by the
surface and the platform; for the hemisphere e1 = -(x, y, z)/r (pointing to
the centre, -X at the apex). Explicit surfaces use F = x - f(y, z); parametric
and revolution surfaces orient their normal the same way (e1 . X <= 0 where
the surface is a graph over YZ, continuous elsewhere).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from studio.geometry.errors import StudioInputError


class SurfaceError(StudioInputError, ValueError):
    """The surface cannot answer a query (outside D, not a graph, no rim...)."""


@dataclass(frozen=True)
class Domain:
    """The projection domain D of a surface on the YZ plane, with boundary D-bar.

    ``boundary`` is a closed counter-clockwise polyline (M, 2) of (y, z) in mm
    (first point not repeated), fine enough for drawing and clamping; exact
    queries (``rim_point``) are answered by the surface itself.
    """

    boundary: np.ndarray  # (M, 2)
    center: np.ndarray  # (2,) the point O of central strategies, mm

    def contains(self, y, z) -> np.ndarray:
        """True where (y, z) lies inside the boundary polyline (even-odd rule).

        Exact membership is the surface's ``lift`` being finite; this polygon
        test is for drawing and clamping handles.
        """
        y, z = np.broadcast_arrays(np.asarray(y, dtype=float), np.asarray(z, dtype=float))
        by, bz = self.boundary[:, 0], self.boundary[:, 1]
        ny, nz = np.roll(by, -1), np.roll(bz, -1)
        zz = z.reshape(-1, 1)
        # the crossing abscissa only for the few edges that straddle each
        # point's z (the same arithmetic, element by element)
        row, edge = np.nonzero((bz > zz) != (nz > zz))
        yy, zr = y.reshape(-1)[row], zz[row, 0]
        # points of 1e308 mm overflow here: their inf still compares as 'outside'
        with np.errstate(all="ignore"):
            y_cross = by[edge] + (zr - bz[edge]) * (ny[edge] - by[edge]) / (nz[edge] - bz[edge])
        hits = np.bincount(row[yy < y_cross], minlength=zz.shape[0])
        return (hits % 2 == 1).reshape(y.shape)

    def nearest_boundary_point(self, y, z) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Nearest point of the boundary polyline to each (y, z): (py, pz, distance)."""
        y, z = np.broadcast_arrays(np.asarray(y, dtype=float), np.asarray(z, dtype=float))
        a = self.boundary
        b = np.roll(a, -1, axis=0)
        ab = b - a  # (M, 2)
        len2 = np.einsum("ij,ij->i", ab, ab)
        py, pz = y[..., None], z[..., None]
        with np.errstate(all="ignore"):
            t = ((py - a[:, 0]) * ab[:, 0] + (pz - a[:, 1]) * ab[:, 1]) / len2
        t = np.clip(np.nan_to_num(t), 0.0, 1.0)
        qy = a[:, 0] + t * ab[:, 0]
        qz = a[:, 1] + t * ab[:, 1]
        d2 = (qy - py) ** 2 + (qz - pz) ** 2
        k = np.argmin(d2, axis=-1)[..., None]
        take = lambda arr: np.take_along_axis(arr, k, axis=-1)[..., 0]  # noqa: E731
        return take(qy), take(qz), np.sqrt(take(d2))

    def distance_to_boundary(self, y, z) -> np.ndarray:
        """Signed distance (mm) from (y, z) to the boundary polyline: positive
        inside D, negative outside."""
        _, _, dist = self.nearest_boundary_point(y, z)
        return np.where(self.contains(y, z), dist, -dist)

    def clamp(self, y, z) -> tuple[np.ndarray, np.ndarray]:
        """The nearest point of D to (y, z): the point itself when inside,
        else the nearest point of the boundary polyline (for dragging handles)."""
        y, z = np.broadcast_arrays(np.asarray(y, dtype=float), np.asarray(z, dtype=float))
        qy, qz, _ = self.nearest_boundary_point(y, z)
        inside = self.contains(y, z)
        return np.where(inside, y, qy), np.where(inside, z, qz)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(y_min, y_max, z_min, z_max) of the boundary polyline, mm."""
        lo = self.boundary.min(axis=0)
        hi = self.boundary.max(axis=0)
        return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])

    @property
    def area(self) -> float:
        """Signed area of the boundary polyline (positive: counter-clockwise), mm^2."""
        y, z = self.boundary[:, 0], self.boundary[:, 1]
        return 0.5 * float(np.sum(y * np.roll(z, -1) - np.roll(y, -1) * z))


class Surface(ABC):
    """A target surface in mm."""

    name: str = "surface"

    @property
    @abstractmethod
    def domain(self) -> Domain:
        """Projection domain D on the YZ plane."""

    @abstractmethod
    def lift(self, y, z) -> np.ndarray:
        """X of the surface above (y, z), mm; NaN where (y, z) is outside D."""

    @abstractmethod
    def normal(self, points: np.ndarray) -> np.ndarray:
        """Unit normal e1 (eq. 3 convention above) at surface points (N, 3) -> (N, 3)."""

    @abstractmethod
    def rim_point(self, angle: float) -> np.ndarray:
        """Where the ray from D's centre at ``angle`` (rad, from +Y towards +Z)
        leaves D: the point (y, z) on D-bar, mm."""

    def points(self, y, z) -> np.ndarray:
        """Surface points (N, 3) above (y, z)."""
        y = np.atleast_1d(np.asarray(y, dtype=float))
        z = np.atleast_1d(np.asarray(z, dtype=float))
        return np.column_stack([self.lift(y, z), y, z])

    # ------------------------------------------------------------------
    # Conveniences built on the queries above; concrete surfaces override
    # them where they can do better (vectorized or exact).

    def rim_points(self, angles) -> np.ndarray:
        """``rim_point`` for many angles: (M,) -> (M, 2)."""
        angles = np.atleast_1d(np.asarray(angles, dtype=float))
        return np.array([self.rim_point(a) for a in angles]).reshape(len(angles), 2)

    def grid(self, n: int = 48) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A mesh of the surface for drawing: (X, Y, Z) arrays of shape
        (n, 2n + 1), rows from the centre O to the rim, columns around the
        angle (the last column repeats the first). Assumes D star-shaped
        about O, as the central strategies do."""
        n = max(int(n), 2)
        angles = np.linspace(0.0, 2.0 * np.pi, 2 * n + 1)
        rim = self.rim_points(angles[:-1])
        rim = np.vstack([rim, rim[:1]])
        c = self.domain.center
        s = np.linspace(0.0, 1.0, n)[:, None]
        Y = c[0] + s * (rim[None, :, 0] - c[0])
        Z = c[1] + s * (rim[None, :, 1] - c[1])
        return np.asarray(self.lift(Y, Z), dtype=float), Y, Z

    def spec(self) -> dict:
        """A JSON-serialisable description that ``surface_from_spec`` rebuilds."""
        raise NotImplementedError(f"{type(self).__name__} has no spec")

    def size(self) -> float:
        """A length scale of the surface, mm: the larger of the largest rim
        distance from O and the height."""
        b = self.domain.boundary - self.domain.center
        X, _, _ = self.grid(16)
        return float(max(np.max(np.hypot(b[:, 0], b[:, 1])), np.nanmax(np.abs(X))))

    def _rotation_defect(self, turns: np.ndarray, tol: float) -> np.ndarray:
        """For each rotation angle in ``turns``: True where the surface looks
        invariant under that rotation about the X axis through O."""
        turns = np.atleast_1d(np.asarray(turns, dtype=float))
        base = 0.3217 + np.array([0.0, 2.1, 4.4])  # arbitrary, not symmetric angles
        c = self.domain.center
        size = self.size()
        ang = (base[None, :] + turns[:, None]).ravel()
        rim0 = self.rim_points(base) - c  # (K, 2)
        rim1 = self.rim_points(ang).reshape(len(turns), len(base), 2) - c
        d0 = np.hypot(rim0[:, 0], rim0[:, 1])
        d1 = np.hypot(rim1[..., 0], rim1[..., 1])
        ok = np.all(np.abs(d1 - d0[None, :]) <= tol * size, axis=1)
        s = np.array([0.35, 0.7])
        p0 = s[:, None, None] * rim0[None, :, :]  # (S, K, 2)
        x0 = self.lift(c[0] + p0[..., 0], c[1] + p0[..., 1])
        cs, sn = np.cos(turns)[:, None, None], np.sin(turns)[:, None, None]
        py = cs * p0[None, ..., 0] - sn * p0[None, ..., 1]  # (T, S, K)
        pz = sn * p0[None, ..., 0] + cs * p0[None, ..., 1]
        x1 = self.lift(c[0] + py, c[1] + pz)
        with np.errstate(invalid="ignore"):
            good = np.all(np.abs(x1 - x0[None]) <= tol * size, axis=(1, 2))
        return ok & good

    def is_revolution(self, tol: float = 1e-9) -> bool:
        """True if the surface is (numerically) a surface of revolution about
        the X axis through D's centre, to ``tol`` relative to its size."""
        turns = np.linspace(0.0, 2.0 * np.pi, 13)[1:-1] + 0.01
        return bool(np.all(self._rotation_defect(turns, tol)))

    def rotational_symmetry_order(self, tol: float = 1e-9, max_order: int = 64) -> int:
        """The largest n <= max_order such that rotating by 2 pi / n about the
        X axis through O leaves the surface unchanged (1: no symmetry; a
        surface of revolution answers max_order). A central strategy with n
        ribbons (2n arms) needs an order divisible by 2n."""
        orders = np.arange(max_order, 1, -1)
        ok = self._rotation_defect(2.0 * np.pi / orders, tol)
        good = orders[ok]
        return int(good[0]) if len(good) else 1
