"""Fixtures: a small analytic hemisphere implementing the geometry contract."""

from __future__ import annotations

import numpy as np
import pytest

from studio.geometry.surface import Domain, Surface


class SphereSurface(Surface):
    """x^2 + y^2 + z^2 = r^2, x >= 0 (paper eq. 1); normal -(x, y, z)/|.|."""

    name = "test-sphere"

    def __init__(self, r: float = 25.0):
        self.r = float(r)
        a = np.linspace(0.0, 2.0 * np.pi, 720, endpoint=False)
        self._domain = Domain(
            boundary=self.r * np.column_stack([np.cos(a), np.sin(a)]), center=np.zeros(2)
        )

    @property
    def domain(self) -> Domain:
        return self._domain

    def lift(self, y, z):
        y = np.asarray(y, dtype=float)
        z = np.asarray(z, dtype=float)
        q = self.r**2 - y**2 - z**2
        with np.errstate(invalid="ignore"):
            return np.where(q >= -1e-12 * self.r**2, np.sqrt(np.maximum(q, 0.0)), np.nan)

    def normal(self, points):
        p = np.asarray(points, dtype=float)
        return -p / np.linalg.norm(p, axis=-1, keepdims=True)

    def rim_point(self, angle: float):
        return self.r * np.array([np.cos(angle), np.sin(angle)])

    def is_revolution(self) -> bool:
        return True


@pytest.fixture(scope="session")
def sphere() -> SphereSurface:
    return SphereSurface(25.0)
