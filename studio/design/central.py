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
from typing import ClassVar

import numpy as np

from studio.design.errors import DesignError
from studio.design.limits import (
    DIVISOR,
    ELEMENTS,
    MAX_POINTS,
    MAX_RIBBON_ELEMENTS,
    N_RIBBONS,
    PHI0,
    THICKNESS_MM,
    finite_number,
    in_range,
)
from studio.design.material import Material
from studio.design.surfaces import rim_point
from studio.geometry.errors import shown

#: normalised width bounds (Sec. 2.5.1)
WIDTH_MIN, WIDTH_MAX = 0.05, 1.0
#: control values k of a width profile, and the minimum width's range (mm)
PROFILE_CONTROLS = (2, 16)
MIN_WIDTH_MM = (1e-3, 10.0)
#: the default minimum manufacturable width (mm)
DEFAULT_MIN_WIDTH = 0.5

_RULE = re.compile(r"^\s*Ls\s*/\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*$")


def _number(value, what: str) -> float:
    return finite_number(value, what)


@dataclass(frozen=True)
class CentralDesign:
    """Design variables of the central strategy (mm, rad, MPa).

    ``surface`` is a preset name or a surface spec (dict). ``points`` are the
    sample points A1..Ak of the L half as (y, z), mm; None means one point half
    way from O to L (a straight ribbon on a surface of revolution).
    ``thickness`` is a rule "Ls/<divisor>" or a fixed value in mm. ``widths``
    (w1, w2) in [0.05, 1] scale the width by a spline through
    (w1, w2, 1, w2, w1) at S = 0, Ls/4, Ls/2, 3Ls/4, Ls (eq. 16); None keeps
    the full width of eq. 8. ``width_profile`` (k = 2..16 values in (0, 1],
    instead of ``widths``) scales it by a PCHIP through them at evenly spaced
    |S - Ls/2| / (Ls/2) from the joint (first) to the bonded end (last);
    the cut width is then never below ``min_width`` (mm, clipped: see
    studio.design.width.profiled_width). ``elements`` is the mesh of one ribbon: every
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
    width_profile: tuple[float, ...] | None = None
    min_width: float = DEFAULT_MIN_WIDTH

    #: the strategy that builds this design (studio.design.strategy)
    strategy: ClassVar[str] = "central"

    def __post_init__(self) -> None:
        if not isinstance(self.surface, (str, dict)) or not self.surface:
            raise DesignError(
                f"surface must be a preset name or a spec object, got {shown(self.surface)}"
            )
        if isinstance(self.n_ribbons, bool) or not isinstance(self.n_ribbons, int):
            raise DesignError(f"n_ribbons must be an integer, got {self.n_ribbons!r}")
        if not N_RIBBONS[0] <= self.n_ribbons <= N_RIBBONS[1]:
            raise DesignError(
                f"n_ribbons must lie in {N_RIBBONS[0]}..{N_RIBBONS[1]}, got {self.n_ribbons}"
            )
        if isinstance(self.elements, bool) or not isinstance(self.elements, int):
            raise DesignError(f"elements must be an integer, got {self.elements!r}")
        if not ELEMENTS[0] <= self.elements <= ELEMENTS[1]:
            raise DesignError(
                f"elements must lie in {ELEMENTS[0]}..{ELEMENTS[1]} (a solve at the maximum "
                f"takes ~10 s), got {self.elements}"
            )
        if self.n_ribbons * self.elements > MAX_RIBBON_ELEMENTS:
            raise DesignError(
                f"n_ribbons x elements must be at most {MAX_RIBBON_ELEMENTS} (the documents "
                f"stay under the 16 MiB the studio reads back), got {self.n_ribbons} x "
                f"{self.elements} = {self.n_ribbons * self.elements}"
            )
        if self.points is not None:
            try:
                if len(self.points) > MAX_POINTS:
                    raise DesignError(
                        f"points: at most {MAX_POINTS} sample points, got {len(self.points)}"
                    )
                pts = tuple(
                    (_number(p[0], "a sample point's y"), _number(p[1], "a sample point's z"))
                    for p in self.points
                    if len(p) == 2
                )
            except TypeError as exc:
                raise DesignError(f"points must be (y, z) pairs, got {shown(self.points)}") from exc
            if len(pts) != len(self.points) or not pts:
                raise DesignError(
                    f"points must be one or more (y, z) pairs, got {shown(self.points)}"
                )
            object.__setattr__(self, "points", pts)
        check_layout_fields(self)
        if self.widths is not None:
            try:
                w = tuple(_number(v, "a width variable") for v in self.widths)
            except TypeError as exc:
                raise DesignError(f"widths must be (w1, w2), got {shown(self.widths)}") from exc
            if len(w) != 2 or not all(WIDTH_MIN <= v <= WIDTH_MAX for v in w):
                raise DesignError(f"widths must be (w1, w2) in [0.05, 1], got {shown(self.widths)}")
            object.__setattr__(self, "widths", w)
        check_profile_fields(self)
        check_release(self)
        if not isinstance(self.material, Material):
            raise DesignError(f"material must be a Material, got {shown(self.material)}")

    def __hash__(self) -> int:
        surface = self.surface if isinstance(self.surface, str) else json.dumps(
            self.surface, sort_keys=True
        )
        return hash((surface, self.n_ribbons, self.points, self.phi0, self.central_fraction,
                     self.thickness, self.widths, self.material, self.elements, self.release,
                     self.width_profile, self.min_width))

    def variables(self) -> dict:
        """The strategy's variables as plain JSON data."""
        out = {
            "name": "central",
            "n_ribbons": self.n_ribbons,
            "points": None if self.points is None else [list(p) for p in self.points],
            "phi0": self.phi0,
            "central_fraction": self.central_fraction,
            "thickness": self.thickness,
            "widths": None if self.widths is None else list(self.widths),
            "release": self.release,
        }
        # written only when a profile is set, so the other files stay what
        # older studios read
        if self.width_profile is not None:
            out["width_profile"] = list(self.width_profile)
        if self.width_profile is not None or self.min_width != DEFAULT_MIN_WIDTH:
            out["min_width"] = self.min_width
        return out


def check_layout_fields(design) -> None:
    """Check and normalise the fields every strategy's design shares: phi0
    (rad), central_fraction and the thickness rule (DesignError naming one)."""
    phi0 = finite_number(design.phi0, "phi0")
    object.__setattr__(design, "phi0", in_range(phi0, PHI0, "phi0", "rad (-2 pi to 2 pi)"))
    a = finite_number(design.central_fraction, "central_fraction")
    if not 0.0 <= a < 0.5:
        raise DesignError(f"central_fraction must lie in [0, 0.5), got {a}")
    object.__setattr__(design, "central_fraction", a)
    thickness_of(design.thickness, 1.0)  # validates the rule


def check_profile_fields(design) -> None:
    """Check and normalise width_profile (k values in (0, 1]) and min_width
    (mm); DesignError naming the field."""
    m = finite_number(design.min_width, "min_width")
    object.__setattr__(design, "min_width", in_range(m, MIN_WIDTH_MM, "min_width", "mm"))
    if design.width_profile is None:
        return
    if design.widths is not None:
        raise DesignError(
            "width_profile and widths are exclusive: give the k control values of "
            "width_profile or the two width variables (w1, w2) of widths, not both"
        )
    try:
        values = tuple(finite_number(v, "a width_profile value") for v in design.width_profile)
    except TypeError as exc:
        raise DesignError(
            f"width_profile must be a list of numbers, got {shown(design.width_profile)}"
        ) from exc
    lo, hi = PROFILE_CONTROLS
    if not lo <= len(values) <= hi:
        raise DesignError(f"width_profile must have {lo}..{hi} control values, got {len(values)}")
    bad = [v for v in values if not 0.0 < v <= WIDTH_MAX]
    if bad:
        raise DesignError(
            f"width_profile values must lie in (0, 1] (w-bar: 1 is eq. 8's full width), "
            f"got {bad[0]:g}"
        )
    object.__setattr__(design, "width_profile", values)


def check_release(design) -> None:
    """Refuse a release other than "radial" or "frame" (studio.design.loads)."""
    if design.release not in ("radial", "frame"):
        raise DesignError(f"release must be 'radial' or 'frame', got {shown(design.release)}")


def thickness_of(rule: str | float, Ls: float) -> float:
    """Ribbon thickness in mm from a rule "Ls/<divisor>" or a fixed value (mm)."""
    if isinstance(rule, str):
        m = _RULE.match(rule)
        if not m or float(m.group(1)) <= 0.0:
            raise DesignError(
                f"thickness must be 'Ls/<number>' or a value in mm, got {shown(rule)}"
            )
        divisor = float(m.group(1))
        if not DIVISOR[0] <= divisor <= DIVISOR[1]:
            raise DesignError(
                f"thickness Ls/{m.group(1)}: the divisor must lie in "
                f"[{DIVISOR[0]:g}, {DIVISOR[1]:g}] (a slender ribbon the solver resolves)"
            )
        return Ls / divisor
    t = _number(rule, "thickness")
    if t <= 0.0:
        raise DesignError(f"thickness must be positive (mm), got {shown(rule)}")
    return in_range(t, THICKNESS_MM, "thickness", "mm")


def slenderness_problem(thickness: float, Ls: float) -> str | None:
    """Why a thickness (mm) is not a slender ribbon of length Ls (mm) that can
    be made (0.1 um to 10 mm, also when a rule Ls/d gave it), or None."""
    lo, hi = THICKNESS_MM
    if not lo <= thickness <= hi:
        return (
            f"thickness {thickness:.4g} mm (of a ribbon of length Ls = {Ls:.4g} mm) must lie in "
            f"[{lo:g}, {hi:g}] mm: scale the surface or give another thickness"
        )
    ratio = Ls / thickness
    if DIVISOR[0] <= ratio <= DIVISOR[1]:
        return None
    return (
        f"thickness {thickness:g} mm is Ls/{ratio:.4g} of the ribbon's length Ls = {Ls:.4g} mm: "
        f"it must lie between Ls/{DIVISOR[1]:g} and Ls/{DIVISOR[0]:g}"
    )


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
