"""Material and mesh settings shared by every ribbon of a design."""

from __future__ import annotations

from dataclasses import dataclass

from studio.design.errors import DesignError


@dataclass(frozen=True)
class Material:
    """Linear elastic ribbon material; polyimide by default (E in MPa)."""

    E: float = 2500.0
    nu: float = 0.34

    def __post_init__(self) -> None:
        if not (float(self.E) > 0.0):
            raise DesignError(f"material.E must be positive (MPa), got {self.E!r}")
        if not (-1.0 < float(self.nu) < 0.5):
            raise DesignError(f"material.nu must lie in (-1, 0.5), got {self.nu!r}")
