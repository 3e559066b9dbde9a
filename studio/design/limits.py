"""Bounds on the design's fields (docs/limits.md says why each is what it is).

Every bound keeps a design's work within seconds and its numbers within what
the beam model and a laser cutter mean: a value outside is refused by the
field's name and the range, never carried into a solve.
"""

from __future__ import annotations

import math

from studio.design.errors import DesignError

#: ribbons of a central design (a full diameter each)
N_RIBBONS = (1, 64)
#: elements per ribbon: a hemisphere solve took 3.3/3.6/6.0/11.7 s at
#: 60/120/240/480 elements and did not finish in 300 s at 1000 (2 shared cores)
ELEMENTS = (4, 480)
#: ribbons x elements of one design: its design and solve documents grow with
#: the product (64 x 480 wrote 77 and 86 MB, 7 and 11 s, 0.75 GB); 4800
#: keeps them near 12 and 13.5 MB, under the 16 MiB the studio reads back
MAX_RIBBON_ELEMENTS = 4800
#: sample points A1..Ak of the L half: a design took 0.25 s at 4 points,
#: 0.8 s at 16 and 3.5 s at 32 (the centroid integration grows with k)
MAX_POINTS = 16
#: thickness rule Ls/<divisor>: thicker than Ls/20 is no longer a slender
#: beam; thinner than Ls/1e5 makes the bending stiffness ~1e-15 of the axial
#: one, below what the solver's residual resolves
DIVISOR = (20.0, 1e5)
#: a fixed thickness, mm (0.1 um to 10 mm); the slenderness is checked too
THICKNESS_MM = (1e-4, 10.0)
#: Young's modulus, MPa (a soft gel to above diamond)
YOUNG_MPA = (1e-3, 1e7)
#: phi0, rad: an angle, refused rather than reduced so the file keeps the
#: value the designer wrote; past ~1e16 rad phi0 + pi == phi0 in floating
#: point and L and R coincide
PHI0 = (-2.0 * math.pi, 2.0 * math.pi)
#: fibre strain beyond which polyimide leaves its elastic range (yield ~3 %);
#: a material setting, reported as a warning (the optimizer still ranks such designs)
ELASTIC_STRAIN = 0.03
#: the elastic-limit strain a material may be given
ELASTIC_STRAIN_RANGE = (1e-4, 1.0)


def in_range(value: float, bounds: tuple[float, float], what: str, unit: str = "") -> float:
    """``value`` if lo <= value <= hi, else DesignError naming ``what`` and the range."""
    lo, hi = bounds
    if not lo <= value <= hi:
        u = f" {unit}" if unit else ""
        raise DesignError(f"{what} must lie in [{lo:g}, {hi:g}]{u}, got {value:g}")
    return value


def finite_number(value, what: str) -> float:
    """A finite float from an int or float (bool refused); DesignError otherwise.

    Huge integers (a JSON 1 followed by 400 zeros) are refused here, not by an
    OverflowError inside float()."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise DesignError(f"{what} must be a number, got {value!r}"[:200])
    try:
        v = float(value)
    except OverflowError:
        digits = int(value.bit_length() * math.log10(2)) + 1
        raise DesignError(
            f"{what} must be a finite number, got an integer of about {digits} digits"
        ) from None
    if not math.isfinite(v):
        raise DesignError(f"{what} must be finite, got {value!r}")
    return v
