"""Material and mesh settings shared by every ribbon of a design."""

from __future__ import annotations

from dataclasses import dataclass

from studio.design.errors import DesignError
from studio.design.limits import ELASTIC_STRAIN, ELASTIC_STRAIN_RANGE, YOUNG_MPA, finite_number


@dataclass(frozen=True)
class Material:
    """Linear elastic ribbon material; polyimide by default (E in MPa).

    ``elastic_strain`` is the fibre strain (dimensionless) up to which the
    material stays elastic: polyimide yields near 3 %. A solve whose largest
    strain passes it is flagged, since the linear elastic model no longer
    describes the ribbon (and the ribbon would keep a set once released).
    """

    E: float = 2500.0
    nu: float = 0.34
    elastic_strain: float = ELASTIC_STRAIN

    def __post_init__(self) -> None:
        E = finite_number(self.E, "material.E")
        if not E > 0.0:
            raise DesignError(f"material.E must be positive (MPa), got {self.E!r}")
        if not YOUNG_MPA[0] <= E <= YOUNG_MPA[1]:
            raise DesignError(
                f"material.E must lie in [{YOUNG_MPA[0]:g}, {YOUNG_MPA[1]:g}] MPa, got {E:g}"
            )
        nu = finite_number(self.nu, "material.nu")
        if not (-1.0 < nu < 0.5):
            raise DesignError(f"material.nu must lie in (-1, 0.5), got {self.nu!r}")
        eps = finite_number(self.elastic_strain, "material.elastic_strain")
        lo, hi = ELASTIC_STRAIN_RANGE
        if not lo <= eps <= hi:
            raise DesignError(
                f"material.elastic_strain must lie in [{lo:g}, {hi:g}] (a strain, not %), "
                f"got {eps:g}"
            )
