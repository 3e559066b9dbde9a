"""The central discretization strategy (paper Sec. 2.1): its design variables.

n identical ribbons, each a full diameter of D from L through the centre O to
R; ribbon 0 runs from L = rim_point(phi0 + pi) to R = rim_point(phi0). Its
projection passes through L, A1..Ak, O, -Ak..-A1, R, where -A is A reflected
through O (B = -A of the paper), so A1 lies on the L side. The design space of
each A is therefore a half disc: A and -A give different ribbons.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field

import numpy as np

from studio.design.errors import DesignError
from studio.design.material import Material
from studio.design.surfaces import rim_point

#: normalised width bounds (Sec. 2.5.1)
WIDTH_MIN, WIDTH_MAX = 0.05, 1.0

_RULE = re.compile(r"^\s*Ls\s*/\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*$")


def _number(value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise DesignError(f"{what} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise DesignError(f"{what} must be finite, got {value!r}")
    return v


@dataclass(frozen=True)
class CentralDesign:
    """Design variables of the central strategy (mm, rad, MPa).

    ``surface`` is a preset name or a surface spec (dict). ``points`` are the
    sample points A1..Ak of the L half as (y, z), mm; None means one point half
    way from O to L (a straight ribbon on a surface of revolution).
    ``thickness`` is a rule "Ls/<divisor>" or a fixed value in mm. ``widths``
    (w1, w2) in [0.05, 1] scale the width by a spline through
    (w1, w2, 1, w2, w1) at S = 0, Ls/4, Ls/2, 3Ls/4, Ls (eq. 16); None keeps
    the full width of eq. 8. ``elements`` is the mesh of one ribbon: every
    array is sampled at its ``elements + 1`` nodes. ``release`` is how the
    bonding sites move when the substrate is released: "radial" (an
    equal-biaxial prestrain, the default) or "frame" (the precursor turned so
    the wedges impose the whole end frame; see studio.design.loads).
    """

    surface: str | dict = "hemisphere"
    n_ribbons: int = 8
    points: tuple[tuple[float, float], ...] | None = None
    phi0: float = math.pi / 2
    central_fraction: float = 0.05
    thickness: str | float = "Ls/900"
    widths: tuple[float, float] | None = None
    material: Material = field(default_factory=Material)
    elements: int = 60
    release: str = "radial"

    def __post_init__(self) -> None:
        if not isinstance(self.surface, (str, dict)) or not self.surface:
            raise DesignError(
                f"surface must be a preset name or a spec object, got {self.surface!r}"
            )
        if isinstance(self.n_ribbons, bool) or not isinstance(self.n_ribbons, int):
            raise DesignError(f"n_ribbons must be an integer, got {self.n_ribbons!r}")
        if not 1 <= self.n_ribbons <= 64:
            raise DesignError(f"n_ribbons must lie in 1..64, got {self.n_ribbons}")
        if isinstance(self.elements, bool) or not isinstance(self.elements, int):
            raise DesignError(f"elements must be an integer, got {self.elements!r}")
        if not 4 <= self.elements <= 2000:
            raise DesignError(f"elements must lie in 4..2000, got {self.elements}")
        if self.points is not None:
            try:
                pts = tuple(
                    (_number(p[0], "a sample point's y"), _number(p[1], "a sample point's z"))
                    for p in self.points
                    if len(p) == 2
                )
            except TypeError as exc:
                raise DesignError(f"points must be (y, z) pairs, got {self.points!r}") from exc
            if len(pts) != len(self.points) or not pts:
                raise DesignError(f"points must be one or more (y, z) pairs, got {self.points!r}")
            object.__setattr__(self, "points", pts)
        object.__setattr__(self, "phi0", _number(self.phi0, "phi0"))
        a = _number(self.central_fraction, "central_fraction")
        if not 0.0 <= a < 0.5:
            raise DesignError(f"central_fraction must lie in [0, 0.5), got {a}")
        object.__setattr__(self, "central_fraction", a)
        thickness_of(self.thickness, 1.0)  # validates the rule
        if self.widths is not None:
            try:
                w = tuple(_number(v, "a width variable") for v in self.widths)
            except TypeError as exc:
                raise DesignError(f"widths must be (w1, w2), got {self.widths!r}") from exc
            if len(w) != 2 or not all(WIDTH_MIN <= v <= WIDTH_MAX for v in w):
                raise DesignError(f"widths must be (w1, w2) in [0.05, 1], got {self.widths!r}")
            object.__setattr__(self, "widths", w)
        if self.release not in ("radial", "frame"):
            raise DesignError(f"release must be 'radial' or 'frame', got {self.release!r}")
        if not isinstance(self.material, Material):
            raise DesignError(f"material must be a Material, got {self.material!r}")

    def __hash__(self) -> int:
        surface = self.surface if isinstance(self.surface, str) else json.dumps(
            self.surface, sort_keys=True
        )
        return hash((surface, self.n_ribbons, self.points, self.phi0, self.central_fraction,
                     self.thickness, self.widths, self.material, self.elements, self.release))

    def variables(self) -> dict:
        """The strategy's variables as plain JSON data."""
        return {
            "name": "central",
            "n_ribbons": self.n_ribbons,
            "points": None if self.points is None else [list(p) for p in self.points],
            "phi0": self.phi0,
            "central_fraction": self.central_fraction,
            "thickness": self.thickness,
            "widths": None if self.widths is None else list(self.widths),
            "release": self.release,
        }


def thickness_of(rule: str | float, Ls: float) -> float:
    """Ribbon thickness in mm from a rule "Ls/<divisor>" or a fixed value (mm)."""
    if isinstance(rule, str):
        m = _RULE.match(rule)
        if not m or float(m.group(1)) <= 0.0:
            raise DesignError(f"thickness must be 'Ls/<number>' or a value in mm, got {rule!r}")
        return Ls / float(m.group(1))
    t = _number(rule, "thickness")
    if t <= 0.0:
        raise DesignError(f"thickness must be positive (mm), got {rule!r}")
    return t


def half_points(design: CentralDesign, surface) -> np.ndarray:
    """The sample points A1..Ak of the L half (k, 2), mm (resolving the default)."""
    if design.points is not None:
        return np.asarray(design.points, dtype=float)
    center = np.asarray(surface.domain.center, dtype=float)
    L = rim_point(surface, design.phi0 + math.pi)
    return (0.5 * (center + L))[None, :]


def sample_sequence(design: CentralDesign, surface) -> np.ndarray:
    """Projection points L, A1..Ak, O, -Ak..-A1, R of ribbon 0 (2k + 3, 2), mm."""
    center = np.asarray(surface.domain.center, dtype=float)
    L = rim_point(surface, design.phi0 + math.pi)
    R = rim_point(surface, design.phi0)
    A = half_points(design, surface)
    return np.vstack([L, A, center, (2.0 * center - A)[::-1], R])
