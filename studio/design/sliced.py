"""The sliced strategy for general open surfaces (paper Sec. 3, Fig. 5(a)): its design.

N parallel slices (default 7; eq. 29's preset uses 4) cross D from one place
where the surface meets the assembly plane x = 0 to another; one connecting
ribbon joins the slices' middles and is rigidly joined to each where it
crosses it. Each slice is bounded by its own two cutting lines, each
interpolated through five sample points (A, B, M, C, D): A and D on the
boundary of D where the surface stands on the plane (one degree of freedom
each: where they slide along it), B, M and C inside. The paper's arch has
7 slices and 70 sample points.

Coordinates. The slice direction ``d`` (the ``direction`` angle, rad from +Y
towards +Z, chosen from the surface when None) and the across direction
``n`` (d turned +90 deg) span the YZ plane about D's centre C; a point is
C + a d + b n. The band of D across n, [b_min, b_max], is cut into N equal
strips of width Delta; slice k's cutting lines lie in its strip. A sample
point is described by (s, r): s in (0, 1) is how far its across coordinate
lies from the strip's middle towards the strip's edge on its line's side
(line 1 on +n, line 2 on -n; the default layout is s = 0.9, a 10 % gap
between neighbours closed by the sandwich layer), r in [0, 1] where it lies
along the chord of D at that across coordinate (A: 0, D: 1).

Symmetry: a mirror of the surface through C along d ("along": a -> -a) or
across it ("across": b -> -b) ties sample points into orbits, as for the
caged strategy; mirrors "y" and "z" of the surface are these when d is
along an axis.

Slices along parameter lines (``family`` "lines"): a surface that meets the
plane only along one line (eq. 29's cone band along its seam) has no chord
rising between two ends on it; a parametric graph's own parameter lines may
(eq. 29's rings t = const, each touching the seam at one point). The across
coordinate is then the parameter held constant, r runs along the line, and
a line that closes on itself is cut open with its two ends ``seam_gap`` mm
apart (LineSlicing; docs/strategies.md, "Slices along parameter lines").
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from scipy.interpolate import make_interp_spline

from studio.design.caged import detect_mirrors, mirror_points
from studio.design.central import WIDTH_MAX, WIDTH_MIN, check_release, thickness_of
from studio.design.errors import DesignError
from studio.design.fields import float_array, nested_tuples
from studio.design.limits import ELEMENTS, MAX_RIBBON_ELEMENTS, finite_number, in_range
from studio.design.material import Material
from studio.design.surfaces import _memo
from studio.geometry.errors import shown

#: the sample points of one cutting line, in order along the slice
SLOTS = ("A", "B", "M", "C", "D")
END_SLOTS = (0, 4)
MID_SLOT = 2
#: default r of each slot along its chord
R_DEFAULT = (0.0, 0.25, 0.5, 0.75, 1.0)
#: the default lines at s = SPREAD (a 10 % gap between neighbouring slices)
SPREAD = 0.9
N_SLICES = (2, 32)
MIRRORS = ("along", "across")
KEYS = ("name", "n_slices", "direction", "cuts", "widths", "connector_width", "symmetry",
        "central_fraction", "thickness", "release", "wedge", "family", "seam_gap")
#: slice families: straight chords of D, or the surface's own parameter lines
#: (eq. 29's rings t = const, which touch the plane at one point only)
FAMILIES = ("chords", "lines")
#: default gap (mm) between the two bonded ends of a slice that closes on
#: itself (a ring cut open where it touches the platform): two wedges side by side
SEAM_GAP = 2.0
#: an end counts as on the plane x = 0 below this fraction of D's extent
PLANE_TOL = 1e-3
#: a slice's middle must stand this fraction of D's extent above the plane
RISE = 0.01
#: candidate slice directions tried in order when none is given (rad from +Y):
#: the axes first, then every 15 degrees
DIRECTIONS = (math.pi / 2, 0.0) + tuple(k * math.pi / 12 for k in range(1, 12) if k != 6)
#: samples along a chord when bracketing where it leaves D
_MARCH = 160


@dataclass(frozen=True)
class SlicedDesign:
    """Design variables of the sliced strategy (mm, rad, MPa).

    ``cuts`` (n_slices, 2, 5, 2): each slice's two cutting lines, each the
    (y, z) of A, B, M, C, D (A and D are moved onto the boundary of D along
    their chord); None: the straight default layout. ``widths``
    (n_slices + 1, 2): (w1, w2) of eq. 16 for every slice and, last, the
    connector, each ribbon's arms mapped from its joint to its ends (None:
    full width). ``connector_width`` (mm): the connector's full width (None:
    the slices' mean width at their middles). ``direction``: slice direction
    (rad from +Y towards +Z); None chooses it from the surface.
    ``symmetry``: mirrors ("along", "across") whose partners move together;
    None detects them. ``elements``: beam elements of each ribbon.
    ``central_fraction`` a: each slice's width is held over |S - S_M| < a Ls
    about the connector's crossing (eq. 20's joint region). ``family``:
    "chords", "lines" (the surface's parameter lines) or None (chosen from
    the surface, see family_of); ``seam_gap`` (mm): the distance between the
    two ends of a line that closes on itself.
    """

    surface: str | dict = "arch"
    n_slices: int = 7
    direction: float | None = None
    cuts: tuple | None = None
    widths: tuple | None = None
    connector_width: float | None = None
    symmetry: tuple[str, ...] | None = None
    central_fraction: float = 0.05
    thickness: str | float = "Ls/900"
    material: Material = field(default_factory=Material)
    elements: int = 60
    release: str = "radial"
    wedge: str = "incline"
    family: str | None = None
    seam_gap: float = SEAM_GAP

    strategy: ClassVar[str] = "sliced"

    def __post_init__(self) -> None:
        if not isinstance(self.surface, (str, dict)) or not self.surface:
            raise DesignError(
                f"surface must be a preset name or a spec object, got {shown(self.surface)}"
            )
        for name, (lo, hi) in (("n_slices", N_SLICES), ("elements", ELEMENTS)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int):
                raise DesignError(f"{name} must be an integer, got {v!r}")
            if not lo <= v <= hi:
                raise DesignError(f"{name} must lie in {lo}..{hi}, got {v}")
        n = self.n_slices
        if (n + 1) * self.elements > MAX_RIBBON_ELEMENTS:
            raise DesignError(
                f"(n_slices + 1) x elements must be at most {MAX_RIBBON_ELEMENTS}, got "
                f"{n + 1} x {self.elements}"
            )
        if self.direction is not None:
            d = finite_number(self.direction, "direction")
            object.__setattr__(self, "direction", in_range(d, (-2 * math.pi, 2 * math.pi),
                                                           "direction", "rad"))
        if self.cuts is not None:
            arr = float_array(self.cuts, (n, 2, 5, 2), "cuts",
                         "(n_slices x 2 lines x 5 points (A, B, M, C, D) of (y, z))")
            object.__setattr__(self, "cuts", nested_tuples(arr))
        if self.widths is not None:
            arr = float_array(self.widths, (n + 1, 2), "widths",
                              "(n_slices + 1 ribbons x (w1, w2))")
            if not np.all((arr >= WIDTH_MIN) & (arr <= WIDTH_MAX)):
                raise DesignError(f"widths must lie in [{WIDTH_MIN}, {WIDTH_MAX}], got "
                                  f"{shown(self.widths)}")
            object.__setattr__(self, "widths", nested_tuples(arr))
        if self.connector_width is not None:
            w = finite_number(self.connector_width, "connector_width")
            if not w > 0.0:
                raise DesignError(f"connector_width must be positive (mm), got {w}")
            object.__setattr__(self, "connector_width", w)
        if self.symmetry is not None:
            if isinstance(self.symmetry, str) or not all(m in MIRRORS for m in self.symmetry):
                raise DesignError(f"symmetry must be a list of mirrors from {list(MIRRORS)}, "
                                  f"got {shown(self.symmetry)}")
            object.__setattr__(self, "symmetry", tuple(sorted(set(self.symmetry))))
        a = finite_number(self.central_fraction, "central_fraction")
        if not 0.0 <= a < 0.5:
            raise DesignError(f"central_fraction must lie in [0, 0.5), got {a}")
        object.__setattr__(self, "central_fraction", a)
        thickness_of(self.thickness, 1.0)  # validates the rule
        check_release(self)
        if self.wedge not in ("incline", "full"):
            raise DesignError(f"wedge must be 'incline' or 'full', got {shown(self.wedge)}")
        if not isinstance(self.material, Material):
            raise DesignError(f"material must be a Material, got {shown(self.material)}")
        if self.family is not None and self.family not in FAMILIES:
            raise DesignError(f"family must be one of {list(FAMILIES)} or null, got "
                              f"{shown(self.family)}")
        g = finite_number(self.seam_gap, "seam_gap")
        if not g > 0.0:
            raise DesignError(f"seam_gap must be positive (mm), got {g}")
        object.__setattr__(self, "seam_gap", g)

    def __hash__(self) -> int:
        surface = self.surface if isinstance(self.surface, str) else json.dumps(
            self.surface, sort_keys=True)
        return hash((surface, self.n_slices, self.direction, self.cuts, self.widths,
                     self.connector_width, self.symmetry, self.central_fraction,
                     self.thickness, self.material, self.elements, self.release, self.wedge,
                     self.family, self.seam_gap))

    @property
    def n_ribbons(self) -> int:
        """Slices and the connector."""
        return self.n_slices + 1

    def variables(self) -> dict:
        """The strategy's part of the project file, as plain JSON data."""
        return {
            "name": "sliced",
            "n_slices": self.n_slices,
            "direction": self.direction,
            "cuts": None if self.cuts is None else np.asarray(self.cuts).tolist(),
            "widths": None if self.widths is None else np.asarray(self.widths).tolist(),
            "connector_width": self.connector_width,
            "symmetry": None if self.symmetry is None else list(self.symmetry),
            "central_fraction": self.central_fraction,
            "thickness": self.thickness,
            "release": self.release,
            "wedge": self.wedge,
            "family": self.family,
            "seam_gap": self.seam_gap,
        }


# ------------------------------------------------------------- the chords


def member(surface, pts) -> np.ndarray:
    """Exact membership of points (m, 2) mm in D: the surface's own test where
    it has one, else a finite lift."""
    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    inside = getattr(surface, "inside", None)
    if callable(inside):
        return np.asarray(inside(pts[:, 0], pts[:, 1]), dtype=bool)
    return np.isfinite(np.asarray(surface.lift(pts[:, 0], pts[:, 1]), dtype=float))


def _extent(surface) -> float:
    lo_y, hi_y, lo_z, hi_z = surface.domain.bounds
    return float(max(hi_y - lo_y, hi_z - lo_z))


def lift_near(surface, pts) -> np.ndarray:
    """Heights x (m,) mm of the surface at points (m, 2) on or near D's
    boundary: where the exact boundary point lifts to nothing (the last
    rounding step of the bisection), the point 1e-9 of D's extent inside,
    towards C."""
    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    x = np.asarray(surface.lift(pts[:, 0], pts[:, 1]), dtype=float)
    bad = ~np.isfinite(x)
    if bad.any():
        c = np.asarray(surface.domain.center, dtype=float)
        d = c - pts[bad]
        d /= np.maximum(np.hypot(*d.T), 1e-300)[:, None]
        q = pts[bad] + 1e-9 * _extent(surface) * d
        x[bad] = np.asarray(surface.lift(q[:, 0], q[:, 1]), dtype=float)
    return x


def frame(direction: float) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors d (along the slices) and n (across, d turned +90 deg)."""
    d = np.array([math.cos(direction), math.sin(direction)])
    return d, np.array([-d[1], d[0]])


def band(surface, direction: float) -> tuple[float, float]:
    """The across extent [b_min, b_max] (mm from C) of D for slices along ``direction``."""
    _, n = frame(direction)
    b = (surface.domain.boundary - surface.domain.center) @ n
    return float(b.min()), float(b.max())


def chords(surface, direction: float, b, iterations: int = 52, march: int = _MARCH
           ) -> np.ndarray:
    """Where the chords of D at across coordinates b (m,) mm leave D: (m, 2)
    along coordinates (a0 < a1) mm, the longest inside run of each chord,
    found by ``iterations`` bisections on the surface's exact membership
    (52: to rounding). NaN where a chord misses D."""
    b = np.atleast_1d(np.asarray(b, dtype=float))
    c = np.asarray(surface.domain.center, dtype=float)
    d, n = frame(direction)
    a_all = (surface.domain.boundary - c) @ d
    reach = 1.05 * float(np.max(np.abs(a_all))) + 1e-9
    t = np.linspace(-reach, reach, march + 1)
    base = c + b[:, None, None] * n
    pts = base + t[None, :, None] * d
    ins = member(surface, pts.reshape(-1, 2)).reshape(len(b), len(t))
    out = np.full((len(b), 2), np.nan)
    lo_in, hi_in, lo_out, hi_out, rows = [], [], [], [], []
    for i in range(len(b)):
        row = ins[i]
        if not row.any():
            continue
        # longest run of inside samples
        edges = np.diff(np.concatenate([[0], row.astype(int), [0]]))
        starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
        k = int(np.argmax(stops - starts))
        s0, s1 = starts[k], stops[k]
        rows.append(i)
        lo_in.append(t[s0])
        lo_out.append(t[s0 - 1] if s0 > 0 else t[0] - (t[1] - t[0]))
        hi_in.append(t[s1])
        hi_out.append(t[s1 + 1] if s1 < len(t) - 1 else t[-1] + (t[1] - t[0]))
    if not rows:
        return out
    rows = np.array(rows)
    ends = []
    for a_in, a_out in ((np.array(lo_in), np.array(lo_out)), (np.array(hi_in), np.array(hi_out))):
        for _ in range(iterations):
            mid = 0.5 * (a_in + a_out)
            live = (mid != a_in) & (mid != a_out)
            if not live.any():
                break
            m = member(surface, base[rows, 0] + mid[:, None] * d)
            a_in = np.where(live & m, mid, a_in)
            a_out = np.where(live & ~m, mid, a_out)
        ends.append(a_in)
    out[rows, 0], out[rows, 1] = ends
    return out


def end_heights(surface, direction: float, b, iterations: int = 52, march: int = _MARCH
                ) -> tuple[np.ndarray, np.ndarray]:
    """The chord ends (m, 2, 2) (y, z) mm at across coordinates b and the
    surface's height x (m, 2) mm there."""
    c = np.asarray(surface.domain.center, dtype=float)
    d, n = frame(direction)
    a = chords(surface, direction, b, iterations, march)
    p = c + np.asarray(b, float)[:, None, None] * n + a[:, :, None] * d
    x = lift_near(surface, p.reshape(-1, 2))
    return p, x.reshape(a.shape)


#: chords sampled across D when looking for the band whose chords end on the plane
_BAND_SAMPLES = 65


def _on_plane(surface, direction: float, b) -> np.ndarray:
    """Whether the chords at across coordinates b (m,) end on the plane x = 0
    at both ends and rise above it between (a chord lying on the plane, as
    along the seam where eq. 29's band touches it, is no slice)."""
    b = np.asarray(b, float)
    # 26 bisections put the ends within ~1e-9 of D's size: their height is
    # then within PLANE_TOL even where the surface meets the plane vertically
    p, x = end_heights(surface, direction, b, iterations=26, march=96)
    tol = PLANE_TOL * _extent(surface)
    mid = lift_near(surface, 0.5 * (p[:, 0] + p[:, 1]))
    return (np.all(np.isfinite(x) & (np.abs(x) <= tol), axis=1)
            & np.isfinite(mid) & (mid > RISE * _extent(surface)))


def plane_band(surface, direction: float) -> tuple[float, float] | None:
    """The widest interval [b_lo, b_hi] of across coordinates (mm from C)
    whose chords of D end on the plane x = 0 at both ends (its edges found by
    bisection), memoised per surface; None if no chord does."""
    memo = _memo(surface)
    key = ("sliced-band", float(direction))
    if key in memo:
        return memo[key]
    lo, hi = band(surface, direction)
    b = lo + (np.arange(_BAND_SAMPLES) + 0.5) / _BAND_SAMPLES * (hi - lo)
    ok = _on_plane(surface, direction, b)
    out = None
    if ok.any():
        # bisect each edge between the last good and the first bad chord (or D's edge)
        good, _, _ = _widest_run(b, ok, lo, hi, lambda v: _on_plane(surface, direction, v), 14)
        out = (float(good[0]), float(good[1]))
    memo[key] = out
    return out


def _widest_run(b: np.ndarray, ok: np.ndarray, lo: float, hi: float,
                inside, steps: int) -> tuple[np.ndarray, int, int]:
    """The longest run of ``ok`` among the sorted samples ``b`` of [lo, hi]:
    its two edges, each bisected ``steps`` times by ``inside`` (values ->
    bool array) between the run's last sample and the next one outside it
    (or the range's end), and the run's first and last sample indices."""
    edges = np.diff(np.concatenate([[0], ok.astype(int), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    k = int(np.argmax(stops - starts))
    i0, i1 = int(starts[k]), int(stops[k])
    good = np.array([b[i0], b[i1]])
    bad = np.array([b[i0 - 1] if i0 > 0 else lo, b[i1 + 1] if i1 < len(b) - 1 else hi])
    for _ in range(steps):
        mid = 0.5 * (good + bad)
        m = inside(mid)
        good, bad = np.where(m, mid, good), np.where(m, bad, mid)
    return good, i0, i1


def slice_offsets(surface, direction: float, n_slices: int) -> tuple[np.ndarray, float]:
    """The across coordinates of the slices' middles (mm from C) and the strip
    width Delta: the band whose chords end on the plane, cut into n equal strips."""
    found = plane_band(surface, direction)
    if found is None:
        raise DesignError(plane_problem(surface, direction))
    lo, hi = found
    delta = (hi - lo) / n_slices
    return lo + (np.arange(n_slices) + 0.5) * delta, delta


def _direction_names(direction: float) -> str:
    ang = math.degrees(direction) % 180.0
    if abs(ang - 90.0) < 1e-9:
        return "along Z"
    if ang < 1e-9 or abs(ang - 180.0) < 1e-9:
        return "along Y"
    return f"at {ang:.0f} deg from Y"


def plane_problem(surface, direction: float) -> str | None:
    """Why no slice along ``direction`` can end on the plane x = 0 at both
    ends (naming where the middle chord ends), or None."""
    if plane_band(surface, direction) is not None:
        return None
    lo, hi = band(surface, direction)
    p, x = end_heights(surface, direction, np.array([0.5 * (lo + hi)]))
    e = int(np.argmax(np.where(np.isfinite(x[0]), np.abs(x[0]), np.inf)))
    y, z = p[0, e]
    return (f"the slices {_direction_names(direction)} cannot end on the assembly plane x = 0 "
            f"at both ends: no chord of D does (the middle one ends at (y, z) = ({y:.3g}, "
            f"{z:.3g}) mm, where the surface stands x = {x[0, e]:.3g} mm above the plane)")


def ground_problem(surface, chords_only: bool = False) -> str | None:
    """Why no slice can bond to the platform because D's boundary nowhere
    stands on the plane x = 0 (eq. 27 as printed), or only along one line
    that no parameter line stands on at both ends (``chords_only``: that no
    chord can), or None."""
    rim = np.asarray(surface.domain.boundary, dtype=float)
    x = lift_near(surface, rim)
    ground = np.isfinite(x) & (np.abs(x) <= PLANE_TOL * _extent(surface))
    if ground.any():
        g = rim[ground]
        rel = g - g.mean(axis=0)
        spread = np.linalg.svd(rel, compute_uv=False) / math.sqrt(len(g))
        if len(g) < 3 or spread[-1] > RISE * _extent(surface):
            return None
        # every ground point on one line: a slice between two of them lies on
        # that line, flat on the platform (eq. 29's band touches along its seam)
        lo, hi = g[np.argmin(rel @ np.linalg.svd(rel)[2][0])], g[np.argmax(rel @ np.linalg.svd(
            rel)[2][0])]
        lines = line_band(surface, SEAM_GAP) is not None
        if lines and not chords_only:
            return None  # its parameter lines stand on that line at both ends (eq. 29's rings)
        return (f"the surface meets the assembly plane x = 0 only along the line from "
                f"({lo[0]:.3g}, {lo[1]:.3g}) to ({hi[0]:.3g}, {hi[1]:.3g}) mm, so no "
                f"{'chord' if lines else 'slice'} can rise between two ends on the platform"
                + (" (its parameter lines can: family 'lines')" if lines else ""))
    k = int(np.nanargmin(np.where(np.isfinite(x), x, np.nan)))
    return (f"the surface never meets the assembly plane x = 0 on the boundary of D: its lowest "
            f"boundary point ({rim[k, 0]:.3g}, {rim[k, 1]:.3g}) mm stands x = {x[k]:.3g} mm "
            "above it, so no slice can end on the platform (lower the surface onto the plane)")


#: share of D's boundary that must stand in the air for a surface to count as open
OPEN_SHARE = 0.05


def is_open(surface) -> bool:
    """Whether the surface stands on the plane x = 0 along part of D's
    boundary and in the air along another (free edges, at least OPEN_SHARE of
    the boundary's points): an open surface, designed by slices, not a caged
    one, whose whole rim is bonded."""
    x = lift_near(surface, surface.domain.boundary)
    on = np.isfinite(x) & (np.abs(x) <= PLANE_TOL * _extent(surface))
    return bool(on.any() and np.mean(~on) >= OPEN_SHARE)


# ------------------------------------------- slices along parameter lines


def _is_parametric(surface) -> bool:
    return all(callable(getattr(surface, a, None)) for a in ("evaluate", "parameters_of")) and \
        bool(getattr(surface, "is_graph", False))


def _ranges(surface) -> tuple[tuple[float, float], tuple[float, float]]:
    return tuple(map(float, surface.alpha_range)), tuple(map(float, surface.beta_range))


def _along_ends(surface, across: int, b, gap: float) -> tuple[np.ndarray, np.ndarray]:
    """The along parameter's values (m,) at the two ends of the lines whose
    across parameter is b (m,): the whole range, or, where a line closes on
    itself (its two ends one point, as eq. 29's rings at the seam), the range
    less gamma at each end, gamma = gap / (2 |dP/d(along)|) (rad or parameter
    units): the two bonded ends then lie ``gap`` mm apart (to first order)."""
    b = np.atleast_1d(np.asarray(b, dtype=float))
    rng = _ranges(surface)
    lo, hi = rng[1 - across]
    a0, a1 = np.full(b.shape, lo), np.full(b.shape, hi)
    p0 = _line_points(surface, across, b, a0)
    p1 = _line_points(surface, across, b, a1)
    closed = np.linalg.norm(p0 - p1, axis=-1) <= 1e-6 * _extent(surface)
    if closed.any():
        tangents = surface.tangents(*_params(across, b, a0))
        speed = np.linalg.norm(tangents[1 - across], axis=-1)
        gamma = np.where(closed, 0.5 * gap / np.maximum(speed, 1e-300), 0.0)
        a0, a1 = a0 + gamma, a1 - gamma
    return a0, a1


def _params(across: int, b, a) -> tuple[np.ndarray, np.ndarray]:
    """(alpha, beta) of the points at across value b and along value a."""
    return (np.asarray(a, float), np.asarray(b, float)) if across == 1 else (
        np.asarray(b, float), np.asarray(a, float))


def _line_points(surface, across: int, b, a) -> np.ndarray:
    """Surface points (m, 3) mm of the parameter lines at across value b, along value a."""
    return np.asarray(surface.evaluate(*_params(across, b, a)), dtype=float).reshape(-1, 3)


def _lines_on_plane(surface, across: int, b, gap: float) -> np.ndarray:
    """Whether the parameter lines at across values b stand on the plane x = 0
    at both ends and rise above it at their middle."""
    b = np.asarray(b, dtype=float)
    e0, e1 = _along_ends(surface, across, b, gap)
    tol = PLANE_TOL * _extent(surface)
    x0 = _line_points(surface, across, b, e0)[:, 0]
    x1 = _line_points(surface, across, b, e1)[:, 0]
    xm = _line_points(surface, across, b, 0.5 * (e0 + e1))[:, 0]
    return (np.isfinite(x0) & np.isfinite(x1) & (np.abs(x0) <= tol) & (np.abs(x1) <= tol)
            & np.isfinite(xm) & (xm > RISE * _extent(surface)))


def line_band(surface, gap: float) -> tuple[int, float, float] | None:
    """The parameter lines of a parametric graph that stand on the plane x = 0
    at both ends: (across, b_lo, b_hi), ``across`` the index of the parameter
    held constant along a line (1: beta, the lines run along alpha) and
    [b_lo, b_hi] the widest interval of its values whose lines do (edges
    found by bisection, the range's own ends kept); memoised per surface.
    None if the surface has no such lines."""
    if not _is_parametric(surface):
        return None
    memo = _memo(surface)
    key = ("sliced-lines", float(gap))
    if key in memo:
        return memo[key]
    best = None
    for across in (1, 0):
        lo, hi = _ranges(surface)[across]
        b = lo + (np.arange(_BAND_SAMPLES) + 0.5) / _BAND_SAMPLES * (hi - lo)
        ok = _lines_on_plane(surface, across, b, gap)
        if not ok.any():
            continue
        good, i0, i1 = _widest_run(
            b, ok, lo, hi, lambda v, a=across: _lines_on_plane(surface, a, v, gap), 30)
        # a run reaching the range's end keeps it: the lines there are D's edge
        b_lo = lo if i0 == 0 and _lines_on_plane(surface, across, [lo], gap)[0] else good[0]
        b_hi = hi if i1 == len(b) - 1 and _lines_on_plane(surface, across, [hi], gap)[0] \
            else good[1]
        share = (b_hi - b_lo) / (hi - lo)
        if best is None or share > best[0] + 1e-9:
            best = (share, (across, float(b_lo), float(b_hi)))
    out = None if best is None else best[1]
    memo[key] = out
    return out


def _ground_is_line(surface) -> bool:
    """Whether the surface meets the plane x = 0 on D's boundary only along one line."""
    rim = np.asarray(surface.domain.boundary, dtype=float)
    x = lift_near(surface, rim)
    ground = np.isfinite(x) & (np.abs(x) <= PLANE_TOL * _extent(surface))
    g = rim[ground]
    if len(g) < 3:
        return False
    spread = np.linalg.svd(g - g.mean(axis=0), compute_uv=False) / math.sqrt(len(g))
    return bool(spread[-1] <= RISE * _extent(surface))


def family_of(design: SlicedDesign, surface) -> str:
    """The design's slice family: as set, or "lines" for a parametric graph that
    meets the plane along one line only and whose parameter lines stand on it
    at both ends (eq. 29), else "chords"."""
    if design.family is not None:
        return design.family
    memo = _memo(surface)
    key = ("slice-family", design.seam_gap)
    if key not in memo:
        memo[key] = "lines" if (_ground_is_line(surface)
                                and line_band(surface, design.seam_gap) is not None) else "chords"
    return memo[key]


@dataclass(frozen=True)
class LineSlicing:
    """Slices along the surface's parameter lines: slice k lies about the line
    whose across parameter (index ``across``: 1 holds beta, the lines run along
    alpha) is offsets[k], its strip [offsets[k] -+ delta / 2] in parameter
    units; r in [0, 1] runs along the line between its two bonded ends."""

    across: int
    offsets: np.ndarray
    delta: float
    gap: float
    surface: object = field(compare=False, repr=False)
    direction: float = float("nan")

    @property
    def center(self) -> np.ndarray:
        return np.asarray(self.surface.domain.center, dtype=float)

    def across_value(self, k: int, line: int, s):
        """Across parameter of line ``line`` of slice k at s."""
        sign = 1.0 if line == 0 else -1.0
        return self.offsets[k] + sign * np.asarray(s, float) * 0.5 * self.delta

    def s_of(self, k: int, line: int, b):
        sign = 1.0 if line == 0 else -1.0
        return sign * (np.asarray(b, float) - self.offsets[k]) / (0.5 * self.delta)

    def yz(self, b, r) -> np.ndarray:
        """(y, z) mm of the points at across values b and line coordinates r (m,)."""
        b = np.atleast_1d(np.asarray(b, float))
        e0, e1 = _along_ends(self.surface, self.across, b, self.gap)
        a = e0 + np.asarray(r, float) * (e1 - e0)
        return _line_points(self.surface, self.across, b, a)[:, 1:]

    def br(self, yz) -> tuple[np.ndarray, np.ndarray]:
        """(b, r) of points (m, 2) mm: NaN off D."""
        yz = np.asarray(yz, float).reshape(-1, 2)
        alpha, beta = self.surface.parameters_of(yz[:, 0], yz[:, 1])
        b, a = (beta, alpha) if self.across == 1 else (alpha, beta)
        e0, e1 = _along_ends(self.surface, self.across, np.where(np.isfinite(b), b, 0.0),
                             self.gap)
        with np.errstate(invalid="ignore", divide="ignore"):
            return b, (a - e0) / (e1 - e0)


def line_slicing(design: SlicedDesign, surface) -> LineSlicing:
    """The slicing along parameter lines; DesignError if no such lines stand on the plane."""
    found = line_band(surface, design.seam_gap)
    if found is None:
        why = "the surface is not a parametric graph" if not _is_parametric(surface) else (
            "none of its parameter lines stands on the assembly plane x = 0 at both ends "
            f"(with the ends {design.seam_gap:g} mm apart where a line closes on itself)")
        raise DesignError(f"family 'lines': {why}")
    across, lo, hi = found
    delta = (hi - lo) / design.n_slices
    offsets = lo + (np.arange(design.n_slices) + 0.5) * delta
    return LineSlicing(across, offsets, delta, design.seam_gap, surface)


#: points of a cutting line along a parameter line per gap between sample
#: points: a cubic through (y, z) points a quarter of that gap apart keeps to
#: the parameter line within ~1e-3 of a strip (at a half it strays ~20 %)
LINE_SUBDIVISION = 4


def dense_line_points(sl: LineSlicing, cuts) -> np.ndarray:
    """Each cutting line of ``cuts`` (n, 2, 5, 2) followed along the surface's
    parameter lines, (n, 2, 4 m + 1, 2) mm with m = LINE_SUBDIVISION: its
    across parameter interpolated in r (a cubic through its five sample
    points), evaluated at the sample points and m - 1 points between each
    two; a line of constant across value is a parameter line (eq. 29's ring),
    which a cubic through five (y, z) points would cut across."""
    cuts = np.asarray(cuts, float)
    n, m = cuts.shape[0], LINE_SUBDIVISION
    b, r = sl.br(cuts.reshape(-1, 2))
    b, r = b.reshape(n, 2, 5), r.reshape(n, 2, 5)
    if not (np.all(np.isfinite(b)) and np.all(np.isfinite(r))):
        j = int(np.flatnonzero(~(np.isfinite(b) & np.isfinite(r)).ravel())[0])
        raise DesignError(f"sample point {point_name(j)} lies off every parameter line of D")
    out = np.empty((n, 2, 4 * m + 1, 2))
    frac = np.arange(m) / m
    for k in range(n):
        for ln in (0, 1):
            rr = r[k, ln]
            if np.any(np.diff(rr) <= 0.0):
                raise DesignError(f"slice {k + 1}: the sample points of cutting line {ln + 1} "
                                  "are not in order along the slice")
            rd = np.append((rr[:-1, None] + frac[None, :] * np.diff(rr)[:, None]).ravel(),
                           rr[-1])
            bd = make_interp_spline(rr, b[k, ln], k=3)(rd)
            out[k, ln] = sl.yz(bd, rd)
            out[k, ln, 0::m] = cuts[k, ln]  # the sample points themselves, not their round trip
    return out


def direction_of(design: SlicedDesign, surface) -> float:
    """The design's slice direction (rad): as set, or the candidate whose band
    of chords ending on the plane x = 0 covers the largest share of D's
    width across (the axes first; the other 15-degree steps only if neither
    axis has such chords). DesignError saying where the chords end if none."""
    if design.direction is not None:
        return float(design.direction)
    memo = _memo(surface)
    key = "slice-direction"
    if key not in memo:
        ground = ground_problem(surface, chords_only=True)
        if ground:
            raise DesignError(ground)
        best, share, first = None, 0.0, None
        for i, cand in enumerate(DIRECTIONS):
            if i == 2 and best is not None:
                break
            found = plane_band(surface, cand)
            if found is None:
                first = first or plane_problem(surface, cand)
                continue
            lo, hi = band(surface, cand)
            f = (found[1] - found[0]) / (hi - lo)
            if f > share + 1e-9:
                best, share = cand, f
        memo[key] = (best, first)
    found, first = memo[key]
    if found is None:
        raise DesignError(f"no slice direction puts both ends of a slice on the plane x = 0: "
                          f"{first}")
    return found


# --------------------------------------------------- (s, r) <-> (y, z)


def index(k: int, line: int, slot: int) -> int:
    """Flat index of sample point (slice k, line, slot)."""
    return (k * 2 + line) * 5 + slot


def unindex(j: int) -> tuple[int, int, int]:
    return j // 10, (j // 5) % 2, j % 5


def point_name(j: int) -> str:
    """Slice k's line-1 A is "S{k+1}.A1"."""
    k, line, slot = unindex(j)
    return f"S{k + 1}.{SLOTS[slot]}{line + 1}"


@dataclass(frozen=True)
class Slicing:
    """The slices' frame on a surface: direction, C, strip middles and width (mm)."""

    direction: float
    center: np.ndarray
    offsets: np.ndarray
    delta: float

    def across(self, k: int, line: int, s):
        """Across coordinate (mm from C) of line ``line`` of slice k at s."""
        sign = 1.0 if line == 0 else -1.0
        return self.offsets[k] + sign * np.asarray(s, float) * 0.5 * self.delta

    def s_of(self, k: int, line: int, b):
        sign = 1.0 if line == 0 else -1.0
        return sign * (np.asarray(b, float) - self.offsets[k]) / (0.5 * self.delta)


def slicing(design: SlicedDesign, surface) -> Slicing:
    """The slices' frame (direction chosen or set; a LineSlicing for the family "lines")."""
    if family_of(design, surface) == "lines":
        return line_slicing(design, surface)
    direction = direction_of(design, surface)
    offsets, delta = slice_offsets(surface, direction, design.n_slices)
    return Slicing(direction, np.asarray(surface.domain.center, float), offsets, delta)


def points_at(surface, sl: Slicing, ks, lines, s, r) -> np.ndarray:
    """(y, z) mm of sample points given by slice, line, s and r (arrays (m,))."""
    ks, lines = np.asarray(ks, int), np.asarray(lines, int)
    if isinstance(sl, LineSlicing):
        b = np.array([sl.across_value(k, ln, sv) for k, ln, sv in zip(
            ks, lines, np.asarray(s, float), strict=True)])
        out = sl.yz(b, r)
        bad = ~np.all(np.isfinite(out), axis=1)
        if bad.any():
            j = int(np.flatnonzero(bad)[0])
            raise DesignError(f"slice {ks[j] + 1}: cutting line {lines[j] + 1} at parameter "
                              f"{b[j]:.4g} lies off the surface")
        return out
    b = np.array([sl.across(k, ln, sv) for k, ln, sv in zip(ks, lines, np.asarray(s, float),
                                                              strict=True)])
    a01 = chords(surface, sl.direction, b)
    bad = ~np.isfinite(a01[:, 0])
    if bad.any():
        j = int(np.flatnonzero(bad)[0])
        raise DesignError(f"slice {ks[j] + 1}: cutting line {lines[j] + 1} at across "
                          f"{b[j]:.4g} mm misses D")
    a = a01[:, 0] + np.asarray(r, float) * (a01[:, 1] - a01[:, 0])
    d, n = frame(sl.direction)
    return sl.center + b[:, None] * n + a[:, None] * d


def coordinates(surface, sl: Slicing, cuts) -> tuple[np.ndarray, np.ndarray]:
    """(s, r) of every sample point of ``cuts`` (n, 2, 5, 2), flat (n * 10,)."""
    flat = np.asarray(cuts, float).reshape(-1, 2)
    ks = np.arange(len(flat)) // 10
    lines = (np.arange(len(flat)) // 5) % 2
    if isinstance(sl, LineSlicing):
        b, r = sl.br(flat)
        return np.array([sl.s_of(k, ln, bv) for k, ln, bv in zip(ks, lines, b, strict=True)]), r
    d, n = frame(sl.direction)
    rel = flat - sl.center
    a, b = rel @ d, rel @ n
    ks = np.arange(len(flat)) // 10
    lines = (np.arange(len(flat)) // 5) % 2
    s = np.array([sl.s_of(k, ln, bv) for k, ln, bv in zip(ks, lines, b, strict=True)])
    a01 = chords(surface, sl.direction, b)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = (a - a01[:, 0]) / (a01[:, 1] - a01[:, 0])
    return s, r


def default_cuts(design: SlicedDesign, surface) -> np.ndarray:
    """The straight layout's cutting lines (n, 2, 5, 2), mm."""
    sl = slicing(design, surface)
    m = design.n_slices * 10
    j = np.arange(m)
    ks, lines, slots = j // 10, (j // 5) % 2, j % 5
    r = np.asarray(R_DEFAULT)[slots]
    return points_at(surface, sl, ks, lines, np.full(m, SPREAD), r).reshape(
        design.n_slices, 2, 5, 2)


def snap_ends(cuts, surface, sl: Slicing) -> np.ndarray:
    """The cuts with A and D moved onto D's boundary along their chords."""
    out = np.array(cuts, dtype=float)
    flat = out.reshape(-1, 2)
    j = np.array([index(k, ln, e) for k in range(out.shape[0]) for ln in (0, 1)
                  for e in END_SLOTS])
    if isinstance(sl, LineSlicing):
        b, _ = sl.br(flat[j])
        if not np.all(np.isfinite(b)):
            bad = j[int(np.flatnonzero(~np.isfinite(b))[0])]
            raise DesignError(f"sample point {point_name(bad)} ({flat[bad, 0]:.4g}, "
                              f"{flat[bad, 1]:.4g}) lies outside D")
        flat[j] = sl.yz(b, np.where(j % 5 == 0, 0.0, 1.0))
        return flat.reshape(out.shape)
    _, n = frame(sl.direction)
    b = (flat[j] - sl.center) @ n
    a01 = chords(surface, sl.direction, b)
    d, _ = frame(sl.direction)
    slots = j % 5
    a = np.where(slots == 0, a01[:, 0], a01[:, 1])
    flat[j] = sl.center + b[:, None] * n + a[:, None] * d
    return flat.reshape(out.shape)


def cuts_of(design: SlicedDesign, surface) -> np.ndarray:
    """The design's cutting lines (n, 2, 5, 2) mm, ends on the boundary of D."""
    if design.cuts is None:
        return default_cuts(design, surface)
    return snap_ends(np.asarray(design.cuts, float), surface, slicing(design, surface))


# ------------------------------------------------------------ symmetry


def mirrors_of(design: SlicedDesign, surface) -> tuple[str, ...]:
    """The design's mirrors: as set, or the surface's "y"/"z" mirrors read
    in the slices' frame (only when the slices run along an axis)."""
    if design.symmetry is not None:
        return design.symmetry
    if family_of(design, surface) == "lines":
        return line_mirrors(design, surface)
    direction = direction_of(design, surface)
    ang = math.degrees(direction) % 180.0
    found = detect_mirrors(surface)
    out = []
    if abs(ang - 90.0) < 1e-9:  # d = +Z: a mirror of z is "along", of y "across"
        out += ["along"] if "z" in found else []
        out += ["across"] if "y" in found else []
    elif ang < 1e-9 or abs(ang - 180.0) < 1e-9:
        out += ["along"] if "y" in found else []
        out += ["across"] if "z" in found else []
    return tuple(sorted(out))


def line_mirrors(design: SlicedDesign, surface) -> tuple[str, ...]:
    """The surface's "y"/"z" mirrors read on its parameter lines: "along" where
    the mirror takes every line to itself reversed (r -> 1 - r; eq. 29's z),
    "across" where it swaps the lines at b and b_lo + b_hi - b; checked at
    sample points to 1e-6 of D's size."""
    sl = line_slicing(design, surface)
    lo = sl.offsets[0] - 0.5 * sl.delta
    hi = sl.offsets[-1] + 0.5 * sl.delta
    b = lo + np.array([0.2, 0.5, 0.8]) * (hi - lo)
    r = np.array([0.1, 0.3, 0.45])
    bb, rr = np.repeat(b, len(r)), np.tile(r, len(b))
    p = sl.yz(bb, rr)
    c = np.asarray(surface.domain.center, dtype=float)
    tol = 1e-6 * _extent(surface)
    out = []
    for m in detect_mirrors(surface):
        q = mirror_points(p, m, c)
        if np.max(np.abs(q - sl.yz(bb, 1.0 - rr))) <= tol:
            out.append("along")
        elif np.max(np.abs(q - sl.yz(lo + hi - bb, rr))) <= tol:
            out.append("across")
    return tuple(sorted(set(out)))


def mirror_index(j: int, mirror: str, n_slices: int) -> int:
    """Where a mirror takes sample point j: "across" swaps slice k with
    n - 1 - k and line 1 with line 2; "along" swaps A with D and B with C."""
    k, line, slot = unindex(j)
    if mirror == "across":
        return index(n_slices - 1 - k, 1 - line, slot)
    return index(k, line, 4 - slot)


def mirror_sr(s: float, r: float, mirror: str) -> tuple[float, float]:
    """(s, r) under a mirror: s is kept (it is measured on the line's own side)."""
    return (s, r) if mirror == "across" else (s, 1.0 - r)


@dataclass(frozen=True)
class Orbit:
    """Sample points tied by symmetry: (flat index, group element) pairs, the
    representative first; ``fixed_r``: a member is its own mirror image along
    d, so r is 0.5 (a middle point on the mirror line)."""

    slot: int
    members: tuple[tuple[int, tuple[str, ...]], ...]
    fixed_r: bool = False

    @property
    def representative(self) -> int:
        return self.members[0][0]


def _group(mirrors: tuple[str, ...]) -> list[tuple[str, ...]]:
    out: list[tuple[str, ...]] = [()]
    for m in mirrors:
        out = out + [g + (m,) for g in out]
    return out


def orbits(design: SlicedDesign, surface) -> tuple[Orbit, ...]:
    """The orbits of the sample points under the design's mirrors."""
    mirrors = mirrors_of(design, surface)
    group = _group(mirrors)
    n = design.n_slices
    seen = np.zeros(n * 10, dtype=bool)
    out = []
    for j in range(n * 10):
        if seen[j]:
            continue
        members, fixed = [], False
        for g in group:
            k = j
            for m in g:
                k = mirror_index(k, m, n)
            if k == j and "along" in g:
                fixed = True
            if not seen[k]:
                seen[k] = True
                members.append((k, g))
        out.append(Orbit(slot=j % 5, members=tuple(members), fixed_r=fixed))
    return tuple(out)


def ribbon_orbits(design: SlicedDesign, surface) -> list[list[int]]:
    """Ribbons tied by symmetry (slices k and n - 1 - k under "across"; the
    connector, index n, alone), each list a representative first."""
    n = design.n_slices
    out = []
    across = "across" in mirrors_of(design, surface)
    for k in range(n):
        if across and n - 1 - k < k:
            continue
        out.append([k] if not across or n - 1 - k == k else [k, n - 1 - k])
    out.append([n])
    return out
