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


class SurfaceError(ValueError):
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
        y = np.asarray(y, dtype=float)
        z = np.asarray(z, dtype=float)
        by, bz = self.boundary[:, 0], self.boundary[:, 1]
        ny, nz = np.roll(by, -1), np.roll(bz, -1)
        yy, zz = y[..., None], z[..., None]
        straddle = (bz > zz) != (nz > zz)
        with np.errstate(divide="ignore", invalid="ignore"):
            y_cross = by + (zz - bz) * (ny - by) / (nz - bz)
        return np.count_nonzero(straddle & (yy < y_cross), axis=-1) % 2 == 1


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
