"""The general caged strategy (paper Sec. 2.5.2, Box I and Box II): its design.

n ribbons (default 8) run through the central joint O, each a full diameter
of D from end A to end D. Ribbon i is bounded by its own two cutting lines,
each interpolated through the sample points (A, B, O, C, D) of eq. 19: A and
D lie on the boundary of D (each has one degree of freedom, its ray angle
from O), B and C inside. The centroid is the mean of the two cutting lines,
the width their distance (eq. 20).

The default layout is straight: ribbon i's axis is at phi0 + i pi / n, its
cutting lines are the rays at +-0.9 pi / (2n) about it (90 % of the sector
eq. 8's widths tile for the central strategy), B and C half way to the rim.

Symmetry: the mirrors "y" (y -> 2 y_O - y) and "z" (z -> 2 z_O - z) that
map the surface onto itself (detected, or set in ``symmetry``) tie sample
points together, so that only one point of each orbit is a variable; for
ribbons along the axes only A1 and B1 remain, as the paper says.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from studio.design.central import WIDTH_MAX, WIDTH_MIN, check_layout_fields, check_release
from studio.design.errors import DesignError
from studio.design.fields import float_array, nested_tuples
from studio.design.limits import (
    ELEMENTS,
    MAX_RIBBON_ELEMENTS,
    N_RIBBONS,
)
from studio.design.material import Material
from studio.design.surfaces import _memo, rim_points
from studio.geometry.errors import shown

#: the sample points of one cutting line besides O, in order along the ribbon
SLOTS = ("A", "B", "C", "D")
#: slots on the boundary of D (their ray angle is the variable)
END_SLOTS = (0, 3)
MIRRORS = ("y", "z")
#: the keys of a caged "strategy" object in a project file
KEYS = ("name", "n_ribbons", "cuts", "phi0", "central_fraction", "thickness", "widths",
        "symmetry", "release", "wedge")
#: the fraction of the rim radius at which the default B and C sit
INNER_FRACTION = 0.5
#: the default cutting lines at +-SPREAD pi/(2n) about each ribbon's axis: a
#: 10 % gap between neighbours (closed by the sandwich layer), so that a
#: small move of a sample point never makes two ribbons overlap, as it would
#: from a tiling whose neighbours share their cutting lines
SPREAD = 0.9


@dataclass(frozen=True)
class CagedDesign:
    """Design variables of the general caged strategy (mm, rad, MPa).

    ``cuts`` (n, 2, 4, 2): for each ribbon its two cutting lines, each the
    (y, z) of A, B, C, D; A and D are moved onto the boundary of D along
    their ray from O. None: the straight default layout. ``widths`` (n, 2):
    each ribbon's (w1, w2) of eq. 16 at its ends and arm middles (None: full
    width of eq. 20). ``symmetry``: the mirrors ("y", "z") whose partners
    move together; None detects them from the surface. ``elements``: beam
    elements of one ribbon (split between its two arms by their lengths).
    ``thickness``: a rule "Ls/<divisor>" (Ls the mean ribbon length) or mm.
    ``release``: "radial" or "frame" (studio.design.loads). ``wedge``: what
    each wedge imposes, "incline" (what a wedge on the substrate builds, the
    default) or "full" (the whole target end frame; to compare the readings).
    """

    surface: str | dict = "ellipsoid"
    n_ribbons: int = 8
    cuts: tuple | None = None
    phi0: float = math.pi / 2
    central_fraction: float = 0.05
    thickness: str | float = "Ls/900"
    widths: tuple | None = None
    symmetry: tuple[str, ...] | None = None
    material: Material = field(default_factory=Material)
    elements: int = 60
    release: str = "radial"
    wedge: str = "incline"

    strategy: ClassVar[str] = "caged"

    def __post_init__(self) -> None:
        if not isinstance(self.surface, (str, dict)) or not self.surface:
            raise DesignError(
                f"surface must be a preset name or a spec object, got {shown(self.surface)}"
            )
        for name, lo_hi in (("n_ribbons", N_RIBBONS), ("elements", ELEMENTS)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int):
                raise DesignError(f"{name} must be an integer, got {v!r}")
            if not lo_hi[0] <= v <= lo_hi[1]:
                raise DesignError(f"{name} must lie in {lo_hi[0]}..{lo_hi[1]}, got {v}")
        if self.n_ribbons < 2:
            raise DesignError("n_ribbons must be at least 2 for a caged framework")
        if self.n_ribbons * self.elements > MAX_RIBBON_ELEMENTS:
            raise DesignError(
                f"n_ribbons x elements must be at most {MAX_RIBBON_ELEMENTS}, got "
                f"{self.n_ribbons} x {self.elements} = {self.n_ribbons * self.elements}"
            )
        n = self.n_ribbons
        if self.cuts is not None:
            arr = float_array(self.cuts, (n, 2, 4, 2), "cuts", "(n_ribbons x 2 lines x 4 points "
                         "of (y, z))")
            object.__setattr__(self, "cuts", nested_tuples(arr))
        if self.widths is not None:
            arr = float_array(self.widths, (n, 2), "widths", "(n_ribbons x (w1, w2))")
            if not np.all((arr >= WIDTH_MIN) & (arr <= WIDTH_MAX)):
                raise DesignError(f"widths must lie in [{WIDTH_MIN}, {WIDTH_MAX}], got "
                                  f"{shown(self.widths)}")
            object.__setattr__(self, "widths", nested_tuples(arr))
        if self.symmetry is not None:
            if isinstance(self.symmetry, str) or not all(m in MIRRORS for m in self.symmetry):
                raise DesignError(f"symmetry must be a list of mirrors from {list(MIRRORS)}, "
                                  f"got {shown(self.symmetry)}")
            object.__setattr__(self, "symmetry", tuple(sorted(set(self.symmetry))))
        check_layout_fields(self)
        check_release(self)
        if self.wedge not in ("incline", "full"):
            raise DesignError(f"wedge must be 'incline' or 'full', got {shown(self.wedge)}")
        if not isinstance(self.material, Material):
            raise DesignError(f"material must be a Material, got {shown(self.material)}")

    def __hash__(self) -> int:
        surface = self.surface if isinstance(self.surface, str) else json.dumps(
            self.surface, sort_keys=True)
        return hash((surface, self.n_ribbons, self.cuts, self.phi0, self.central_fraction,
                     self.thickness, self.widths, self.symmetry, self.material, self.elements,
                     self.release, self.wedge))

    def variables(self) -> dict:
        """The strategy's variables as plain JSON data."""
        return {
            "name": "caged",
            "n_ribbons": self.n_ribbons,
            "cuts": None if self.cuts is None else np.asarray(self.cuts).tolist(),
            "phi0": self.phi0,
            "central_fraction": self.central_fraction,
            "thickness": self.thickness,
            "widths": None if self.widths is None else np.asarray(self.widths).tolist(),
            "symmetry": None if self.symmetry is None else list(self.symmetry),
            "release": self.release,
            "wedge": self.wedge,
        }


# ------------------------------------------------------------------ layout


def ribbon_angles(design: CagedDesign) -> np.ndarray:
    """Axis angle of each ribbon's D end (rad from +Y about O)."""
    return design.phi0 + np.arange(design.n_ribbons) * math.pi / design.n_ribbons


def _layout_angles(design: CagedDesign, spread: float) -> np.ndarray:
    """Ray angles (n, 2, 2) of the ends (A, D) of each cutting line, the lines
    at +-spread pi/(2n) about the ribbon's axis."""
    phi = ribbon_angles(design)
    d = spread * math.pi / (2 * design.n_ribbons)
    out = np.empty((design.n_ribbons, 2, 2))
    for line, sign in enumerate((1.0, -1.0)):
        out[:, line, 0] = phi + math.pi + sign * d  # A
        out[:, line, 1] = phi + sign * d  # D
    return out


def _straight_cuts(design: CagedDesign, surface, spread: float) -> np.ndarray:
    c = np.asarray(surface.domain.center, dtype=float)
    ang = _layout_angles(design, spread)
    rim = rim_points(surface, ang.ravel()).reshape(design.n_ribbons, 2, 2, 2)
    cuts = np.empty((design.n_ribbons, 2, 4, 2))
    cuts[:, :, 0] = rim[:, :, 0]
    cuts[:, :, 3] = rim[:, :, 1]
    cuts[:, :, 1] = c + INNER_FRACTION * (rim[:, :, 0] - c)
    cuts[:, :, 2] = c + INNER_FRACTION * (rim[:, :, 1] - c)
    return cuts


def default_cuts(design: CagedDesign, surface) -> np.ndarray:
    """The straight layout's cutting lines (n, 2, 4, 2), mm."""
    return _straight_cuts(design, surface, SPREAD)


def end_angles(cuts: np.ndarray, center) -> np.ndarray:
    """Ray angles (n, 2, 2) from O of the ends A, D of every cutting line (rad)."""
    d = np.asarray(cuts)[:, :, [0, 3]] - np.asarray(center, dtype=float)
    return np.arctan2(d[..., 1], d[..., 0])


def snap_ends(cuts: np.ndarray, surface) -> np.ndarray:
    """The cuts with A and D moved onto the boundary of D along their rays from O."""
    out = np.array(cuts, dtype=float)
    ang = end_angles(out, surface.domain.center)
    rim = rim_points(surface, ang.ravel()).reshape(ang.shape + (2,))
    out[:, :, 0] = rim[:, :, 0]
    out[:, :, 3] = rim[:, :, 1]
    return out


def cuts_of(design: CagedDesign, surface) -> np.ndarray:
    """The design's cutting lines (n, 2, 4, 2), mm, ends on the boundary of D."""
    if design.cuts is None:
        return default_cuts(design, surface)
    return snap_ends(np.asarray(design.cuts, dtype=float), surface)


# ---------------------------------------------------------------- symmetry


def mirror_points(p, mirror: str, center) -> np.ndarray:
    """Points (..., 2) reflected by ``mirror`` ("y" or "z") through O."""
    out = np.array(p, dtype=float)
    k = 0 if mirror == "y" else 1
    out[..., k] = 2.0 * float(np.asarray(center, dtype=float)[k]) - out[..., k]
    return out


def mirror_angle(a, mirror: str):
    """A ray angle (rad from +Y) under the mirror: "y" -> pi - a, "z" -> -a."""
    return (math.pi - np.asarray(a)) if mirror == "y" else -np.asarray(a)


def detect_mirrors(surface) -> tuple[str, ...]:
    """The mirrors through O ("y", "z") that map the surface onto itself
    (checked on the rim and the height at 65 points), memoised per surface."""
    memo = _memo(surface)
    if "mirrors" not in memo:
        memo["mirrors"] = _detect(surface)
    return memo["mirrors"]


def _detect(surface) -> tuple[str, ...]:
    c = np.asarray(surface.domain.center, dtype=float)
    angles = np.linspace(0.0, 2.0 * math.pi, 13, endpoint=False) + 0.1234
    rim = rim_points(surface, angles) - c
    radius = np.hypot(*rim.T)
    scale = float(radius.max())
    frac = np.array([0.1, 0.3, 0.5, 0.7, 0.9])
    rr = (frac[:, None] * radius[None, :]).ravel()
    aa = np.broadcast_to(angles, (len(frac), len(angles))).ravel()
    pts = c + np.column_stack([rr * np.cos(aa), rr * np.sin(aa)])
    x0 = np.asarray(surface.lift(pts[:, 0], pts[:, 1]), dtype=float)
    ok = np.isfinite(x0)
    height = float(np.max(np.abs(x0[ok]))) if ok.any() else 1.0
    out = []
    for m in MIRRORS:
        rim_m = rim_points(surface, mirror_angle(angles, m)) - c
        if np.max(np.abs(np.hypot(*rim_m.T) - radius)) > 1e-7 * scale:
            continue
        q = mirror_points(pts, m, c)
        x1 = np.asarray(surface.lift(q[:, 0], q[:, 1]), dtype=float)
        if not np.all(np.isfinite(x1) == ok):
            continue
        if np.all(np.abs(x0[ok] - x1[ok]) <= 1e-7 * max(height, scale)):
            out.append(m)
    return tuple(out)


def mirrors_of(design: CagedDesign, surface) -> tuple[str, ...]:
    """The design's mirrors: as set, or detected from the surface."""
    return detect_mirrors(surface) if design.symmetry is None else design.symmetry


def _group(mirrors: tuple[str, ...]) -> list[tuple[str, ...]]:
    out: list[tuple[str, ...]] = [()]
    for m in mirrors:
        out = out + [g + (m,) for g in out]
    return out


def apply_element(g: tuple[str, ...], point, slot: int, center):
    """A sample point (y, z) (an end: its ray angle, rad) under group element g."""
    if slot in END_SLOTS:
        a = point
        for m in g:
            a = mirror_angle(a, m)
        return float(a)
    p = np.asarray(point, dtype=float)
    for m in g:
        p = mirror_points(p, m, center)
    return p


@dataclass(frozen=True)
class Orbit:
    """Sample points tied by symmetry: ``members`` are flat indices
    (ribbon * 8 + line * 4 + slot) with the group element mapping the
    representative (the first member) onto each. ``slot`` is the
    representative's; a mirror may map an A onto a D (and B onto C), never
    an end onto an inner point."""

    slot: int
    members: tuple[tuple[int, tuple[str, ...]], ...]

    @property
    def representative(self) -> int:
        return self.members[0][0]


def orbits(design: CagedDesign, surface) -> tuple[tuple[Orbit, ...], tuple[str, ...]]:
    """The orbits of the sample points under the design's mirrors, and the
    mirrors actually used: a mirror that maps the layout onto another layout
    (the ribbons' axes not symmetric about it) is dropped.

    Memoised per surface on what they depend on (the ribbon count, phi0 and
    the mirrors; not the cutting lines): a drag asks for them at every move,
    and matching the probe layout costs ~6 ms on 8 ribbons."""
    mirrors = mirrors_of(design, surface)
    memo = _memo(surface).setdefault("caged_orbits", {})
    key = (design.n_ribbons, float(design.phi0), tuple(mirrors))
    found = memo.get(key)
    if found is None:
        found = _orbits(design, surface, mirrors)
        if len(memo) >= 16:  # a few settings a session: keep it small
            memo.clear()
        memo[key] = found
    return found


def _orbits(design: CagedDesign, surface, mirrors) -> tuple[tuple[Orbit, ...], tuple[str, ...]]:
    c = np.asarray(surface.domain.center, dtype=float)
    # matched on a narrower probe layout, whose neighbouring cutting lines do
    # not coincide as the tiling default's do
    probe = _straight_cuts(design, surface, 0.8)
    n = design.n_ribbons
    flat = probe.reshape(n * 8, 2)
    ang = end_angles(probe, c)
    scale = float(np.max(np.abs(flat - c))) or 1.0
    used = []
    maps: dict[str, np.ndarray] = {}
    for m in mirrors:
        target = np.empty(n * 8, dtype=int)
        ok = True
        for j in range(n * 8):
            r, line, slot = j // 8, (j // 4) % 2, j % 4
            if slot in END_SLOTS:
                a = mirror_angle(ang[r, line, 0 if slot == 0 else 1], m)
                q = c + np.array([math.cos(a), math.sin(a)]) * np.hypot(*(flat[j] - c))
            else:
                q = mirror_points(flat[j], m, c)
            d = np.hypot(*(flat - q).T)
            k = int(np.argmin(d))
            if d[k] > 1e-6 * scale or ((k % 4) in END_SLOTS) != (slot in END_SLOTS):
                ok = False
                break
            target[j] = k
        if ok:
            used.append(m)
            maps[m] = target
    group = _group(tuple(used))
    seen = np.zeros(n * 8, dtype=bool)
    out = []
    for j in range(n * 8):
        if seen[j]:
            continue
        members = []
        for g in group:
            k = j
            for m in g:
                k = int(maps[m][k])
            if not seen[k]:
                seen[k] = True
                members.append((k, g))
        out.append(Orbit(slot=j % 4, members=tuple(members)))
    return tuple(out), tuple(used)


def ribbon_orbits(point_orbits: tuple[Orbit, ...], n: int) -> list[list[int]]:
    """Ribbons tied by symmetry (each list: a representative ribbon first)."""
    parent = list(range(n))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for o in point_orbits:
        r0 = find(o.representative // 8)
        for k, _ in o.members:
            rk = find(k // 8)
            if rk != r0:
                parent[max(rk, r0)] = min(rk, r0)
    groups: dict[int, list[int]] = {}
    for i in range(n):
        groups.setdefault(find(i), []).append(i)
    return [groups[k] for k in sorted(groups)]


def point_name(j: int) -> str:
    """The paper's name of flat sample-point index j: ribbon r's A1 is "R{r+1}.A1"."""
    r, line, slot = j // 8, (j // 4) % 2, j % 4
    return f"R{r + 1}.{SLOTS[slot]}{line + 1}"
